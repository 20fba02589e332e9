"""Widget callbacks of chapter 03 (plain functions, called directly). The exercise checks are tested in
tests/test_exercises_ch03.py."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from navlab.envs.connectivity_city import default_scene  # noqa: E402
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
        w.scene_with_bs(0, 60, 420)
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
    assert len(fig.axes[1].get_lines()) == len(runs)  # one SINR trace per flight
    plt.close(fig)
    text = w.summary_text(runs)
    assert "DQN" in text and "A2C" in text and "dB" in text


def test_omega_setting_changes_the_policy():
    # the shipped policies at ω2 = 0 and ω2 = 0.7 are different agents, flying different paths
    a = w.fly_pretrained(0.0, 0)
    b = w.fly_pretrained(0.7, 0)
    assert any(not np.array_equal(x["path"], y["path"]) for x, y in zip(a, b))


def test_fly_pretrained_flies_in_the_given_city():
    """The same policies in a city with BS 2 moved next to their path: the SINR they see changes."""
    default = w.fly_pretrained(0.5, 0)
    moved = w.fly_pretrained(0.5, 0, w.scene_with_bs(2, 90, 300))
    for a, b in zip(default, moved):
        assert a["algorithm"] == b["algorithm"]
        assert abs(a["avg_sinr_db"] - b["avg_sinr_db"]) > 0.5


def test_retrain_and_fly_short():
    from navlab.envs.connectivity_city import START_POINTS

    runs = w.retrain_and_fly(0.5, 1, w.scene_with_bs(0, 100, 450), budget="smoke", timesteps=120)
    assert [r["algorithm"] for r in runs] == ["DQN", "A2C"]
    for r in runs:
        assert len(r["path"]) >= 2 and r["start"] == 1
        np.testing.assert_allclose(r["path"][0], START_POINTS[1])
    with pytest.raises(ValueError, match="omega2"):
        w.retrain_and_fly(1.0, 0, default_scene(), budget="smoke", timesteps=10)


def test_path_sinr_reads_a_path_of_ones_own():
    import math

    import numpy as np
    import pytest

    from navlab.envs.connectivity_city import GOAL, START_POINTS
    from navlab.envs.radio import sinr_db
    from navlab.experiments.ch03 import path_sinr
    from navlab.widgets.ch03 import on_path_change, path_panel, path_through

    straight = path_sinr([START_POINTS[0], GOAL])
    assert straight["length_m"] == pytest.approx(math.dist(START_POINTS[0], GOAL))
    # the samples are the model's SINR at those points, the average is their mean
    pts = np.column_stack([straight["points"], np.full(len(straight["points"]), 100.0)])
    from navlab.envs.connectivity_city import default_scene
    np.testing.assert_allclose(straight["sinr_db"], sinr_db(pts, default_scene()))
    assert straight["avg_sinr_db"] == pytest.approx(straight["sinr_db"].mean())
    detour = path_sinr(path_through(0, [(450, 100), (450, 450)]))
    assert detour["length_m"] > straight["length_m"]
    assert detour["avg_sinr_db"] != pytest.approx(straight["avg_sinr_db"])
    with pytest.raises(ValueError, match="area"):
        path_sinr([(0, 0), (600, 10)])
    with pytest.raises(ValueError, match="waypoints"):
        path_sinr([(0, 0)])
    fig, path = on_path_change(1, [(100, 200), (200, 350)])
    assert len(fig.axes) >= 2 and path["length_m"] > 0
    ui = path_panel()
    assert "navlab-panel" in ui._dom_classes
