"""The 25-button panel's callbacks, called directly."""

import numpy as np

from navlab.widgets import ch02 as Wd


def test_fly_by_hand_press_restart_and_labels():
    s = Wd.FlyByHand("smoke", start=1)
    st = s.press(12)
    assert st["steps"] == 1 and st["reward"] is not None and st["cell_rewards"].shape == (5, 5)
    for _ in range(400):
        st = s.press(12)
        if st["done"]:
            break
    assert st["done"]
    assert s.press(12)["steps"] == st["steps"]  # nothing happens after the end
    assert s.restart()["steps"] == 0
    assert "step 0" in s.text()
    frame = s.frame()
    assert frame.ndim == 3 and frame.dtype == np.uint8
    assert Wd.button_label(s.env, 0) == "-36°/+23°" and Wd.button_label(s.env, 12) == "+0°/+0°"
    labels = {Wd.button_label(s.env, a) for a in range(25)}
    assert len(labels) == 25
