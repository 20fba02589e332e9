"""ch03 and ch04 claims under the rules for universal claims and for power (the paper's own rates).

Each test builds a small synthetic case that the old rule decided differently and says how the old code decided
it (the old code joined every claim over starts / γ_OA steps with ``claims.combine``, judged "both reach the goal"
with its own yes/partly/no, and passed no paper rates to ``claims.rate_greater``)."""

import pandas as pd
import pytest

from navlab import claims as C
from navlab.envs.usv import grid_names
from navlab.experiments import ch03, ch04


# ------------------------------------------------------------------------------------------------ ch03
def _flights(values: dict, seeds=(0, 1, 2), reached=None) -> pd.DataFrame:
    """Fake ch03 per-seed metrics. ``values[(start, algorithm)][metric]`` = one value per seed (list) or one
    value for all; defaults: avg 27 dB, best 30 dB, distance 500 m. ``reached[(start, algorithm)]``: one bool per
    seed (default all True)."""
    rows = []
    for s in ch03.START_LABELS:
        for a in ch03.ALGORITHMS:
            v = {"avg_sinr_db": 27.0, "best_sinr_db": 30.0, "flight_distance_m": 500.0,
                 **values.get((s, a), {})}
            for j, seed in enumerate(seeds):
                pick = lambda x: x[j] if isinstance(x, (list, tuple)) else x
                ok = (reached or {}).get((s, a), [True] * len(seeds))[j]
                rows.append({"start": s, "algorithm": a, "seed": seed, "worst_sinr_db": 10.0, "reached_goal": ok,
                             **{m: float(pick(x)) + 0.01 * j for m, x in v.items()}})
    return pd.DataFrame(rows)


def _ch03(ours, start):
    t = ch03.claims(ours)
    return t[t["claim"].str.startswith(start)].iloc[0]


S0, S70, S200 = ch03.START_LABELS


def test_ch03_higher_sinr_from_every_start_is_refuted_by_one_start():
    # A2C higher beyond the spread at [70, 0] and [200, 0]; DQN higher beyond it at [0, 0]
    ours = _flights({(S0, "A2C"): {"avg_sinr_db": 26.0}, (S0, "DQN"): {"avg_sinr_db": 28.0},
                     (S70, "A2C"): {"avg_sinr_db": 29.0}, (S200, "A2C"): {"avg_sinr_db": 29.0}})
    per = {s: C.greater(ours[(ours.start == s) & (ours.algorithm == "A2C")]["avg_sinr_db"],
                        ours[(ours.start == s) & (ours.algorithm == "DQN")]["avg_sinr_db"]) for s in ch03.START_LABELS}
    assert [d.holds for d in per.values()] == ["no", "yes", "yes"]
    assert C.combine(per).holds == "partly"  # OLD code: combine over the starts: "partly"
    row = _ch03(ours, "A2C keeps a higher average SINR")
    assert row["holds"] == "no" and row["evidence"].startswith("rule: universal claim")


def test_ch03_similar_distances_refuted_where_the_old_rule_said_undetermined():
    # docs/ch03.md's quick case: 5.3-5.6 % apart at two starts ("no" there), the third inside the spread
    ours = _flights({(S0, "DQN"): {"flight_distance_m": 570.0}, (S0, "A2C"): {"flight_distance_m": 540.0},
                     (S70, "DQN"): {"flight_distance_m": 540.0}, (S70, "A2C"): {"flight_distance_m": 510.0},
                     (S200, "DQN"): {"flight_distance_m": [470.0, 490.0, 510.0]},
                     (S200, "A2C"): {"flight_distance_m": 480.0}})
    per = {s: C.similar(ours[(ours.start == s) & (ours.algorithm == "A2C")]["flight_distance_m"],
                        ours[(ours.start == s) & (ours.algorithm == "DQN")]["flight_distance_m"], 0.05, relative=True)
           for s in ch03.START_LABELS}
    assert [d.holds for d in per.values()] == ["no", "no", "undetermined"]
    assert C.combine(per).holds == "undetermined"  # OLD code: no "yes" among the starts -> "undetermined"
    assert _ch03(ours, "over similar flight distances")["holds"] == "no"


def test_ch03_same_best_sinr_needs_every_start():
    # within 0.5 dB at two starts; at [70, 0] the spread straddles the tolerance
    ours = _flights({(S70, "DQN"): {"best_sinr_db": [29.3, 29.9, 30.5]}, (S70, "A2C"): {"best_sinr_db": 30.3}})
    per = {s: C.similar(ours[(ours.start == s) & (ours.algorithm == "A2C")]["best_sinr_db"],
                        ours[(ours.start == s) & (ours.algorithm == "DQN")]["best_sinr_db"], 0.5)
           for s in ch03.START_LABELS}
    assert [d.holds for d in per.values()] == ["yes", "undetermined", "yes"]
    assert C.combine(per).holds == "partly"  # OLD code: "partly"
    row = _ch03(ours, "both reach the same best SINR")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.INSIDE_NOISE


