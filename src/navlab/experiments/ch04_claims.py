"""The paper's headline findings (§3.1-3.3, Tables 2-4, Figs. 8, 10, 13) judged on chapter 04's episodes.

:func:`claims` returns the schema of :mod:`navlab.claims`: each claim as the paper states it, the paper's
number from its tables, ours, and the rule's verdict (Wilson intervals, spread over seeds, power).
"""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from navlab import claims as C
from navlab.envs.usv import grid_names
from navlab.experiments.ch04_config import DISTURBED_AGENT, PAPER_TABLE, SCENARIOS, STUDY

#: §3.2's claim on CA2, worded as the paper words it ("most"), and what Table 3 shows
CA2_MOST_98 = ("CA2: most grid agents reach the target in more than 98 % of episodes (§3.2: 'most achieving "
               "target-reaching rates above 98%'; Table 3: all nine ≥ 98 %)")


def _counts(ep: pd.DataFrame, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",)) -> tuple[int, int]:
    """(episodes of agents ``names`` whose outcome is one of ``outcomes``, all their episodes)."""
    g = ep[ep["name"].isin(list(names))]
    return int(g["outcome"].isin(list(outcomes)).sum()), len(g)


def _per_seed_rates(ep: pd.DataFrame, names: Sequence[str], outcomes: Sequence[str]) -> list[float]:
    g = ep[ep["name"].isin(list(names))]
    return [float(s["outcome"].isin(list(outcomes)).mean()) for _, s in g.groupby("seed")]


def _paper_counts(scenario: str, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",),
                  n: int = 200) -> tuple[int, int]:
    """The same counts from the paper's percentages (200 evaluation episodes per agent)."""
    from navlab.papers import table

    paper = table(STUDY, PAPER_TABLE[scenario]).set_index("name")
    k = sum(round(float(paper.loc[name, list(outcomes)].sum()) * n / 100) for name in names)
    return int(k), n * len(names)


def _paper_rate(scenario: str, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",)) -> float:
    """The paper's rate of ``outcomes`` over agents ``names`` (a fraction, from its table; :func:`_paper_counts`)."""
    k, n = _paper_counts(scenario, names, outcomes)
    return k / n


def _rate_claim(ep: pd.DataFrame, names_a: Sequence[str], names_b: Sequence[str], outcomes_a: Sequence[str],
                outcomes_b: Sequence[str] | None = None, labels: Sequence[str] = ("A", "B"),
                paper: tuple[float, float] | None = None) -> C.Decision:
    """``A``'s rate of ``outcomes_a`` above ``B``'s rate of ``outcomes_b`` (default the same outcomes).

    One seed: :func:`navlab.claims.rate_greater` on the pooled episodes (Wilson 95 % intervals). Two
    or more seeds: that rule AND :func:`navlab.claims.greater` on the per-seed rates must agree (a
    difference inside the spread over seeds is not a yes). ``paper``: the paper's own two rates (fractions,
    :func:`_paper_rate`), so that overlapping intervals say *underpowered* (fewer episodes than
    :func:`navlab.claims.required_n` at the paper's rates) or *inside the noise* (enough of them)."""
    outcomes_b = outcomes_a if outcomes_b is None else outcomes_b
    ka, na = _counts(ep, names_a, outcomes_a)
    kb, nb = _counts(ep, names_b, outcomes_b)
    pooled = C.rate_greater(ka, na, kb, nb, names=labels, paper=paper)
    if ep["seed"].nunique() < 2:
        return pooled
    per = C.greater(_per_seed_rates(ep, names_a, outcomes_a), _per_seed_rates(ep, names_b, outcomes_b), names=labels)
    return _both(pooled, per)


def _both(pooled: C.Decision, per_seed: C.Decision) -> C.Decision:
    return C.agree({"pooled": pooled, "over seeds": per_seed},
                   rule="pooled Wilson 95 % intervals and the spread over seeds must agree")


def _row_means(ep: pd.DataFrame, metric: str) -> dict[str, list[float]]:
    """Per γ_OA row (C_1_*, C_2_*, C_3_*) the means of ``metric`` over successful episodes, one
    value per (agent, seed): the replicates of the trend claims."""
    ok = ep[ep["outcome"] == "target_reached"]
    by = ok.groupby(["name", "seed"])[metric].mean()
    out: dict[str, list[float]] = {i: [] for i in "123"}
    for (name, _), v in by.items():
        if name in grid_names():
            out[name.split("_")[1]].append(float(v))
    return out


def speed_clearance_correlation(ep: pd.DataFrame) -> list[float]:
    """Per seed, the Spearman rank correlation across the grid agents between mean minimum distance and
    mean velocity (successful episodes; agents with at least 5 successes). Fig. 8b's trade-off is a
    negative value."""
    from scipy.stats import spearmanr

    ok = ep[(ep["outcome"] == "target_reached") & ep["name"].isin(grid_names())]
    values = []
    for _, g in ok.groupby("seed"):
        agg = g.groupby("name").agg(d=("min_distance", "mean"), v=("mean_velocity", "mean"), k=("outcome", "size"))
        agg = agg[agg["k"] >= 5].dropna()
        if len(agg) >= 4:
            values.append(float(spearmanr(agg["d"], agg["v"]).statistic))
    return values


def claims(episodes: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The paper's headline findings judged on our episodes (schema of :mod:`navlab.claims`).

    Each claim is worded as the paper states it (§3.1-3.3, Tables 2-4, Figs. 8, 10, 13); the paper's
    column gives the same quantity computed from its tables. Rates are compared with Wilson 95 %
    intervals, and with several seeds the per-seed rates must also differ beyond their spread
    (:func:`_rate_claim`), so 5 % against 9 % over 200 episodes is not a "yes"; each rate comparison gets the
    paper's own two rates (:func:`_paper_rate`), so an undetermined one says *underpowered* or *inside the
    noise* (:func:`navlab.claims.required_n`). Trends over γ_OA compare the rows of the grid, each (agent,
    seed) being a replicate (:func:`navlab.claims.greater`), and a monotone trend must hold at every step
    (:func:`navlab.claims.every`). "Most CA2 agents above 98 %" is §3.2's own "most", a claim on most cases
    (:func:`navlab.claims.combine`).

    Args:
        episodes: scenario -> per-episode frame (columns of :func:`evaluate` plus ``name`` and
            ``seed``), e.g. the ``<scenario>_episodes`` tables of :func:`run`.
    """
    grid = grid_names()
    rows = []
    high, low = ("C_3_1", "C_3_2"), ("C_1_1", "C_1_2", "C_1_3")
    fail = ("collision", "step_limit", "exited_workspace")
    episodes = {s: (e if "seed" in e else e.assign(seed=0)) for s, e in episodes.items()}
    # a scenario without evaluated agents still gets its rows, each "undetermined" (no episodes)
    empty = pd.DataFrame({"name": pd.Series(dtype=str), "seed": pd.Series(dtype=int), "outcome": pd.Series(dtype=str),
                          "min_distance": pd.Series(dtype=float), "mean_velocity": pd.Series(dtype=float)})
    episodes = {s: episodes.get(s, empty) for s in SCENARIOS}
    if "CA1" in episodes:
        ep = episodes["CA1"]
        kh, nh = _counts(ep, high, fail)
        kl, nl = _counts(ep, low, fail)
        pkh, pnh = _paper_counts("CA1", high, fail)
        pkl, pnl = _paper_counts("CA1", low, fail)
        rows.append(C.claim(
            "CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*) (§3.1)",
            f"failure {100 * pkh / pnh:.1f} % vs {100 * pkl / pnl:.1f} % (Table 2)",
            f"failure {C.fmt_rate(kh, nh)} vs {C.fmt_rate(kl, nl)}",
            _rate_claim(ep, high, low, fail, labels=("C_3_1/C_3_2 failure", "C_1_* failure"),
                        paper=(pkh / pnh, pkl / pnl))))
        k_te, n_f = _counts(ep, high, ("step_limit", "exited_workspace"))
        k_col, _ = _counts(ep, high, ("collision",))
        p_te, p_n = _paper_counts("CA1", high, ("step_limit", "exited_workspace"))
        p_col, _ = _paper_counts("CA1", high, ("collision",))
        rows.append(C.claim(
            "CA1: those failures are time-outs and workspace exits, not collisions (§3.1)",
            f"time-out + exit {p_te} episodes, collision {p_col} (of 400, Table 2)",
            f"time-out + exit {k_te}, collision {k_col} (of {n_f})",
            _rate_claim(ep, high, high, ("step_limit", "exited_workspace"), ("collision",),
                        labels=("time-out + exit", "collision"),
                        paper=(p_te / p_n, p_col / p_n)) if k_te + k_col else
            C.undetermined("rule: shares among failures; no failure to classify")))
        k_ex, n_ex = _counts(ep, ["C_3_2"], ("exited_workspace",))
        pk_ex, pn_ex = _paper_counts("CA1", ["C_3_2"], ("exited_workspace",))
        per = _per_seed_rates(ep, ["C_3_2"], ("exited_workspace",))
        d_ex = C.rate_at_least(k_ex, n_ex, 0.5, name="C_3_2 exit rate")
        if len(per) >= 2:
            d_ex = _both(d_ex, C.above(per, 0.5, name="C_3_2 exit rate over seeds"))
        rows.append(C.claim(
            "CA1: C_3_2 frequently exits the workspace (§3.1; Table 2: in most episodes)",
            f"{100 * pk_ex / pn_ex:.1f} % (Table 2)", C.fmt_rate(k_ex, n_ex), d_ex))
        for metric, label, higher, unit in (("min_distance", "keeps a larger minimum distance", True, "m"),
                                             ("mean_velocity", "makes the agent slower", False, "m/s")):
            rows_ = _row_means(ep, metric)
            pairs = {f"γ_OA {a}→{b}": C.greater(rows_[j], rows_[i], names=(f"γ_OA={b}", f"γ_OA={a}"),
                                                higher_is_better=higher)
                     for (i, a), (j, b) in zip((("1", 0.1), ("2", 1)), (("2", 1), ("3", 5)))
                     if rows_[i] and rows_[j]}
            ours = ", ".join(f"γ_OA={[0.1, 1, 5][int(i) - 1]}: {C.fmt_spread(v)} {unit}" for i, v in rows_.items() if v)
            rows.append(C.claim(
                f"CA1: a larger γ_OA {label} (successful episodes; §3.1, Fig. 8a)",
                "trend of Fig. 8a (box plots; no numbers given)", ours or "no successful episode",
                # a monotone trend needs every step of γ_OA: one step the wrong way refutes it
                C.every(pairs, what="steps of γ_OA") if pairs else
                C.undetermined("rule: per-(agent, seed) means; fewer than two rows with successful episodes")))
        rho = speed_clearance_correlation(ep)
        rows.append(C.claim(
            "CA1: higher velocities go with smaller minimum distances across the agents (§3.1, Fig. 8b)",
            "trend of Fig. 8b (scatter; no numbers given)",
            f"Spearman ρ(distance, velocity) per seed: {C.fmt_spread(rho)}" if rho else "too few successful agents",
            C.below(rho, 0.0, name="Spearman ρ per seed") if len(rho) >= 2 else
            C.undetermined(f"rule: Spearman ρ per seed below 0 beyond its spread, at least 2 seeds; "
                           f"{len(rho)} seed(s) with 4 or more successful agents")))
    if "CA1" in episodes and "CA2" in episodes:
        # the same agents on both sides (the whole grid when both are complete), seeds pooled
        both = [g for g in grid if g in set(episodes["CA1"]["name"]) and g in set(episodes["CA2"]["name"])]
        k1, n1 = _counts(episodes["CA1"], both)
        k2, n2 = _counts(episodes["CA2"], both)
        p1, pn1 = _paper_counts("CA1", grid)
        p2, pn2 = _paper_counts("CA2", grid)
        # the paper's rates over the same agents as ours, for the power of the comparison
        paper_same = (_paper_rate("CA2", both), _paper_rate("CA1", both)) if both else None
        which = "" if len(both) == len(grid) else f" (only {', '.join(both) or 'no agent'} trained in both)"
        rows.append(C.claim("CA2 is easier than CA1: dynamic obstacles are avoided more effectively than static "
                            "ones (success over the whole grid, §3.2)",
                            f"CA2 {100 * p2 / pn2:.1f} %, CA1 {100 * p1 / pn1:.1f} % (Tables 2-3)",
                            f"CA2 {C.fmt_rate(k2, n2)}, CA1 {C.fmt_rate(k1, n1)}{which}",
                            C.rate_greater(k2, n2, k1, n1, names=("CA2", "CA1"), paper=paper_same)))
    if "CA2" in episodes:
        from navlab.papers import table

        ep2 = episodes["CA2"]
        per = {n: _counts(ep2, [n]) for n in grid}
        paper2 = table(STUDY, "table3").set_index("name")
        # §3.2 claims "most" agents above 98 % ("Across all parameterizations, the agents demonstrate high
        # reliability, with most achieving target-reaching rates above 98% without disturbances"), not all
        # nine (although Table 3 has all nine at >= 98.5 %): a claim on most cases, so combine(), not every().
        # It is a claim about the nine agents: any agent without episodes leaves it undetermined (combine()
        # alone would call one evaluated agent at 100 % a "yes", or 1 yes + 8 missing a "partly")
        missing = [n for n, (_, n_) in per.items() if not n_]
        agents98 = C.combine({n: C.rate_at_least(k, n_, 0.98, name=n) for n, (k, n_) in per.items()}, what="agents")
        if missing:
            agents98 = C.undetermined(f"rule: most of the nine grid agents at least 98 % with its Wilson 95 % interval; "
                                      f"{len(missing)}/{len(grid)} agents without episodes ({', '.join(missing)}); "
                                      f"{agents98.evidence}")
        rows.append(C.claim(CA2_MOST_98,
                            f"lowest {paper2.loc[grid, 'target_reached'].min():.1f} % (Table 3)",
                            (f"lowest {min(100 * k / n for k, n in per.values() if n):.1f} %"
                             f"{f' ({len(grid) - len(missing)} of {len(grid)} agents)' if missing else ''}"
                             if len(missing) < len(grid) else "not evaluated"),
                            agents98))
    if "CA3" in episodes:
        ep3 = episodes["CA3"]
        k_col, n3 = _counts(ep3, grid, ("collision",))
        k_te, _ = _counts(ep3, grid, ("step_limit", "exited_workspace"))
        p_col, p_n = _paper_counts("CA3", grid, ("collision",))
        p_te, _ = _paper_counts("CA3", grid, ("step_limit", "exited_workspace"))
        rows.append(C.claim("CA3: the primary failure mode is collision, not time-outs or workspace exits (§3.3)",
                            f"collision {p_col}, time-out + exit {p_te} episodes (of 1800, Table 4)",
                            f"collision {k_col}, time-out + exit {k_te} (of {n3})",
                            _rate_claim(ep3, grid, grid, ("collision",), ("step_limit", "exited_workspace"),
                                        labels=("collision", "time-out + exit"),
                                        paper=(p_col / p_n, p_te / p_n))
                            if k_col + k_te else
                            C.undetermined("rule: shares among failures; no failure to classify")))
    for s, d in DISTURBED_AGENT.items():
        if s in episodes:
            k1, n1 = _counts(episodes[s], [f"{d}_D1"])
            k2, n2 = _counts(episodes[s], [f"{d}_D2"])
            p1, pn1 = _paper_counts(s, [f"{d}_D1"])
            p2, pn2 = _paper_counts(s, [f"{d}_D2"])
            note = {"CA1": "; the paper: 'the gains in success rate are rather small'", "CA2": "", "CA3": ""}[s]
            rows.append(C.claim(f"{s}: D2 retraining raises success under disturbance above D1 ({d})",
                                f"D1 {p1 / 2:.1f} %, D2 {p2 / 2:.1f} % (Table {PAPER_TABLE[s][-1]}{note})",
                                f"D1 {C.fmt_rate(k1, n1)}, D2 {C.fmt_rate(k2, n2)}",
                                C.rate_greater(k2, n2, k1, n1, names=("D2", "D1"), paper=(p2 / pn2, p1 / pn1))))
    return C.claims_table(rows)
