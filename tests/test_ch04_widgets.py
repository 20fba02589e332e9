"""Widget callbacks of chapter 04 (plain functions) and the experiment's paper comparison. The exercise
checks are tested in tests/test_exercises_ch04.py."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from navlab.widgets import ch04 as w


def test_reward_field_matches_reward_terms():
    from navlab.envs.usv import RewardConfig, reward_terms

    f = w.reward_field(1.0, 0.05, 5.0, 25.0, scenario="CA1", course_deg=0.0, resolution=21)
    assert f["reward"].shape == (21, 21)
    # any inside point: Eqs. 10 + 11 for a craft there, on course 0°, with the map's obstacles
    cfg = RewardConfig(gamma_oa=1.0, gamma_tc=0.05, delta=5.0, beta=25.0)
    checked = 0
    for i, j in [(10, 10), (3, 12), (15, 6), (10, 17)]:
        x, y = f["x"][j], f["y"][i]
        if np.hypot(x, y) > 100.0:
            assert np.isnan(f["reward"][i, j])  # outside the workspace
            continue
        chi = 0.0 - np.arctan2(f["target"][1] - y, f["target"][0] - x)
        d = np.hypot(f["obstacles"][:, 0] - x, f["obstacles"][:, 1] - y)
        t = reward_terms(chi, d, cfg)
        assert f["reward"][i, j] == pytest.approx(t.target_course + t.obstacle_avoidance)
        checked += 1
    assert checked >= 3
    assert np.nanmax(f["target_course"]) <= 0.05 + 1e-12
    # the penalty is strongest at the buoys
    ob = f["obstacles"][0]
    i = np.argmin(np.abs(f["y"] - ob[1]))
    j = np.argmin(np.abs(f["x"] - ob[0]))
    assert f["obstacle_avoidance"][i, j] == pytest.approx(f["obstacle_avoidance"].min(), rel=0.2)


def test_higher_gamma_oa_widens_the_red_zone():
    low = w.reward_field(0.1, 0.05, resolution=31)
    high = w.reward_field(5.0, 0.05, resolution=31)
    assert np.nansum(high["reward"] < 0) > np.nansum(low["reward"] < 0)


def test_larger_beta_spreads_the_penalty():
    a = w.reward_field(1.0, 0.05, beta=10.0, resolution=31)
    b = w.reward_field(1.0, 0.05, beta=40.0, resolution=31)
    assert np.nansum(b["obstacle_avoidance"] < -0.1) > np.nansum(a["obstacle_avoidance"] < -0.1)


def test_on_reward_change_figure_and_error_message():
    fig = w.on_reward_change(1.0, 0.05, 5.0, 25.0, course_deg=30.0)
    assert isinstance(fig, Figure)
    msg = w.on_reward_change(-1.0, 0.05, 5.0, 25.0)
    assert isinstance(msg, str) and "gamma_oa" in msg
    assert "beta" in w.on_reward_change(1.0, 0.05, 5.0, 0.0)


def test_compare_agents_side_by_side():
    fig, metrics = w.compare_agents(["C_1_1", "C_3_1"], scenario="CA1", n_episodes=2)
    assert isinstance(fig, Figure) and list(metrics["name"]) == ["C_1_1", "C_3_1"]
    assert set(metrics["episodes"]) == {2}
    assert len(fig.axes) == 2 * 2  # one row of two episodes per agent
    paths, again = w.evaluate_side_by_side(["C_1_1", "C_3_1"], scenario="CA1", n_episodes=2)
    assert set(paths) == {"C_1_1", "C_3_1"} and all(len(p) == 2 for p in paths.values())
    pd.testing.assert_frame_equal(again, metrics)  # the same variations: the same numbers twice
    assert len(w.side_by_side_figure(paths, max_episodes=1).axes) == 2
    assert w.on_agents_change([], "CA1") == "pick one or more agents"
    with pytest.raises(ValueError, match="pick at least one"):
        w.compare_agents([], "CA1")


def test_compare_with_paper_labels_the_paper():
    import pandas as pd

    from navlab.experiments import ch04

    ep = pd.DataFrame({"name": ["C_1_1"] * 4, "seed": 0,
                       "outcome": ["target_reached", "target_reached", "collision", "step_limit"],
                       "mean_velocity": [1.0, 1.2, np.nan, np.nan], "min_distance": [10, 12, 1, 30]})
    t = ch04.compare_with_paper("CA1", ep, "smoke", [0])
    row = t.iloc[0]
    assert row["target_reached (ours, mean)"] == 50.0 and row["target_reached (paper: Table 2)"] == 92.0


def test_registry_finds_ch04():
    from navlab.experiments.base import get

    exp = get("ch04")
    assert exp.train is not None and exp.sweep is not None and exp.default_seeds("quick")[0] == 0


def test_plots_handle_empty_and_full_data():
    import pandas as pd

    from navlab.plotting import ch04 as plots

    ep = pd.DataFrame({"name": ["C_1_1", "C_1_1", "C_3_1_D1"], "seed": 0,
                       "outcome": ["target_reached", "collision", "target_reached"],
                       "mean_velocity": [1.0, np.nan, 0.7], "min_distance": [10.0, 1.0, 30.0],
                       "min_ttc": [12.0, 0.5, np.nan], "pet": [np.nan, 3.0, np.nan]})
    for fig in (plots.boxplots(ep), plots.ttc_pet(ep), plots.ttc_pet(ep.assign(pet=np.nan)),
                plots.speed_clearance(__import__("navlab.experiments.ch04", fromlist=["x"]).summarise(ep))):
        fig.savefig(__import__("io").BytesIO(), format="png")


def test_episode_readout_shows_the_trade_off_of_the_weights():
    """A large γ_OA against a small γ_TC pays for the detour; a large γ_TC for the straight line."""
    import pytest

    from navlab.envs.usv import RewardConfigError
    from navlab.widgets.ch04 import episode_readout

    timid = episode_readout(5.0, 0.025, 5.0, 25.0).set_index("path")["return"]
    eager = episode_readout(0.1, 0.5, 5.0, 25.0).set_index("path")["return"]
    assert timid.idxmax() != "straight" and eager.idxmax() == "straight"
    ro = episode_readout(1.0, 0.05, 5.0, 25.0)
    assert (ro["return"] - (ro["sum_R_TC"] + ro["sum_R_OA"] + ro["terminal"])).abs().max() < 1e-9
    assert (ro["sum_R_OA"] <= 0).all() and (ro["sum_R_TC"] > 0).all()
    with pytest.raises((RewardConfigError, ValueError)):
        episode_readout(-1.0, 0.05, 5.0, 25.0)


def test_training_curves_plot_mean_and_spread_over_seeds():
    import pandas as pd

    from navlab.plotting import ch04 as plots

    rows = [{"name": n, "seed": s, "timestep": t, "success": min(1.0, t / 40_000 + 0.1 * s), "return": float(t)}
            for n in ("C_1_1", "C_3_1") for s in (0, 1, 2) for t in (5_000, 20_000, 40_000)]
    fig = plots.training_curves(pd.DataFrame(rows))
    ax1, _, ax3 = fig.axes[:3]
    line = ax1.get_lines()[0]
    assert list(line.get_xdata()) == [5_000, 20_000, 40_000]
    # the line is the mean over the three seeds, in percent, and the band is drawn
    assert line.get_ydata()[0] == pytest.approx(100 * (0.125 + 0.225 + 0.325) / 3)
    assert len(ax1.collections) == 1 and len(ax3.collections) == 1
    assert "n=3" in ax1.get_legend().get_texts()[0].get_text()
    one = plots.training_curves(pd.DataFrame([r for r in rows if r["seed"] == 0]))
    assert len(one.axes[0].collections) == 0  # one seed: no spread to draw
    plots.training_curves(pd.DataFrame(columns=["name", "seed", "timestep", "success", "return"]))
    with pytest.raises(ValueError, match="metric"):
        plots.training_curves(pd.DataFrame(rows), metric="loss")