def test_ch03_one_failed_flight_refutes_reaching_the_goal_from_every_start():
    # 17 of 18 flights reach the goal. OLD code: its own rule, some but not all flights -> "partly"
    ours = _flights({}, reached={(S70, "DQN"): [True, False, True]})
    row = _ch03(ours, "both reach the goal from every start")
    assert row["holds"] == "no" and row["ours"] == "17/18 flights reach the goal"
    assert row["evidence"].startswith("rule: universal claim") and "[70, 0] DQN: no" in row["evidence"]
    assert _ch03(_flights({}), "both reach the goal from every start")["holds"] == "yes"
    # no start flown by both algorithms: nothing to decide (the old code called 0/0 flights a "yes")
    one_algorithm = _flights({})[lambda d: d.algorithm == "A2C"]
    assert set(ch03.claims(one_algorithm)["holds"]) == {"undetermined"}


# ------------------------------------------------------------------------------------------------ ch04
def _episodes(success: dict, n: int = 200, seeds=(0,), other: str = "collision", velocity=None, distance=None):
    """Fake ch04 episodes: ``success[name]`` a rate; per-agent ``velocity`` / ``distance`` of its successes
    (default: the γ_OA row's 2.0 - 0.5 i m/s and 10 + i m)."""
    rows = []
    for seed in seeds:
        for name, rate in success.items():
            k = int(round(rate * n))
            row = int(name[2]) if name.startswith("C_") else 1
            v = (velocity or {}).get(name, 2.0 - 0.5 * row)
            d = (distance or {}).get(name, 10.0 + row)
            for i in range(n):
                rows.append({"name": name, "seed": seed, "outcome": "target_reached" if i < k else other,
                             "min_distance": d + 0.01 * seed + 0.001 * (i % 7), "mean_velocity": v + 0.01 * seed})
    return pd.DataFrame(rows)


def _ch04(episodes, start):
    t = ch04.claims(episodes)
    return t[t["claim"].str.startswith(start)].iloc[0]


def _steps(ep, metric, higher):
    rows = ch04._row_means(ep, metric)
    return {(a, b): C.greater(rows[j], rows[i], higher_is_better=higher)
            for (i, a), (j, b) in zip((("1", 0.1), ("2", 1)), (("2", 1), ("3", 5)))}


def test_ch04_a_monotone_trend_over_gamma_oa_needs_every_step():
    grid = grid_names()
    # minimum distance rises from γ_OA 0.1 to 1 (11 -> 20 m) but falls from 1 to 5 (20 -> 15 m), beyond the spread
    dist = {g: {"1": 11.0, "2": 20.0, "3": 15.0}[g[2]] for g in grid}
    ep = _episodes({g: 0.9 for g in grid}, distance=dist, seeds=(0, 1, 2))
    steps = _steps(ep, "min_distance", True)
    assert [d.holds for d in steps.values()] == ["yes", "no"]
    assert C.combine(steps).holds == "partly"  # OLD code: combine over the steps of γ_OA -> "partly"
    row = _ch04({"CA1": ep}, "CA1: a larger γ_OA keeps a larger minimum distance")
    assert row["holds"] == "no" and row["evidence"].startswith("rule: universal claim")
    # slower from 0.1 to 1 beyond the spread, 1 -> 5 inside it (the quick agents' case in docs/ch04.md)
    vel = {g: {"1": 1.5, "2": 0.8, "3": 0.8}[g[2]] for g in grid}
    ep = _episodes({g: 0.9 for g in grid}, velocity=vel, seeds=(0, 1, 2))
    steps = _steps(ep, "mean_velocity", False)
    assert [d.holds for d in steps.values()] == ["yes", "undetermined"]
    assert C.combine(steps).holds == "partly"  # OLD code: "partly"
    row = _ch04({"CA1": ep}, "CA1: a larger γ_OA makes the agent slower")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.INSIDE_NOISE


def test_ch04_ca2_98_percent_is_a_claim_on_most_agents():
    # §3.2: "most achieving target-reaching rates above 98%": not a universal claim, so one agent below 98 %
    # does not refute it (every() would say "no"); the claim is worded as the paper words it
    assert "most" in ch04.CA2_MOST_98 and "all nine" in ch04.CA2_MOST_98
    grid = grid_names()
    ep = _episodes({g: (0.9 if g == "C_1_1" else 1.0) for g in grid})
    per = {g: C.rate_at_least(*ch04._counts(ep, [g]), 0.98) for g in grid}
    assert C.every(per).holds == "no"
    row = _ch04({"CA2": ep}, "CA2: most grid agents")
    assert row["holds"] == "partly" and "claim on most agents" in row["evidence"]


