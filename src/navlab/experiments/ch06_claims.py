"""Chapter 06's claims: the paper's findings (Tables 1-3, Figs. 5-6) judged on our episodes with :mod:`navlab.claims`.

Success-rate comparisons need both the pooled Wilson intervals and the per-seed ranges to agree
(:func:`sr_greater`); every claim is universal (every map, every step of a ranking, every other θ, both rivals),
so its cases are joined with :func:`navlab.claims.every`.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.envs.aero.ch06 import VALIDATION
from navlab.experiments.ch06_config import (AGENTS, MAP_LABELS, STUDY, TABLE1_AGENTS, TABLE2_AGENTS, TABLE3_AGENTS,
                                            THETAS, agent_key)
from navlab.experiments.ch06_eval import summarise
from navlab.experiments.ch06_train import record_roughness

__all__ = ["CLAIM_SR", "CLAIM_ABLATION", "CLAIM_THETA", "CLAIM_SMOOTH", "CLAIM_NT", "paper_success_rates",
           "sr_greater", "nt_common_ratios", "claims"]


CLAIM_SR = "Success rate SaferSAC > SAC > TD3 on every validation map"
CLAIM_ABLATION = "Removing AASP costs most success, then FPER, then SI (Map 2)"
CLAIM_THETA = "θ_obs = 8 m gives the highest success rate (an inverted U over 5-10 m)"
CLAIM_SMOOTH = "SaferSAC's actor loss is the smoothest (std of its step-to-step change, advanced stage)"
CLAIM_NT = ("SaferSAC navigates faster than SAC on every validation map (NT ratio < 1), judged per map on the tasks "
            "both reached: the paper's NT averages each method over its own successful flights only, so each is timed "
            "on a different set of tasks (the less successful method only on those it could do, often the easier ones), "
            "a bias that can favour the less successful method; the paper's absolute NT imply mean speeds ≈ 5.6 m/s, above its own 5 m/s limit, so only "
            "ratios are compared")


def _rates(episodes: pd.DataFrame, agent: str, level: str = "map2") -> tuple[int, int]:
    g = episodes[(episodes["agent"] == agent) & (episodes["map"] == level)]
    return int(g["success"].sum()), len(g)


def _seed_rates(episodes: pd.DataFrame, agent: str, level: str = "map2") -> list[float]:
    """Success rate (%) of ``agent`` on ``level`` per seed (one value when the episodes carry no seed)."""
    g = episodes[(episodes["agent"] == agent) & (episodes["map"] == level)]
    if not len(g):
        return []
    if "seed" not in g:
        return [100 * float(g["success"].mean())]
    return [100 * float(v) for v in g.groupby("seed")["success"].mean()]


def paper_success_rates() -> dict[str, dict]:
    """The paper's own success rates, as fractions, from ``data/paper_tables/safersac/`` (Tables 1-3).

    ``{"table1": {(level, agent): p}, "table2": {agent: p}, "table3": {agent: p}}`` for our agents' names
    (Table 2's and 3's rows are Map 2). Used to say whether an undetermined success-rate verdict is
    underpowered (our episodes fewer than :func:`navlab.claims.required_n` at the paper's rates) or inside the noise.
    """
    from navlab import papers

    by_label = {spec.label: name for name, spec in AGENTS.items()}
    t1 = papers.table(STUDY, "table1")
    level_of = {label: level for level, label in MAP_LABELS.items()}
    table1 = {(level_of[r.map], by_label[r.method]): float(r.SR) / 100 for r in t1.itertuples()
              if r.method in by_label and r.map in level_of and pd.notna(r.SR)}
    t2 = papers.table(STUDY, "table2")
    table2 = {by_label[r.method]: float(r.SR) / 100 for r in t2.itertuples() if r.method in by_label}
    t3 = papers.table(STUDY, "table3")
    table3 = {("safersac" if float(r.theta_obs) == 8.0 else f"safersac_theta{int(r.theta_obs)}"): float(r.SR) / 100
              for r in t3.itertuples()}
    return {"table1": table1, "table2": table2, "table3": table3}


def sr_greater(episodes: pd.DataFrame, a: str, b: str, level: str = "map2",
               paper: tuple[float, float] | None = None) -> C.Decision:
    """Is ``a``'s success rate on ``level`` above ``b``'s beyond *both* kinds of noise?

    ``yes`` (``no``) only when the pooled Wilson 95 % intervals (:func:`navlab.claims.rate_greater`) and the
    per-seed ranges mean ± std (:func:`navlab.claims.greater`, at least 2 seeds each) both say so; otherwise
    ``undetermined``. So one seed never decides, however far apart its two rates are. ``paper``: the paper's
    own rates of ``a`` and ``b`` (fractions), so that an overlap of the pooled intervals says whether it is
    underpowered (fewer episodes than :func:`navlab.claims.required_n` at those rates) or inside the noise.
    """
    na, nb = AGENTS[a].label, AGENTS[b].label
    pooled = C.rate_greater(*_rates(episodes, a, level), *_rates(episodes, b, level), names=(na, nb), paper=paper)
    ra, rb = _seed_rates(episodes, a, level), _seed_rates(episodes, b, level)
    per_seed = (C.greater(ra, rb, names=(f"{na} SR %", f"{nb} SR %"), fmt="{:.1f}") if ra and rb
                else C.undetermined("no episodes"))
    return C.agree({"pooled": pooled, "per seed": per_seed},
                   rule="pooled Wilson 95 % intervals apart AND per-seed SR ranges (mean ± std, >= 2 seeds) apart, "
                        "in the same direction")


def _pair(table: Mapping, a: Any, b: Any) -> tuple[float, float] | None:
    return (table[a], table[b]) if a in table and b in table else None


def nt_common_ratios(episodes: pd.DataFrame, level: str, a: str = "safersac", b: str = "sac") -> tuple[list[float], int]:
    """Per seed: ``a``'s mean time over ``b``'s on the tasks of ``level`` that *both* reached (same task index and
    seed: the same goal and start yaw), and the number of such tasks over all seeds. Timing both on the same
    tasks removes the bias of averaging over each agent's own successes."""
    g = episodes[(episodes["map"] == level) & episodes["success"].astype(bool)]
    seed_col = "seed" if "seed" in g else None
    keys = ["episode"] + ([seed_col] if seed_col else [])
    both = g[g["agent"] == a][keys + ["time"]].merge(g[g["agent"] == b][keys + ["time"]], on=keys,
                                                     suffixes=("_a", "_b"))
    if not len(both):
        return [], 0
    groups = both.groupby(seed_col) if seed_col else [(0, both)]
    ratios = [float(s["time_a"].mean() / s["time_b"].mean()) for _, s in groups if s["time_b"].mean() > 0]
    return ratios, len(both)


def _nt_decision(ratios: Sequence[float], label: str) -> C.Decision:
    name = f"NT ratio SaferSAC/SAC on {label} (tasks both reached, per seed)"
    if len(ratios) < 2:
        return C.undetermined(f"rule: {name} below 1 for the whole range mean ± std, at least 2 seeds; "
                              f"{len(ratios)} seed(s) with common successful tasks: one seed decides nothing "
                              "(at least 2 seeds needed)", C.UNDERPOWERED if ratios else "")
    return C.below(ratios, 1.0, name=name)


def _sr_text(episodes: pd.DataFrame) -> str:
    """Table 1's success rates per map, pooled over seeds: ``3 seed(s) pooled; Map 1: SaferSAC 93 %, ...``; where the
    methods have different seed counts (a full set in progress) each rate says its own."""
    t1 = episodes[episodes["agent"].isin(TABLE1_AGENTS)]
    s = summarise(t1)
    per_agent = t1.groupby("agent")["seed"].nunique() if "seed" in t1 else pd.Series(dtype=int)
    even = per_agent.nunique() <= 1
    head = f"{int(per_agent.iloc[0]) if len(per_agent) else 1} seed(s) pooled; " if even else "pooled over seeds; "
    def rate(r) -> str:
        return f"{r.method} {r.SR:.0f} %" + ("" if even else f" ({int(per_agent[r.agent])} seed(s))")
    return head + "; ".join(f"{MAP_LABELS[m]}: " + ", ".join(rate(r) for r in s[s["map"] == MAP_LABELS[m]].itertuples())
                            for m in VALIDATION)


def _roughness(records: Mapping[str, list[Any]]) -> dict[str, list[float]]:
    """Table 1's agents → the actor-loss roughness of each of their records (advanced stage), NaNs left out."""
    return {n: [x for x in (record_roughness(r.extra) for r in records.get(n, [])) if np.isfinite(x)]
            for n in TABLE1_AGENTS}


def _roughness_text(rough: Mapping[str, list[float]]) -> str:
    """``SaferSAC 4.52 ± 0.04 (n=2), SAC ...`` for the agents of :func:`_roughness` that have a value."""
    return ", ".join(f"{AGENTS[n].label} {C.fmt_spread(v, '{:.3g}')}" for n, v in rough.items() if v)


def claims(episodes: pd.DataFrame, records: Mapping[str, list[Any]], missing: Sequence[str] = (),
           ablation_episodes: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's findings judged on our episodes (``records``: agent → its pretrained records, per seed).

    ``ablation_episodes`` (default ``episodes``): the Map-2 episodes Tables 2-3 use, on :func:`ablation_seeds`
    (SaferSAC's own row restricted to the same seeds). Success-rate comparisons use :func:`sr_greater` with the
    paper's own rates (:func:`paper_success_rates`), so an undetermined one says underpowered or inside the noise.
    Every claim here is universal (every map, every pair of a ranking, every other θ, both rivals), so the cases
    are joined with :func:`navlab.claims.every`: one refuted case refutes the claim.
    A claim whose agents are not all available, at every seed asked for (``missing``: the record names
    :func:`run` could not load, e.g. ``sac_full_s2``), is ``undetermined`` and names the missing agents."""
    rows = []
    have = set(episodes["agent"]) if len(episodes) else set()
    abl = episodes if ablation_episodes is None else ablation_episodes

    def need(names: Sequence[str]) -> str | None:
        # an agent missing at one seed counts too: a table compares like with like, every agent on the same seeds
        files = [m for m in missing if agent_key(m) in names]
        lack = files + [n for n in names if n not in have and all(agent_key(m) != n for m in files)]
        return (f"rule: the claim needs each of its agents at every seed asked for; agents not available: "
                f"{', '.join(lack)} (train them: navlab train ch06)") if lack else None
    # 1. SR SaferSAC > SAC > TD3 on every map
    if need(TABLE1_AGENTS):
        why = need(TABLE1_AGENTS)
        return C.claims_table([
            C.claim(CLAIM_SR, "Table 1", _sr_text(episodes) if have & set(TABLE1_AGENTS) else "n/a",
                    C.undetermined(why)),
            *[C.claim(c, p, ours, C.undetermined(need(ag) or why)) for c, p, ag, ours in (
                (CLAIM_ABLATION, "Table 2", TABLE2_AGENTS, "n/a"), (CLAIM_THETA, "Table 3", TABLE3_AGENTS, "n/a"),
                (CLAIM_SMOOTH, "Figs. 5-6", TABLE1_AGENTS, _roughness_text(_roughness(records)) or "n/a"),
                (CLAIM_NT, "Table 1", TABLE1_AGENTS, "n/a"))]])
    paper = paper_success_rates()
    t1 = paper["table1"]
    per_map = {}
    for level in VALIDATION:
        per_map[MAP_LABELS[level]] = C.every(
            {"SaferSAC > SAC": sr_greater(episodes, "safersac", "sac", level, _pair(t1, (level, "safersac"), (level, "sac"))),
             "SAC > TD3": sr_greater(episodes, "sac", "td3", level, _pair(t1, (level, "sac"), (level, "td3")))},
            what="pairs")
    rows.append(C.claim(CLAIM_SR, "Table 1: e.g. Map 2 93.3 > 63.3 > 56.7 %", _sr_text(episodes),
                        C.every(per_map, what="maps")))
    # 2. AASP costs most, then FPER, then SI (Map 2, ablation seeds): every step of the ranking
    t2 = paper["table2"]
    k = {n: _rates(abl, n) for n in TABLE2_AGENTS}
    abl_seeds = sorted(abl["seed"].unique()) if "seed" in abl and len(abl) else []
    seeds_txt = f" (seeds {', '.join(map(str, abl_seeds))})" if abl_seeds else ""
    steps = (("full > w/o SI", "safersac", "safersac_wo_si"), ("w/o SI > w/o FPER", "safersac_wo_si", "safersac_wo_fper"),
             ("w/o FPER > w/o AASP", "safersac_wo_fper", "safersac_wo_aasp"))
    order = C.undetermined(need(TABLE2_AGENTS)) if need(TABLE2_AGENTS) else C.every(
        {label: sr_greater(abl, a, b, paper=_pair(t2, a, b)) for label, a, b in steps}, what="steps of the ranking")
    rows.append(C.claim(CLAIM_ABLATION, "Table 2: SR 93.3 (full) > 90.0 (w/o SI) > 83.3 (w/o FPER) > 63.3 % (w/o AASP)",
                        ", ".join(f"{AGENTS[n].label} {C.fmt_rate(*k[n])}" for n in TABLE2_AGENTS) + seeds_txt, order))
    # 3. θ_obs = 8 m is best (Map 2, ablation seeds): above every other θ
    t3 = paper["table3"]
    kt = {n: _rates(abl, n) for n in TABLE3_AGENTS}
    best = C.undetermined(need(TABLE3_AGENTS)) if need(TABLE3_AGENTS) else C.every(
        {AGENTS[n].label: sr_greater(abl, "safersac", n, paper=_pair(t3, "safersac", n))
         for n in TABLE3_AGENTS if n != "safersac"}, what="other θ values")
    rows.append(C.claim(CLAIM_THETA, "Table 3: SR 50.0, 66.7, 70.0, 93.3, 83.3, 76.7 % for θ = 5..10 m",
                        ", ".join(f"{int(t)} m: {100 * kt[n][0] / max(kt[n][1], 1):.0f} %" for t, n in zip(THETAS, TABLE3_AGENTS))
                        + seeds_txt, best))
    # 4. actor loss smoothest (last stage, per seed): smoother than each rival
    rough = _roughness(records)
    if all(rough.values()):
        dec = C.every({f"vs {AGENTS[n].label}": C.greater(rough["safersac"], rough[n], names=("SaferSAC", AGENTS[n].label),
                                                           higher_is_better=False) for n in ("sac", "td3")}, what="rivals")
        ours = _roughness_text(rough)
    else:
        dec, ours = C.undetermined("no training histories recorded"), "n/a"
    rows.append(C.claim(CLAIM_SMOOTH, "Figs. 5-6 (no numbers): 'converges smoothly near zero with minimal variance'",
                        ours, dec))
    # 5. navigation time, as a ratio only, per map on the tasks both reached
    nt = {n: episodes[(episodes["agent"] == n) & episodes["success"].astype(bool)].groupby("map")["time"].mean()
          for n in ("safersac", "sac")}
    own = (nt["safersac"] / nt["sac"]).dropna()
    per_map_nt, texts = {}, []
    for level in VALIDATION:
        ratios, n_tasks = nt_common_ratios(episodes, level)
        label = MAP_LABELS[level]
        per_map_nt[label] = _nt_decision(ratios, label)
        own_txt = f"{own[level]:.2f} over own successes" if level in own else "no ratio over own successes"
        common_txt = (f"{C.fmt_spread(ratios)} on {n_tasks} tasks both reached" if ratios
                      else "no task both reached")
        texts.append(f"{label}: {own_txt}, {common_txt}")
    rows.append(C.claim(CLAIM_NT, "Table 1: NT ratio SaferSAC/SAC 0.83, 0.88, 0.90 (Maps 1-3, over own successes)",
                        "; ".join(texts), C.every(per_map_nt, what="maps")))
    return C.claims_table(rows)
