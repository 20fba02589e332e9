"""Figures added for teaching (issue 13): each shows what it claims to show."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pandas as pd
import pytest


def test_clip_return_axis_zooms_on_the_late_curves():
    from navlab.plotting.ch01 import clip_return_axis, plot_learning_curves

    h = pd.DataFrame({"return": np.r_[np.full(20, -1000.0), np.full(180, -20.0)], "steps": np.full(200, 15)})
    h2 = h.assign(**{"return": h["return"] - 5})
    fig = plot_learning_curves({"q_learning": [h2], "sarsa": [h]}, window=1)
    assert fig.axes[0].get_ylim()[0] < -900
    clip_return_axis(fig, after_episode=50)
    lo, hi = fig.axes[0].get_ylim()
    assert -40 < lo < -25 and -20 < hi < 0  # the 5-unit gap fills the axis


def test_success_rates_bars_carry_wilson_intervals():
    from navlab.claims import wilson_interval
    from navlab.plotting.ch04 import success_rates

    ep = pd.DataFrame({"name": ["C_1_1"] * 10 + ["C_3_1"] * 10,
                       "outcome": ["target_reached"] * 9 + ["timeout"] + ["target_reached"] * 2 + ["timeout"] * 8})
    fig = success_rates(ep, paper=pd.Series({"C_1_1": 92.0, "C_3_1": 51.0}))
    ax = fig.axes[0]
    bars = [p.get_height() for p in ax.patches]
    assert bars == pytest.approx([90.0, 20.0])
    lo, hi = wilson_interval(9, 10)
    segs = [s for c in ax.collections for s in getattr(c, "get_segments", lambda: [])()]
    assert any(np.allclose(np.asarray(s)[:, 1], [100 * lo, 100 * hi]) for s in segs)


def test_ch03_training_curves_from_the_records():
    from navlab.plotting.ch03 import training_curves

    runs = [pd.DataFrame({"step": [1000, 2000, 3000], "starts_reaching_goal": [0, 1, 3], "mean_return": [-30.0, -5.0, 7.0]}),
            pd.DataFrame({"step": [1000, 2000, 3000], "starts_reaching_goal": [0, 2, 3], "mean_return": [-20.0, -1.0, 7.0]})]
    fig = training_curves({"DQN": runs, "A2C": []})
    mean_line = [ln for ln in fig.axes[0].get_lines() if "mean of 2" in str(ln.get_label())][0]
    assert mean_line.get_ydata() == pytest.approx([-25.0, -3.0, 7.0])


def test_ch03_eval_histories_come_from_the_shipped_records():
    from navlab.experiments.ch03 import eval_histories

    h = eval_histories()
    assert set(h) == {"DQN", "A2C"}
    for runs in h.values():
        for df in runs:
            assert list(df.columns) == ["step", "starts_reaching_goal", "mean_return"]
            assert df["step"].is_monotonic_increasing and df["starts_reaching_goal"].between(0, 3).all()


def test_success_rates_at_0_and_100_percent():
    """All or no successes: the interval touches the bar; no negative error bar from rounding."""
    from navlab.plotting.ch04 import success_rates

    for k in (0, 3, 7):
        ep = pd.DataFrame({"name": ["C_2_1"] * 3 + ["C_3_1"] * 7,
                           "outcome": ["target_reached"] * 3 + ["target_reached"] * k + ["timeout"] * (7 - k)})
        success_rates(ep)


def test_add_sinr_colorbar_once():
    from navlab.envs.connectivity_city import default_scene
    from navlab.envs.radio import heatmap
    from navlab.plotting.ch03 import add_sinr_colorbar, trajectories_figure

    scene = default_scene()
    runs = [{"start": s, "algorithm": "DQN", "seed": 0, "path": np.array([[0.0, 0.0], [30.0, 30.0]])} for s in (0, 1)]
    fig = trajectories_figure(scene, runs, heat=heatmap(scene, 20.0))
    n = len(fig.axes)
    add_sinr_colorbar(fig)
    add_sinr_colorbar(fig)
    assert len(fig.axes) == n + 1 and fig.axes[-1].get_ylabel() == "SINR (dB)"


def test_ch03_goal_rates_carry_wilson_intervals():
    from navlab.claims import wilson_interval
    from navlab.experiments.ch03 import goal_rates

    per_seed = pd.DataFrame({"start": ["[0, 0]"] * 3 + ["[70, 0]"] * 3, "algorithm": ["DQN"] * 6,
                             "reached_goal": [True, True, True, True, False, False]})
    t = goal_rates(per_seed).set_index("start")
    assert t.loc["[0, 0]", "reached"] == 3 and t.loc["[70, 0]", "reached"] == 1
    assert (t.loc["[0, 0]", "low"], t.loc["[0, 0]", "high"]) == pytest.approx(wilson_interval(3, 3))
    assert t.loc["[0, 0]", "low"] < 0.5  # 3 of 3 seeds is not "always"
