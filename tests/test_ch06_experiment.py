"""Chapter 06 experiment: train → store → Tables 1-3 + claims, on a tiny budget and an isolated store."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from navlab import pretrained
from navlab.budget import PerBudget
from navlab.claims import CLAIM_COLUMNS, HOLDS
from navlab.experiments import ch06

TINY = dataclasses.replace(ch06.CONFIG("smoke"), stage_steps=(60, 20, 20), random_steps=20, max_steps=40,
                           net_arch=(16,), batch_size=16, buffer_size=800, eval_episodes=1)


@pytest.fixture
def tiny(monkeypatch, tmp_path):
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path / "user"))
    monkeypatch.setattr(pretrained, "shipped_dir", lambda chapter: tmp_path / "shipped" / chapter)
    monkeypatch.setattr(ch06, "CONFIG", PerBudget(smoke=TINY, quick=TINY, full=TINY))
    return tmp_path


def test_without_agents_every_claim_is_undetermined(tiny):
    res = ch06.run("smoke", [0], progress=False, train_missing=False)
    assert list(res.claims.columns) == list(CLAIM_COLUMNS)
    assert set(res.claims["holds"]) == {"undetermined"}
    assert "navlab train ch06" in res.claims["evidence"].iloc[0]
    t1 = res.tables["table1_vs_paper"]
    assert {"YOPO", "EGO-Planner"} <= set(t1["method"])  # paper-only rows kept
    assert len(res.extra["missing"]) == len(ch06._table_agents())


@pytest.mark.slow
def test_run_trains_evaluates_and_judges(tiny):
    res = ch06.run("smoke", [0], progress=False, train_missing=True, sweep_dir=tiny / "sweep")
    assert set(res.claims["holds"]) <= set(HOLDS) and len(res.claims) == 5
    t1 = res.tables["table1_vs_paper"]
    ours = t1.dropna(subset=["episodes"])
    assert len(ours) == 9 and set(ours["method"]) == {"SaferSAC", "SAC", "TD3"}
    assert ours["SR"].between(0, 100).all() and ours["SPL"].between(0, 1).all()
    assert ours["SR_paper"].notna().all()
    t2, t3 = res.tables["table2_vs_paper"], res.tables["table3_vs_paper"]
    assert t2["episodes"].notna().sum() == 4 and t3["episodes"].notna().sum() == 6
    # the sweep engine wrote one result file per ablation / θ run (resumable)
    assert len(list((tiny / "sweep").glob("*.json"))) == 3 + 5
    # every agent is in the store with its record, training history and quality floor
    recs = {r.name: r for r in pretrained.list_pretrained("ch06")}
    assert len(recs) == len(ch06._table_agents())
    r = recs["safersac_s0"]
    assert r.algorithm_path == "navlab.agents.safersac.algorithm:SaferSAC" and r.extra["actor_loss"]
    assert "quality_floor" in r.extra and r.extra["stage_start"] == [0, 60, 80]
    # a second run loads the stored agents and gives the same tables
    again = ch06.run("smoke", [0], progress=False, train_missing=False, sweep_dir=tiny / "sweep2")
    pd.testing.assert_frame_equal(res.tables["table1_vs_paper"], again.tables["table1_vs_paper"])
    pd.testing.assert_frame_equal(res.tables["table3_vs_paper"], again.tables["table3_vs_paper"])


def test_train_is_resumable(tiny):
    paths = ch06.train("smoke", [0], progress=False, agents=["td3"])
    mtime = paths[0].stat().st_mtime_ns
    again = ch06.train("smoke", [0], progress=False, agents=["td3"])
    assert again[0] == paths[0] and again[0].stat().st_mtime_ns == mtime  # kept, not retrained


def _episodes(counts, n=30):
    rows = []
    for agent, k in counts.items():
        for level in ("map1", "map2", "map3"):
            for e in range(n):
                rows.append({"agent": agent, "map": level, "episode": e, "return": 0.0, "success": e < k,
                             "collision": e >= k, "time": 20.0, "shortest": 40.0, "path": 50.0, "outcome": "x"})
    return pd.DataFrame(rows)


def test_claim_rules_accept_the_paper_ranking_and_reject_the_reverse():
    good = ch06.claims(_episodes({"safersac": 28, "sac": 15, "td3": 3}), {}, [])
    assert good.iloc[0]["holds"] == "yes"
    bad = ch06.claims(_episodes({"safersac": 3, "sac": 15, "td3": 28}), {}, [])
    assert bad.iloc[0]["holds"] == "no"
    close = ch06.claims(_episodes({"safersac": 16, "sac": 15, "td3": 14}), {}, [])
    assert close.iloc[0]["holds"] == "undetermined"  # inside the binomial intervals
    assert good.iloc[1]["holds"] == "undetermined" and "not available" in good.iloc[1]["evidence"]


def test_spl_and_summary_columns():
    ep = pd.DataFrame([{"agent": "sac", "map": "map2", "episode": 0, "return": 5.0, "success": True,
                        "collision": False, "time": 10.0, "shortest": 40.0, "path": 50.0},
                       {"agent": "sac", "map": "map2", "episode": 1, "return": -20.0, "success": False,
                        "collision": True, "time": 3.0, "shortest": 40.0, "path": 10.0}])
    s = ch06.summarise(ep).iloc[0]
    assert s["SR"] == 50 and s["CR"] == 50 and s["NT"] == 10 and s["SPL"] == pytest.approx(0.4)
    assert s["method"] == "SAC" and s["map"] == "Map 2"
