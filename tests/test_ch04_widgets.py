"""Widget callbacks of chapter 04 (plain functions) and the experiment's paper comparison."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from navlab.widgets import ch04 as w


def test_reward_field_matches_reward_terms():
    f = w.reward_field(1.0, 0.05, 5.0, 25.0, scenario="CA1", course_deg=0.0, resolution=21)
    assert f["reward"].shape == (21, 21)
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
    assert exp.train is not None and exp.default_seeds("quick") == [0]


def test_exercise_checks():
    import pandas as pd

    assert w.check_penalty_balance(None).startswith("not answered")
    right = 0.05 / np.exp(-((20 / 25) ** 4))
    assert w.check_penalty_balance(right).startswith("correct")
    with pytest.raises(AssertionError, match="cancel"):
        w.check_penalty_balance(0.05)
    summary = pd.DataFrame({"name": ["C_1_1", "C_3_1"], "target_reached": [95.0, 40.0]})
    assert w.check_ca1_choice("C_1_1", summary).startswith("correct")
    with pytest.raises(AssertionError, match="40.0"):
        w.check_ca1_choice("C_3_1", summary)
    with pytest.raises(AssertionError, match="not in"):
        w.check_ca1_choice("C_9_9", summary)
    assert "errors 1.0 m" in w.prediction_error((11.0, 1.0), (10.0, 1.2))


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


def test_check_findings_verdicts():
    import pandas as pd

    from navlab.envs.usv import grid_names
    from navlab.experiments import ch04

    def summary(success):
        rows = []
        for n in grid_names() + ["C_2_1_D1", "C_2_1_D2", "C_1_3_D1", "C_1_3_D2"]:
            oa = n.split("_")[1]
            ok = success(n)
            rows.append({"name": n, "target_reached": ok, "collision": 0.0, "step_limit": 100 - ok,
                         "exited_workspace": 0.0, "mean_velocity": {"1": 1.2, "2": 0.8, "3": 0.5}[oa],
                         "min_distance": {"1": 15.0, "2": 25.0, "3": 40.0}[oa]})
        return pd.DataFrame(rows)

    paperlike = summary(lambda n: 50.0 if n.startswith("C_3") else (100.0 if n.endswith("D2") else 95.0 if not n.endswith("D1") else 90.0))
    f = ch04.check_findings({"CA1": paperlike, "CA2": paperlike, "CA3": paperlike}).set_index("finding")["verdict"]
    assert f.iloc[0] == "holds" and f.iloc[1] == "holds" and f.iloc[2] == "holds" and f.iloc[3] == "holds"
    assert f.filter(like="D2").eq("holds").all()
    flat = summary(lambda n: 80.0)
    g = ch04.check_findings({"CA1": flat, "CA2": flat}).set_index("finding")["verdict"]
    assert g.iloc[0] == "does not hold" and g.filter(like="easier").eq("does not hold").all()