def test_ch04_d2_gain_is_underpowered_at_the_papers_rates():
    # CA1's D rows: paper 98.5 % -> 100 %, which 200 episodes per arm cannot separate (required_n = 500)
    grid = grid_names()
    ep = _episodes({**{g: 0.9 for g in grid}, "C_2_1_D1": 0.985, "C_2_1_D2": 1.0})
    old = C.rate_greater(200, 200, 197, 200, names=("D2", "D1"))
    assert old.why == C.INSIDE_NOISE and "power not assessed" in old.evidence  # OLD code: no paper rates
    row = _ch04({"CA1": ep}, "CA1: D2 retraining")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.UNDERPOWERED
    need = C.required_n(ch04._paper_rate("CA1", ["C_2_1_D2"]), ch04._paper_rate("CA1", ["C_2_1_D1"]))
    assert need == 500 and f"n = {need} episodes" in row["evidence"]
    # CA3's D rows: paper 91.0 % -> 98.5 % needs 139 episodes per arm; 200 have it, so an overlap is noise
    ep3 = _episodes({**{g: 0.9 for g in grid}, "C_2_1_D1": 0.9, "C_2_1_D2": 0.92})
    row = _ch04({"CA3": ep3}, "CA3: D2 retraining")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.INSIDE_NOISE
    assert "we have 200 and 200, so the paper's gap would have shown" in row["evidence"]


def test_ch04_rate_claims_assess_power_at_the_papers_rates():
    grid = grid_names()
    high, low = ("C_3_1", "C_3_2"), ("C_1_1", "C_1_2", "C_1_3")
    # CA1, high γ_OA fails more than γ_OA = 0.1: paper 63.5 % vs 7.2 % (separable from 12 episodes per arm).
    # ours 8 % vs 7 % over 200 episodes each: the paper's gap would have shown, so inside the noise
    ep = _episodes({g: (0.92 if g in high else 0.93 if g in low else 0.9) for g in grid}, other="step_limit")
    row = _ch04({"CA1": ep}, "CA1: high γ_OA against low γ_TC")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.INSIDE_NOISE
    assert "at the paper's rates 63.5 % vs 7.2 %" in row["evidence"]
    # with 5 episodes per agent the same overlap is underpowered (10 and 15 episodes, below 12 per arm)
    few = _episodes({g: (0.8 if g in high else 1.0) for g in grid}, n=5, other="step_limit")
    row = _ch04({"CA1": few}, "CA1: high γ_OA against low γ_TC")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.UNDERPOWERED
    # CA2 easier than CA1: paper 99.7 % vs 78.5 % over the whole grid (31 per arm); 3 episodes per agent
    # (27 per scenario: 27/27 vs 24/27 overlap) are too few. OLD code: "inside the noise, power not assessed"
    ca1 = _episodes({g: (0.67 if g.endswith("_1") else 1.0) for g in grid}, n=3)
    row = _ch04({"CA1": ca1, "CA2": _episodes({g: 1.0 for g in grid}, n=3)}, "CA2 is easier than CA1")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.UNDERPOWERED
    assert "at the paper's rates 99.7 % vs 78.5 %" in row["evidence"]
    # CA3, collision the primary failure: paper 2.9 % vs 0.8 % needs 561 per arm; 1800 episodes have it
    ep3 = _episodes({g: 0.98 for g in grid}, other="collision")
    ep3.loc[ep3.index[ep3["outcome"] == "collision"][::2], "outcome"] = "step_limit"
    row = _ch04({"CA3": ep3}, "CA3: the primary failure mode")
    assert row["holds"] == "undetermined" and C.why_of(row["holds"], row["evidence"]) == C.INSIDE_NOISE


def test_ch04_paper_rates_come_from_the_papers_tables():
    from navlab import papers

    t2 = papers.table(ch04.STUDY, "table2").set_index("name")
    assert ch04._paper_rate("CA1", ["C_2_1_D1"]) == pytest.approx(t2.loc["C_2_1_D1", "target_reached"] / 100)
    fail = ("collision", "step_limit", "exited_workspace")
    assert ch04._paper_rate("CA1", ["C_3_1", "C_3_2"], fail) == pytest.approx(
        t2.loc[["C_3_1", "C_3_2"], list(fail)].to_numpy().sum() / 200)
