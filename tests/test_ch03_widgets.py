"""Widget callbacks and exercise checks of chapter 03 (plain functions, called directly)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from navlab.envs.connectivity_city import GOAL, START_POINTS, default_scene  # noqa: E402
from navlab.widgets import ch03 as w  # noqa: E402


def test_omega_slider_maps_to_shipped_settings():
    assert w.omega_from_slider(0.5) == (0.5, 0.5)
    assert w.omega_from_slider(0.0) == (1.0, 0.0)
    with pytest.raises(ValueError, match="shipped ω2 values"):
        w.omega_from_slider(0.33)


def test_scene_with_bs_moves_one_and_validates():
    s = w.scene_with_bs(1, 250, 250)
    assert (s.base_stations[1].x, s.base_stations[1].y) == (250, 250)
    assert s.base_stations[0] == default_scene().base_stations[0]
    with pytest.raises(ValueError, match="overlaps building 0"):
        w.scene_with_bs(0, 110, 200)
    with pytest.raises(ValueError, match="bs_index"):
        w.scene_with_bs(7, 10, 10)


def test_live_heatmap_changes_with_bs_placement():
    _, _, a = w.live_heatmap(default_scene())
    _, _, b = w.live_heatmap(w.scene_with_bs(0, 250, 250))
    assert a.shape == b.shape == (125, 125)
    assert np.abs(a - b).max() > 1.0


def test_fly_pretrained_and_panel_figure():
    runs = w.fly_pretrained(0.5, 0)
    assert [r["algorithm"] for r in runs] == ["DQN", "A2C"]
    assert all(r["reached_goal"] for r in runs)
    fig = w.panel_figure(default_scene(), runs)
    assert len(fig.axes) >= 2
    plt.close(fig)
    text = w.summary_text(runs)
    assert "DQN" in text and "A2C" in text and "dB" in text


def test_omega_setting_changes_the_policy():
    # the shipped policies at ω2 = 0 and ω2 = 0.8 are different agents, flying different paths
    a = w.fly_pretrained(0.0, 0)
    b = w.fly_pretrained(0.8, 0)
    assert any(not np.array_equal(x["path"], y["path"]) for x, y in zip(a, b))


def test_retrain_and_fly_short():
    runs = w.retrain_and_fly(0.5, 1, w.scene_with_bs(0, 100, 450), budget="smoke", timesteps=120)
    assert len(runs) == 2 and all(len(r["path"]) >= 2 for r in runs)
    with pytest.raises(ValueError, match="omega2"):
        w.retrain_and_fly(1.0, 0, default_scene(), budget="smoke", timesteps=10)


def test_exercise_checks_accept_right_and_reject_wrong():
    s = START_POINTS[2]
    dx, dy = abs(GOAL[0] - s[0]), abs(GOAL[1] - s[1])
    right = math.sqrt(2) * min(dx, dy) + max(dx, dy) - min(dx, dy) - math.hypot(dx, dy)
    assert "correct" in w.check_octile_overhead(right, 2)
    with pytest.raises(AssertionError):
        w.check_octile_overhead(0.0, 2)
    d = math.hypot(150, 80)
    assert "correct" in w.check_nlos_drop(10 * 1.9 * math.log10(d))
    with pytest.raises(AssertionError):
        w.check_nlos_drop(3.0)
    assert w.check_nlos_drop(None) == w.check_octile_overhead(None) == w.NOT_ATTEMPTED


def test_disagreement_check():
    base = default_scene().base_stations[0]
    ref = w.disagreement(0, base.x, base.y)
    assert ref >= 0
    with pytest.raises(AssertionError):
        w.check_disagreement((0, base.x, base.y))  # the default city cannot beat itself
    assert w.check_disagreement(None) == w.NOT_ATTEMPTED
