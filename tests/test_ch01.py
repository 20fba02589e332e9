import pandas as pd
import pytest

from navlab.experiments import ExperimentResult, ch01, get
from navlab.seeding import seed_everything

TIMING = ["train_time_s"]


def test_same_seed_same_tables():
    """The ch01 experiment twice at smoke: identical tables (timings aside)."""
    a = ch01.run(budget="smoke", seeds=[0, 1], progress=False, figures=False)
    b = ch01.run(budget="smoke", seeds=[0, 1], progress=False, figures=False)
    pd.testing.assert_frame_equal(a.tables["summary"].drop(columns=TIMING), b.tables["summary"].drop(columns=TIMING))
    c = ch01.run(budget="smoke", seeds=[2], progress=False, figures=False, maps=["cliff_world"])
    assert set(c.tables["summary"]["seed"]) == {2}
    t2 = a.tables["table2_environment_1"]
    assert "path_length (paper: Table 2)" in t2 and "exploration_time_min (paper: Table 2)" in t2
    claims = a.claims
    assert tuple(claims.columns) == ("claim", "paper", "ours", "holds", "evidence")
    assert set(claims["holds"]) <= {"yes", "partly", "no", "undetermined"}
    edge = claims[claims["claim"].str.contains("cliff edge")]
    assert len(edge) == 1 and edge["claim"].iloc[0].startswith("cliff world")  # only the cliff world has a cliff
    pd.testing.assert_frame_equal(a.claims.drop(index=a.claims.index[a.claims["claim"].str.contains("time")]),
                                  b.claims.drop(index=b.claims.index[b.claims["claim"].str.contains("time")]))


def test_claims_follow_the_noise_rule():
    """A difference inside the spread over seeds is not a yes; a clear one is; one seed decides nothing."""
    def summary(q_len, s_len):
        rows = []
        for algo, lens in (("q_learning", q_len), ("sarsa", s_len)):
            for seed, n in enumerate(lens):
                rows.append({"map": "environment_1", "algorithm": algo, "seed": seed, "path_length": n,
                             "reached_goal": True, "bfs_length": 42, "cliff_side_cells": float("nan"),
                             "episodes_to_convergence": 100.0, "episodes": 1500, "train_time_s": 1.0,
                             "train_steps": 30_000})
        return pd.DataFrame(rows)

    def holds(q_len, s_len):
        c = ch01.claims(summary(q_len, s_len))
        return c.set_index("claim")["holds"]["Environment 1: Q-learning's greedy path is shorter than SARSA's"]

    assert holds([42, 42, 43], [60, 62, 64]) == "yes"
    assert holds([42, 50, 58], [48, 52, 60]) == "undetermined"  # inside the spread
    assert holds([60, 62, 64], [42, 42, 43]) == "no"
    assert holds([42], [62]) == "undetermined"  # one seed decides nothing

    # exploration time is judged on training steps (exact, any machine), not on compute seconds
    frame = summary([42, 42, 43], [42, 42, 43])
    frame.loc[frame.algorithm == "sarsa", "train_steps"] = [60_000, 61_000, 62_000]
    frame.loc[frame.algorithm == "sarsa", "train_time_s"] = 0.5  # SARSA "faster" on the clock: ignored
    row = ch01.claims(frame).set_index("claim").loc["Environment 1: Q-learning needs less exploration time than SARSA"]
    assert row["holds"] == "yes" and "training steps" in row["ours"]


def test_cliff_side_cells_counts_cells_beside_the_cliff():
    from navlab.envs import GridWorld

    env = GridWorld.from_text("....\n....\nSCCG\n")
    assert ch01.cliff_side_cells(env, [(2, 0), (1, 0), (1, 1), (1, 2), (1, 3), (2, 3)]) == 2
    assert ch01.cliff_side_cells(env, [(2, 0), (1, 0), (0, 0), (0, 1), (0, 2), (0, 3), (1, 3), (2, 3)]) == 0


def test_registered_and_seeds_per_budget():
    exp = get("ch01")
    assert exp.default_seeds("smoke") == [0, 1]
    assert len(exp.default_seeds("quick")) >= 10


def test_unknown_map_is_rejected():
    with pytest.raises(ValueError, match="atlantis"):
        ch01.run(budget="smoke", seeds=[0], maps=["atlantis"], progress=False)


def test_save_is_all_or_nothing(tmp_path):
    good = pd.DataFrame({"x": [1]})

    class Broken:
        def savefig(self, *a, **k):
            raise RuntimeError("disk full")

    from navlab.claims import Decision, claim, claims_table

    claims = claims_table([claim("c", "p", "o", Decision("undetermined", "rule: r; n"))])
    res = ExperimentResult("t", "smoke", [0], tables={"good": good}, figures={"bad": Broken()}, claims=claims)
    with pytest.raises(RuntimeError):
        res.save(tmp_path / "out")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]
    ok = ExperimentResult("t", "smoke", [0], tables={"good": good}, claims=claims)
    assert [p.name for p in ok.save(tmp_path / "out")] == ["good.csv", "claims.csv", "meta.json"]
    with pytest.raises(ValueError, match="no claims table"):
        ExperimentResult("t", "smoke", [0], tables={"good": good}).save(tmp_path / "other")


def test_seed_everything_validates_and_is_reproducible():
    import numpy as np
    import torch

    g1 = seed_everything(5)
    t1 = torch.rand(2)
    g2 = seed_everything(5)
    assert np.array_equal(g1.random(3), g2.random(3)) and torch.equal(t1, torch.rand(2))
    with pytest.raises(ValueError, match="non-negative"):
        seed_everything(-1)


def test_config_values_are_those_of_the_per_field_config():
    """One Ch01Config per budget (issue #20) with the values the per-field PerBudgets had, and the
    budget-string entry points notebook 01 and the benchmark call (``SEEDS(BUDGET)``, ``SETUPS[m].episodes(BUDGET)``)."""
    import dataclasses

    old = {"smoke": ({"cliff_world": 500, "environment_1": 800, "environment_2": 800}, [0, 1], 150),
           "quick": ({"cliff_world": 3000, "environment_1": 1500, "environment_2": 1500}, list(range(10)), 800),
           "full": ({"cliff_world": 10000, "environment_1": 5000, "environment_2": 5000}, list(range(30)), 3000)}
    for budget, (episodes, seeds, panel) in old.items():
        cfg = ch01.CONFIG(budget)
        assert dict(cfg.episodes) == episodes and list(cfg.seeds) == seeds and cfg.panel_episodes == panel
        assert cfg.budget == budget and set(cfg.episodes) == set(ch01.SETUPS)
        assert ch01.SEEDS(budget) == ch01.default_seeds(budget) == get("ch01").default_seeds(budget) == seeds
        assert {m: s.episodes(budget) for m, s in ch01.SETUPS.items()} == episodes
        assert dataclasses.replace(cfg, budget="custom") == cfg  # the label is left out of comparisons


def test_train_one_takes_its_episodes_from_the_config():
    import dataclasses

    small = dataclasses.replace(ch01.CONFIG.smoke, episodes={**ch01.CONFIG.smoke.episodes, "cliff_world": 7})
    _, res = ch01.train_one(ch01.SETUPS["cliff_world"], "sarsa", 0, small)
    assert len(res.history) == 7
