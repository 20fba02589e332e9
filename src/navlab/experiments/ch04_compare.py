"""Chapter 04 beside the paper: Tables 2-4 (ours and the paper's), the PPO sensitivity, training curves,
and which agents of the reproduction set are trained (per scenario and seed)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.envs.usv import grid_names
from navlab.experiments.ch04_config import CHAPTER, DEFAULT_PPO, DISTURBED_AGENT, PAPER_TABLE, STUDY, agent_file_name
from navlab.experiments.ch04_eval import summarise
from navlab.metrics import OUTCOME_LABELS, OUTCOMES
from navlab.pretrained import list_pretrained

def training_curves(scenario: str = "CA1", agents: Sequence[str] | None = None, seeds: Sequence[int] | None = None,
                    ppo: str = DEFAULT_PPO, budget: str = "quick") -> pd.DataFrame:
    """The PPO training curves recorded with the pretrained agents of the set of ``budget`` (``extra["eval_history"]``: success
    rate and mean return on fixed *validation* variations, never the evaluation ones).

    Returns one row per (agent, seed, evaluation): ``name, seed, timestep, success, return``.
    Agents without a recorded curve are left out.
    """
    agents = list(agents) if agents is not None else grid_names()
    rows = []
    for rec in list_pretrained(CHAPTER):
        for a in agents:
            for seed in (seeds if seeds is not None else [rec.seed]):
                if rec.name == agent_file_name(scenario, a, seed, ppo, budget):
                    for h in rec.extra.get("eval_history", []):
                        rows.append({"name": a, "seed": int(seed), "timestep": int(h[0]),
                                     "success": float(h[1]), "return": float(h[2]) if len(h) > 2 else np.nan})
    return pd.DataFrame(rows, columns=["name", "seed", "timestep", "success", "return"])


def compare_with_paper(scenario: str, episodes: pd.DataFrame, budget: str, seeds: Sequence[int]) -> pd.DataFrame:
    """Our outcome percentages beside the paper's Table 2/3/4 (the paper's rows for D1/D2 use its
    names, e.g. C_2_1_D1)."""
    from navlab.papers import side_by_side, table

    paper = table(STUDY, PAPER_TABLE[scenario])
    ours = summarise(episodes)
    return side_by_side(ours, paper, keys=["name"], metrics=list(OUTCOMES), budget=budget, seeds=list(seeds))


def compact_comparison(scenario: str, episodes: pd.DataFrame, budget: str, seeds: Sequence[int]) -> pd.DataFrame:
    """Table 2/3/4 layout: one row per agent, for each outcome our mean % beside the paper's %,
    our success with its Wilson 95 % interval (episodes pooled over seeds) and, with several seeds,
    its spread over seeds; our mean velocity and minimum distance (successful episodes) and the
    episode count."""
    full = compare_with_paper(scenario, episodes, budget, seeds)
    label = f"paper: Table {PAPER_TABLE[scenario][-1]}"
    out = pd.DataFrame({"name": full["name"]})
    for m in OUTCOMES:
        short = OUTCOME_LABELS[m]
        out[f"{short} (ours)"] = full[f"{m} (ours, mean)"].round(1)
        out[f"{short} ({label})"] = full[f"{m} ({label})"]
    ci, spread, n_seeds = [], [], []
    for name in out["name"]:
        g = episodes[episodes["name"] == name]
        k, n = int((g["outcome"] == "target_reached").sum()), len(g)
        lo, hi = C.wilson_interval(k, n) if n else (np.nan, np.nan)
        ci.append(f"[{100 * lo:.1f}, {100 * hi:.1f}]" if n else "")
        per = g.groupby("seed")["outcome"].apply(lambda o: 100.0 * (o == "target_reached").mean())
        spread.append(C.fmt_spread(per.to_numpy(), "{:.1f}") if len(per) > 1 else "")
        n_seeds.append(len(per))
    out.insert(2, f"{OUTCOME_LABELS['target_reached']} 95 % CI (ours)", ci)
    out.insert(3, f"{OUTCOME_LABELS['target_reached']} over seeds (ours)", spread)
    summ = summarise(episodes).groupby("name", sort=False)[["mean_velocity", "min_distance", "episodes"]].mean()
    out = out.join(summ, on="name")
    out = out.rename(columns={"mean_velocity": "mean velocity m/s (ours)", "min_distance": "min distance m (ours)",
                              "episodes": "episodes per seed (ours)"})
    out["seeds (ours)"] = n_seeds
    out["budget"], out["seeds"] = budget, ",".join(str(x) for x in seeds)
    return out


def sensitivity_table(episodes_sb3: pd.DataFrame, episodes_tuned: pd.DataFrame) -> pd.DataFrame:
    """CA1, primary seed: success of each grid agent with SB3's PPO defaults beside the kit's
    earlier tuning (``tuned``), each with its Wilson 95 % interval, and the rule's verdict on the
    difference (:func:`navlab.claims.rate_greater`)."""
    rows = []
    for name in grid_names():
        a = episodes_sb3[episodes_sb3["name"] == name]
        b = episodes_tuned[episodes_tuned["name"] == name]
        if not len(a) or not len(b):
            continue
        ka, kb = int((a["outcome"] == "target_reached").sum()), int((b["outcome"] == "target_reached").sum())
        # no paper rates: both arms are our own PPO settings (the paper names none), so power is not assessed
        d = C.rate_greater(ka, len(a), kb, len(b), names=("SB3 defaults", "tuned"))
        rows.append({"name": name, "success, SB3 defaults (ours)": C.fmt_rate(ka, len(a)),
                     "success, tuned n_steps 1024 / batch 128 / 5 epochs (ours)": C.fmt_rate(kb, len(b)),
                     "SB3 defaults higher?": d.holds})
    return pd.DataFrame(rows)


def scenario_seeds(scenario: str, seeds: Sequence[int] | None = None, ppo: str = DEFAULT_PPO,
                   budget: str = "quick") -> list[int]:
    """The seeds of ``seeds`` (default: all) for which at least one grid agent of ``scenario`` is
    trained in the agent set of ``budget``."""
    names = {r.name for r in list_pretrained(CHAPTER)}
    have = sorted({s for s in range(0, 100)
                   if any(agent_file_name(scenario, a, s, ppo, budget) in names for a in grid_names())})
    return [s for s in (seeds if seeds is not None else have) if s in have]


def missing_agents(scenario: str, seeds: Sequence[int], ppo: str = DEFAULT_PPO, budget: str = "quick") -> list[str]:
    """Grid agents (and the D2 agent of the first seed) of ``scenario`` not trained for ``seeds`` in
    the agent set of ``budget``."""
    names = {r.name for r in list_pretrained(CHAPTER)}
    want = [agent_file_name(scenario, a, s, ppo, budget) for s in seeds for a in grid_names()]
    if seeds:
        want.append(agent_file_name(scenario, DISTURBED_AGENT[scenario] + "_D2", seeds[0], ppo, budget))
    return [n for n in want if n not in names]


def default_seeds(budget: str) -> list[int]:
    """Every seed with trained CA1 agents in the set of ``budget`` (``[0]`` when none is trained yet)."""
    return scenario_seeds("CA1", budget=budget) or [0]
