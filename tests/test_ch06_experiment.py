"""Chapter 06 experiment: train → store → Tables 1-3 + claims, on a tiny budget and an isolated store."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from navlab import pretrained
from navlab.claims import CLAIM_COLUMNS, HOLDS
from navlab.experiments import ch06

TINY = dataclasses.replace(ch06.CONFIG.smoke, stage_steps=(60, 20, 20), random_steps=20, max_steps=40,
                           net_arch=(16,), batch_size=16, buffer_size=800, eval_episodes=1)


@pytest.fixture
def tiny(monkeypatch, tmp_path):
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path / "user"))
    monkeypatch.setattr(pretrained, "shipped_dir", lambda chapter: tmp_path / "shipped" / chapter)
    return tmp_path


def test_without_agents_every_claim_is_undetermined(tiny):
    res = ch06.run("smoke", [0], progress=False, train_missing=False, cfg=TINY)
    assert list(res.claims.columns) == list(CLAIM_COLUMNS)
    assert set(res.claims["holds"]) == {"undetermined"}
    assert "navlab train ch06" in res.claims["evidence"].iloc[0]
    t1 = res.tables["table1_vs_paper"]
    assert {"YOPO", "EGO-Planner"} <= set(t1["method"])  # paper-only rows kept
    assert list(t1["method"][:5]) == ["SaferSAC", "YOPO", "EGO-Planner", "SAC", "TD3"]  # the paper's row order
    assert len(res.extra["missing"]) == len(ch06._table_agents())


def test_with_training_off_run_shows_the_agents_there_are(tiny):
    """Under no_training (``navlab report --no-train``) a missing agent is left out, not an error: a full set that
    is still being trained shows the shipped agents it has, and the claims that need the others name them."""
    trained = ch06.train("smoke", [0], progress=False, agents=["td3"], cfg=TINY, ship=True)
    assert trained and "shipped" in str(trained[0])
    with pretrained.no_training():
        res = ch06.run("smoke", [0], progress=False, cfg=TINY)
    ours = res.tables["table1_vs_paper"].dropna(subset=["episodes"])
    assert set(ours["method"]) == {"TD3"} and len(ours) == 3  # TD3 on the three maps, nothing else
    assert "td3_s0" not in res.extra["missing"] and "sac_s0" in res.extra["missing"]
    assert set(res.claims["holds"]) == {"undetermined"}
    assert res.claims["evidence"].str.contains("agents not available: safersac_s0, sac_s0 ").any()  # what is missing, by name


@pytest.mark.slow
def test_run_trains_evaluates_and_judges(tiny):
    res = ch06.run("smoke", [0], progress=False, train_missing=True, sweep_dir=tiny / "sweep", cfg=TINY)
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
    again = ch06.run("smoke", [0], progress=False, train_missing=False, sweep_dir=tiny / "sweep2", cfg=TINY)
    pd.testing.assert_frame_equal(res.tables["table1_vs_paper"], again.tables["table1_vs_paper"])
    pd.testing.assert_frame_equal(res.tables["table3_vs_paper"], again.tables["table3_vs_paper"])


def test_train_is_resumable(tiny):
    paths = ch06.train("smoke", [0], progress=False, agents=["td3"], cfg=TINY)
    mtime = paths[0].stat().st_mtime_ns
    again = ch06.train("smoke", [0], progress=False, agents=["td3"], cfg=TINY)
    assert again[0] == paths[0] and again[0].stat().st_mtime_ns == mtime  # kept, not retrained


def _episodes(counts, n=10, seeds=(0, 1, 2)):
    """Fake episodes: ``counts[agent]`` successes out of ``n`` tasks per map and seed (an int, or one per seed)."""
    rows = []
    for agent, ks in counts.items():
        for j, seed in enumerate(seeds):
            k = ks[j] if isinstance(ks, (list, tuple)) else ks
            for level in ("map1", "map2", "map3"):
                for e in range(n):
                    rows.append({"agent": agent, "map": level, "episode": e, "return": 0.0, "success": e < k,
                                 "collision": e >= k, "time": 20.0, "shortest": 40.0, "path": 50.0, "outcome": "x",
                                 "seed": seed})
    return pd.DataFrame(rows)


def test_claim_rules_accept_the_paper_ranking_and_reject_the_reverse():
    good = ch06.claims(_episodes({"safersac": [10, 9, 9], "sac": [5, 4, 6], "td3": [1, 0, 2]}), {}, [])
    assert good.iloc[0]["holds"] == "yes"
    bad = ch06.claims(_episodes({"safersac": [1, 0, 2], "sac": [5, 4, 6], "td3": [10, 9, 9]}), {}, [])
    assert bad.iloc[0]["holds"] == "no"
    close = ch06.claims(_episodes({"safersac": 6, "sac": 5, "td3": 4}), {}, [])
    assert close.iloc[0]["holds"] == "undetermined"  # inside the binomial intervals
    assert good.iloc[1]["holds"] == "undetermined" and "not available" in good.iloc[1]["evidence"]


def test_an_agent_missing_at_one_seed_leaves_table_1_undetermined():
    # the ranking the previous test accepts, but SAC's seed 2 could not be loaded: the old rule looked at agent names
    # only and judged SaferSAC's and TD3's three seeds against SAC's two ("yes"); a table compares like with like
    eps = _episodes({"safersac": [10, 9, 9], "sac": [5, 4, 6], "td3": [1, 0, 2]})
    eps = eps[~((eps["agent"] == "sac") & (eps["seed"] == 2))]
    out = ch06.claims(eps, {}, ["sac_full_s2"])
    assert out.iloc[0]["holds"] == "undetermined"
    assert "agents not available: sac_full_s2" in out.iloc[0]["evidence"]
    assert out.iloc[0]["evidence"].startswith("rule: ")  # the report shows a rule for every verdict
    # what is in is still shown, each rate with its own number of seeds
    assert "SAC 45 % (2 seed(s))" in out.iloc[0]["ours"] and "TD3 10 % (3 seed(s))" in out.iloc[0]["ours"]
    assert ch06.claims(eps, {}, []).iloc[0]["holds"] == "yes"  # what the name-only check said
    # the smoothness claim waits too, but shows the roughness of the records there are (NaN ones left out)
    rec = lambda v: SimpleNamespace(extra={"actor_loss_roughness": {"advanced": v}})  # noqa: E731
    records = {"safersac": [rec(4.5), rec(4.6), rec(float("nan"))], "sac": [rec(6.0), rec(6.2)], "td3": []}
    smooth = ch06.claims(eps, records, ["sac_full_s2"]).set_index("claim").loc[ch06.CLAIM_SMOOTH]
    assert smooth["holds"] == "undetermined" and "sac_full_s2" in smooth["evidence"]
    assert smooth["ours"] == "SaferSAC 4.55 ± 0.0707 (n=2), SAC 6.1 ± 0.141 (n=2)"


def test_one_seed_never_decides_a_success_rate_claim():
    # 30/30 against 0/30 on one seed: the Wilson intervals are far apart, but one seed decides nothing
    one = _episodes({"safersac": 30, "sac": 15, "td3": 0}, n=30, seeds=(0,))
    assert ch06.sr_greater(one, "safersac", "sac", "map2").holds == "undetermined"
    assert ch06.claims(one, {}, []).iloc[0]["holds"] == "undetermined"


def test_sr_greater_needs_both_the_pooled_interval_and_the_seed_spread():
    # pooled 20/30 vs 10/30 overlap in Wilson terms? no: check a case where seeds agree but intervals overlap
    eps = _episodes({"safersac": [7, 7, 8], "sac": [5, 5, 6], "td3": 0})
    d = ch06.sr_greater(eps, "safersac", "sac", "map1")
    assert d.holds == "undetermined" and "pooled: undetermined" in d.evidence and "per seed: yes" in d.evidence
    # intervals apart but one seed reverses the order: the seed spread overlaps
    eps = _episodes({"safersac": [10, 10, 2], "sac": [3, 2, 3], "td3": 0})
    d = ch06.sr_greater(eps, "safersac", "sac", "map1")
    assert d.holds == "undetermined" and "pooled: yes" in d.evidence and d.evidence.startswith("rule:")
    eps = _episodes({"safersac": [10, 10, 9], "sac": [3, 2, 3], "td3": 0})
    assert ch06.sr_greater(eps, "safersac", "sac", "map1").holds == "yes"
    assert ch06.sr_greater(eps, "sac", "safersac", "map1").holds == "no"


def test_seed_spread_gives_the_std_over_seeds():
    eps = _episodes({"sac": [4, 6, 8]})
    sd = ch06.seed_spread(eps)
    row = sd[(sd["agent"] == "sac") & (sd["map"] == "Map 1")].iloc[0]
    assert row["seeds"] == 3 and row["SR_sd"] == pytest.approx(20.0)  # 40, 60, 80 %
    assert ch06.summarise(eps).iloc[0]["SR"] == pytest.approx(60.0)  # pooled = mean over seeds


def test_tables_2_3_use_the_ablation_seeds_and_the_full_sweep_enumerates_every_agent():
    assert ch06.ablation_seeds("quick") == [0] and ch06.ablation_seeds("full") == [0, 1, 2]
    assert ch06.agents_for_seed("quick", 1) == list(ch06.TABLE1_AGENTS)
    assert len(ch06.agents_for_seed("quick", 0)) == 11
    runs = ch06.sweep_runs("full", [0, 1, 2], {})
    assert len(runs) == 33 and len({r.run_id for r in runs}) == 33
    assert {r.params["agent"] for r in runs} == set(ch06._table_agents())
    assert len(ch06.sweep_runs("quick", [0, 1, 2], {})) == 11 + 3 + 3
    with pytest.raises(ValueError, match="unknown agents"):
        ch06.sweep_runs("full", [0], {"agents": "safersac,ppo"})


def test_spl_and_summary_columns():
    ep = pd.DataFrame([{"agent": "sac", "map": "map2", "episode": 0, "return": 5.0, "success": True,
                        "collision": False, "time": 10.0, "shortest": 40.0, "path": 50.0},
                       {"agent": "sac", "map": "map2", "episode": 1, "return": -20.0, "success": False,
                        "collision": True, "time": 3.0, "shortest": 40.0, "path": 10.0}])
    s = ch06.summarise(ep).iloc[0]
    assert s["SR"] == 50 and s["CR"] == 50 and s["NT"] == 10 and s["SPL"] == pytest.approx(0.4)
    assert s["method"] == "SAC" and s["map"] == "Map 2"
