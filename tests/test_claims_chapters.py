"""The chapters' claims under the rules for universal claims, power and facts true by construction.

Each test builds a case the old rule decided wrongly and says how the old code decided it."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from navlab import claims as C
from navlab import papers
from navlab.experiments import ch02, ch05, ch06


# ------------------------------------------------------------------------------------------------ ch06
def _episodes(counts, n=10, seeds=(0, 1, 2), times=None):
    """Fake ch06 episodes. ``counts[agent]``: successes of ``n`` tasks per map and seed: an int, a list per
    seed, or a dict map → (int or list). ``times[agent]``: flight time, an int or a dict map → value."""
    rows = []
    for agent, spec in counts.items():
        for level in ("map1", "map2", "map3"):
            ks = spec[level] if isinstance(spec, dict) else spec
            for j, seed in enumerate(seeds):
                k = ks[j] if isinstance(ks, (list, tuple)) else ks
                t = (times or {}).get(agent, 20.0)
                t = t[level] if isinstance(t, dict) else t
                for e in range(n):
                    rows.append({"agent": agent, "map": level, "episode": e, "return": 0.0, "success": e < k,
                                 "collision": e >= k, "time": float(t) * (1 + 0.002 * j), "shortest": 40.0,
                                 "path": 50.0, "outcome": "x", "seed": seed})
    return pd.DataFrame(rows)


def _row(table, start):
    return table[table["claim"].str.startswith(start)].iloc[0]


def test_ch06_success_rate_on_every_map_is_refuted_by_one_map():
    # Map 1 reverses SaferSAC > SAC beyond both noises; Maps 2-3 are inside the noise.
    # OLD code: combine per map ({no, yes} -> partly) and over maps ({partly, und, und} -> partly): "partly".
    eps = _episodes({"safersac": {"map1": [1, 0, 2], "map2": 5, "map3": 5},
                     "sac": {"map1": [9, 10, 9], "map2": 5, "map3": 5},
                     "td3": {"map1": [1, 0, 1], "map2": 5, "map3": 5}})
    row = _row(ch06.claims(eps, {}, []), "Success rate SaferSAC > SAC > TD3")
    assert row["holds"] == "no"
    assert row["evidence"].startswith("rule: universal claim")


def test_ch06_success_rate_verdicts_use_the_papers_rates_for_power():
    rates = ch06.paper_success_rates()
    t1 = papers.table("safersac", "table1")
    sr = float(t1[(t1["map"] == "Map 2") & (t1["method"] == "SaferSAC")]["SR"].iloc[0]) / 100
    assert rates["table1"][("map2", "safersac")] == pytest.approx(sr)  # read from the paper's table, not typed in
    assert rates["table2"]["safersac_wo_aasp"] == pytest.approx(0.6333)
    assert rates["table3"]["safersac_theta5"] == pytest.approx(0.50) and rates["table3"]["safersac"] == pytest.approx(0.9333)
    paper = (rates["table1"][("map2", "safersac")], rates["table1"][("map2", "sac")])
    need = C.required_n(*paper)
    # OLD code: both verdicts were "undetermined: the intervals overlap", with nothing about power
    one_seed = _episodes({"safersac": 6, "sac": 5, "td3": 4}, seeds=(0,))
    d = ch06.sr_greater(one_seed, "safersac", "sac", "map2", paper=paper)
    assert d.holds == "undetermined" and d.why == C.UNDERPOWERED and f"n = {need} episodes" in d.evidence
    enough = _episodes({"safersac": [6, 5, 6], "sac": [5, 6, 5], "td3": 4}, n=max(need, 10))
    d = ch06.sr_greater(enough, "safersac", "sac", "map2", paper=paper)
    assert d.holds == "undetermined" and d.why == C.INSIDE_NOISE
    # the claims table says it too: 10 tasks x 1 seed is below what the paper's own rates need on every map
    row = _row(ch06.claims(one_seed, {}, []), "Success rate SaferSAC > SAC > TD3")
    assert row["holds"] == "undetermined" and row["evidence"].endswith("[undetermined: underpowered]")


def test_ch06_actor_loss_smoothest_is_universal():
    # rougher than SAC beyond the spread, inside the spread against TD3.
    # OLD code: combine({no, undetermined}) -> "undetermined"; SaferSAC is not the smoothest: "no".
    rec = lambda v: SimpleNamespace(extra={"actor_loss_roughness": {"advanced": v}})
    records = {"safersac": [rec(v) for v in (2.0, 2.1, 2.2)], "sac": [rec(v) for v in (1.0, 1.1, 1.0)],
               "td3": [rec(v) for v in (1.5, 2.5, 3.5)]}
    row = _row(ch06.claims(_episodes({"safersac": 5, "sac": 5, "td3": 5}), records, []), "SaferSAC's actor loss")
    assert row["holds"] == "no"


def test_ch06_travel_time_is_judged_per_map():
    # SaferSAC is slower on Map 1 (ratio 1.02 on every seed), faster on Maps 2-3 (0.7).
    times = {"safersac": {"map1": 20.4, "map2": 14.0, "map3": 14.0}, "sac": 20.0, "td3": 20.0}
    eps = _episodes({"safersac": 10, "sac": 10, "td3": 10}, times=times)
    nt = {n: eps[(eps["agent"] == n) & eps["success"]].groupby("map")["time"].mean() for n in ("safersac", "sac")}
    old = C.below((nt["safersac"] / nt["sac"]).dropna().values, 1.0, name="NT ratio")
    assert old.holds == "yes"  # OLD code: the 3 maps' ratios pooled as replicates, 0.81 ± 0.18 < 1: "yes"
    row = _row(ch06.claims(eps, {}, []), "SaferSAC navigates faster")
    assert row["holds"] == "no" and "Map 1: no" in row["evidence"]
    assert "own successful flights only" in row["claim"]  # the bias of the paper's NT is stated


def test_ch06_travel_time_on_common_tasks_removes_the_selection_bias():
    # SaferSAC reaches all 10 tasks (task k takes 10 + k s), SAC only the 5 quickest ones, at the same times:
    # over their own successes SaferSAC looks 21 % slower; on the tasks both reached they are equal
    rows = [{"agent": a, "map": "map1", "episode": k, "success": a == "safersac" or k < 5, "time": 10.0 + k,
             "seed": s} for a in ("safersac", "sac") for k in range(10) for s in (0, 1)]
    eps = pd.DataFrame(rows)
    own = eps[eps["success"]].groupby("agent")["time"].mean()
    assert own["safersac"] / own["sac"] == pytest.approx(14.5 / 12)
    ratios, n_tasks = ch06.nt_common_ratios(eps, "map1")
    assert ratios == [pytest.approx(1.0)] * 2 and n_tasks == 10


# ------------------------------------------------------------------------------------------------ ch05
def _clf(f1):
    """Fake classifier scores: ``f1[name]`` = test F1 per evaluation test."""
    return pd.DataFrame([{"split": "paper", "set": "test", "classifier": c, "test": t, "f1_c1": v, "f1_c2": v}
                         for c, vals in f1.items() for t, v in enumerate(vals)])


def test_ch05_every_cnn_must_beat_the_linear_models():
    # CNN1 loses to the linear models beyond the spread, CNN2 is inside it.
    # OLD code: combine({no, undetermined}) -> "undetermined"; "every CNN beats them" is refuted: "no".
    clf = _clf({"CNN1": [0.950, 0.951, 0.952], "CNN2": [0.960, 0.966, 0.972],
                "L2R-LR": [0.961, 0.962, 0.963], "L-SVM": [0.964, 0.965, 0.966]})
    row = [r for r in ch05.classifier_claims(clf) if r["claim"].startswith("Every CNN")][0]
    assert row["holds"] == "no" and row["evidence"].startswith("rule: universal claim")


def test_ch05_a_universal_claim_over_a_subset_of_the_cnns_is_not_yes():
    """At full the shipped fits are a subset of the paper's scale (data/sweeps/ch05_classifiers_full): a CNN without
    its fits is an undetermined case, so "every CNN" cannot be "yes" on the CNNs that ran; one that ran and lost
    still refutes it."""
    from dataclasses import replace

    cfg = replace(ch05.CONFIG.full, clf_tests=3, cnns=("CNN1", "CNN5", "CNN6"))
    lin = {"L2R-LR": [0.961, 0.962, 0.963], "L-SVM": [0.964, 0.965, 0.966]}
    clf = _clf({"CNN5": [0.980, 0.981, 0.982], "CNN6": [0.975, 0.976, 0.977], **lin}).assign(ms_per_image=1.0)
    old = [r for r in ch05.classifier_claims(clf) if r["claim"].startswith("Every CNN")][0]
    assert old["holds"] == "yes"  # OLD: judged on the CNNs that happen to be in, CNN1 never fitted
    row = [r for r in ch05.classifier_claims(clf, cfg) if r["claim"].startswith("Every CNN")][0]
    assert row["holds"] == "undetermined" and "CNN1: not every fit is in" in row["evidence"]
    assert "not fitted: CNN1" in row["ours"]
    # a CNN with 2 of its 3 fits is not judged either
    part = clf[~((clf.classifier == "CNN6") & (clf.test == 2))]
    row = [r for r in ch05.classifier_claims(part, cfg) if r["claim"].startswith("Every CNN")][0]
    assert row["holds"] == "undetermined" and "CNN6 2/3" in row["evidence"]
    # ... while a fitted CNN that loses refutes the claim, missing ones or not
    lost = _clf({"CNN5": [0.950, 0.951, 0.952], "CNN6": [0.975, 0.976, 0.977], **lin})
    row = [r for r in ch05.classifier_claims(lost, cfg) if r["claim"].startswith("Every CNN")][0]
    assert row["holds"] == "no"
    # Fig. 8's trade-off and the filter-size pair need every classifier: undetermined, not dropped
    rows = {r["claim"].split(" (")[0]: r for r in ch05.classifier_claims(clf, cfg)}
    assert rows["CNN5 is the best speed-accuracy trade-off"]["holds"] == "undetermined"
    assert "CNN1 0/3" in rows["CNN5 is the best speed-accuracy trade-off"]["evidence"]


def _curve(q_early, q_late, n=200, ret=0.5):
    return [[i, ret, (q_early if i < n // 2 else q_late) + 0.01 * np.sin(i), 0.0] for i in range(n)]


def test_ch05_q_rises_is_judged_within_each_seed():
    # seed 2's Q falls (26 -> 25) well beyond its own noise; the other two rise a lot.
    curves = {0: _curve(10, 30), 1: _curve(10, 31), 2: _curve(26, 25)}
    stats = {s: ch05.training_curve_stats(c) for s, c in curves.items()}
    old = C.greater([v["q_late"] for v in stats.values()], [v["q_early"] for v in stats.values()])
    assert old.holds == "yes"  # OLD code: seeds' early and late means compared across seeds: "yes"
    assert ch05.q_rises_within_seeds(curves).holds == "no"
    # seeds on very different Q scales, each rising by 1 beyond its own noise: across seeds the scales swamp it
    curves = {0: _curve(10, 11), 1: _curve(100, 101), 2: _curve(50, 51)}
    stats = {s: ch05.training_curve_stats(c) for s, c in curves.items()}
    old = C.greater([v["q_late"] for v in stats.values()], [v["q_early"] for v in stats.values()])
    assert old.holds == "undetermined"  # OLD code: "undetermined"
    assert ch05.q_rises_within_seeds(curves).holds == "yes"
    flat = {0: _curve(10, 10), 1: _curve(10, 10)}
    assert ch05.q_rises_within_seeds(flat).holds != "yes"


# ------------------------------------------------------------------------------------------------ ch02
def _hist(q_before, q_after, loss_before, loss_after, seeds=(0, 1, 2)):
    rows = []
    for j, s in enumerate(seeds):
        for t in range(102_000, 200_001, 2_000):
            after = t > 150_000
            jitter = 1 + 0.01 * j + 0.005 * np.sin(t)
            rows.append({"seed": s, "timestep": t, "max_q": (q_after if after else q_before) * jitter,
                         "loss": (loss_after if after else loss_before) * jitter})
    return pd.DataFrame(rows)


def test_ch02_a_loss_growing_with_the_q_scale_is_not_divergence():
    # Q triples between the windows and the square loss grows 9-fold with it: nothing but a change of scale
    hist = _hist(q_before=2.0, q_after=6.0, loss_before=0.01, loss_after=0.09)
    old = C.greater(ch02._window_means(hist, "loss", 150_000, 200_000), ch02._window_means(hist, "loss", 100_000, 150_000))
    assert old.holds == "yes"  # OLD rule (the raw loss rises beyond the spread): "yes, it diverges"
    assert ch02.loss_diverges(hist).holds != "yes"
    # the Huber loss in its linear range grows only 3-fold: not a divergence either
    assert ch02.loss_diverges(_hist(2.0, 6.0, 0.5, 1.5)).holds != "yes"
    # a loss that grows while Q holds steady is a divergence
    assert ch02.loss_diverges(_hist(2.0, 2.0, 0.01, 0.09)).holds == "yes"
    assert ch02.loss_diverges(_hist(2.0, 2.0, 0.09, 0.01)).holds == "no"
    # and the claims table applies the new rule
    ev = pd.DataFrame({"policy": ["dqn", "random", "straight", "reactive"] * 2, "seed": [0] * 4 + [1] * 4,
                       "distance_m": 20.0, "collision_free": False})
    scenes = pd.DataFrame({"scene": ["one_tree", "two_trees"], "policy": "dqn", "success": True, "seed": 0,
                           "offset_m": 0.0, "collided": False})
    c = ch02.make_claims("full", ev, _hist(2.0, 6.0, 0.01, 0.09), scenes, ch02.ultrasonic_table(2, 20, 5))
    assert _row(c, "the loss diverges")["holds"] != "yes"


def test_ch02_facts_true_by_construction_are_marked_so():
    # OLD code: "max Q rises" and "a reading costs < 0.2 s" were plain "yes" (or undetermined) verdicts, as if
    # they were reproduced findings; both hold by construction
    ev = pd.DataFrame({"policy": ["dqn", "random", "straight", "reactive"] * 2, "seed": [0] * 4 + [1] * 4,
                       "distance_m": 20.0, "collision_free": False})
    scenes = pd.DataFrame({"scene": ["one_tree", "two_trees"], "policy": "dqn", "success": True, "seed": 0,
                           "offset_m": 0.0, "collided": False})
    hist = pd.DataFrame({"seed": [0, 0, 1, 1], "timestep": [1, 10, 1, 10], "loss": 1.0, "max_q": [1.0, 2.0, 1.0, 2.0]})
    c = ch02.make_claims("quick", ev, hist, scenes, ch02.ultrasonic_table(2, 20, 5))
    for start in ("the maximum Q-value rises", "a filtered reading costs less than 0.2 s"):
        row = _row(c, start)
        assert row["holds"] == "yes" and C.why_of(row["holds"], row["evidence"]) == C.BY_CONSTRUCTION, start
    assert "1/(1 − 0.95) = 20" in _row(c, "the maximum Q-value")["evidence"]
    assert ch02.reading_time_bound() < 0.2
    assert ch02.reading_time_bound() == pytest.approx(5 * (2 * 450 / 34.6575 * 1e-3 + 10e-6 + 8 / 40e3 + 0.002), rel=1e-3)
