"""ch05 widget callbacks."""

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from navlab.widgets import ch05 as W


def test_camera_view_centred_and_offset():
    v = W.camera_view(0.0, 0.0)
    np.testing.assert_allclose(v["error_px"], 0, atol=1e-9)
    np.testing.assert_allclose(v["command"], 0, atol=1e-12)
    v = W.camera_view(-0.4, 0.3)  # bucket to the +x, -y of the vehicle
    assert v["error_px"][0] > 0 and v["error_px"][1] > 0  # right of and below the image centre
    assert v["command"][0] > 0 and v["command"][1] < 0 and v["in_view"]
    assert np.all(np.abs(W.camera_view(-1.4, 1.0)["command"]) <= 0.5)
    assert not W.camera_view(0.0, 3.0)["in_view"]


def test_on_drag_returns_a_figure_and_bad_input_is_named():
    fig = W.on_drag(0.3, -0.2, 0.1, 0.0, gain=1.0)
    assert fig.axes
    with pytest.raises(ValueError, match="vehicle_x"):
        W.camera_view(float("nan"), 0.0)


def test_gain_response():
    lo, hi = W.gain_response(0.5, 1), W.gain_response(2.0, 1)
    assert hi["ex_std_px"] < lo["ex_std_px"]
    with pytest.raises(ValueError, match="positive"):
        W.gain_response(0.0)
