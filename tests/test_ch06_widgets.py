"""Chapter 06 widget callbacks (plain functions) and figures."""

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from navlab.widgets import ch06 as W


def test_aasp_scene_reacts_to_the_obstacle_slider():
    far = W.aasp_scene(distance=15.0, lateral_deg=-30.0)
    near = W.aasp_scene(distance=4.0, lateral_deg=-30.0)  # obstacle on the left -> right freer -> ω_max widened
    assert not far["solution"].active and far["bounds"] == pytest.approx((5.0, -math.pi / 6, math.pi / 6))
    assert near["solution"].active and near["d_min"] == pytest.approx(4.0, abs=0.2)
    assert near["rho_left"] > near["rho_right"]
    assert near["bounds"] == pytest.approx((2.5, -math.pi / 6, math.pi / 3))
    right = W.aasp_scene(distance=4.0, lateral_deg=40.0)
    assert right["bounds"][1] == pytest.approx(-math.pi / 3)  # obstacle on the right -> ω_min widened
    fig, text = W.on_obstacle_move(1.5)
    assert isinstance(fig, Figure) and "INFEASIBLE" in text
    with pytest.raises(ValueError, match="lateral"):
        W.aasp_scene(5.0, lateral_deg=120)


def test_reward_breakdown_sums_and_validates():
    df = W.reward_breakdown()
    assert df["term"].tolist() == ["R_goal", "R_col", "R_pose", "R_vel", "R_yaw", "R_c"]
    assert df["contribution"].iloc[-1] == pytest.approx(df["contribution"].iloc[:-1].sum())
    more = W.on_alpha_change(300, 5, 0.2, 0.1, 0.2)
    assert more["contribution"].iloc[-1] < df["contribution"].iloc[-1]  # a larger α2 costs more near obstacles
    with pytest.raises(ValueError, match="alphas"):
        W.reward_breakdown((1, 2))


def test_perception_and_kalman_panels():
    err = W.perception_errors(n_frames=3)
    m = err.groupby("method")["error"].mean()
    assert m["IQR+MAD"] < m["raw min/max"]
    ks = W.kalman_speeds(n_frames=10)
    last = ks[ks["frame"] >= 6]
    acc = (last["dynamic_true"] == last["dynamic_estimate"]).mean()
    assert acc > 0.7
    from navlab.plotting import ch06 as P

    assert isinstance(P.box_errors(err), Figure)


def test_fper_snapshot():
    snap = W.fper_snapshot(steps=120, batch_size=32)
    assert snap["sizes"]["main"] == 120 and sum(snap["batch"].values()) == 32
    assert snap["sizes"]["obstacle"] <= snap["capacities"]["obstacle"]
    from navlab.plotting import ch06 as P

    assert isinstance(P.buffer_fill(snap["sizes"], snap["capacities"], snap["batch"]), Figure)
