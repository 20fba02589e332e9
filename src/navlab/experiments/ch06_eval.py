"""Chapter 06's evaluation: fixed tasks flown deterministically, and the metrics of Tables 1-3.

:func:`evaluate` flies fixed tasks (``reset(seed=EVAL_SEED + k)``: the same goals and start yaws for every agent)
on a map and returns one row per episode; :func:`summarise` gives ACR, SR, CR, NT and SPL
(``navlab.metrics.spl``) per agent and map; :func:`seed_spread` their std over seeds; :func:`with_paper` puts
them beside the paper's rows.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.experiments.ch06_config import (AGENTS, CONFIG, EVAL_SEED, MAP_LABELS, Ch06Config, agent_key, make_env,
                                            recorded_env_params)
from navlab.metrics import spl

__all__ = ["evaluate", "summarise", "with_paper", "quality_floor", "agent_quality", "seed_spread"]


def evaluate(model: Any, name: str, level: str, n_episodes: int, cfg: Ch06Config,
             keep_paths: int = 0) -> pd.DataFrame:
    """Fly ``n_episodes`` fixed tasks of ``level`` deterministically, on the env of ``cfg``; one row per episode.

    Columns: agent, map, episode, return, outcome, success, collision, time (s), shortest (m), path (m),
    min_clearance (m). ``df.attrs["paths"]``: the first ``keep_paths`` trajectories (x, y arrays).
    """
    if not isinstance(cfg, Ch06Config):
        raise TypeError(f"evaluate takes a Ch06Config (ch06.CONFIG(budget)), got {cfg!r}")
    env = make_env(AGENTS[name], cfg, level)
    rows, paths = [], []
    for k in range(n_episodes):
        obs, info = env.reset(seed=EVAL_SEED + k)
        done, ret, clear = False, 0.0, math.inf
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            ret += r
            clear = min(clear, info["d_min"])
            done = term or trunc
        base = env.unwrapped
        rows.append({"agent": name, "map": level, "episode": k, "return": ret, "outcome": info["outcome"],
                     "success": info["outcome"] == "target_reached", "collision": info["outcome"] == "collision",
                     "time": info["time"], "shortest": info["shortest"], "path": info["path_length"],
                     "min_clearance": clear})
        if k < keep_paths:
            paths.append(np.array(base.path))
    df = pd.DataFrame(rows)
    if keep_paths:
        df.attrs["paths"] = paths
    return df


def summarise(episodes: pd.DataFrame) -> pd.DataFrame:
    """ACR, SR (%), CR (%), NT (s, successful tasks), SPL per agent and map (pooled over seeds)."""
    out = []
    for (agent, level), g in episodes.groupby(["agent", "map"], sort=False):
        k, n = int(g["success"].sum()), len(g)
        lo, hi = C.wilson_interval(k, n)
        out.append({"agent": agent, "method": AGENTS[agent].label, "map": MAP_LABELS.get(level, level),
                    "episodes": n, "ACR": g["return"].mean(), "SR": 100 * k / n, "SR_low": 100 * lo,
                    "SR_high": 100 * hi, "CR": 100 * g["collision"].mean(),
                    "NT": g.loc[g["success"], "time"].mean() if k else float("nan"),
                    "SPL": spl(g["success"].astype(float), g["shortest"], g["path"])})
    return pd.DataFrame(out)


def with_paper(ours: pd.DataFrame, paper: pd.DataFrame, keys: Sequence[str]) -> pd.DataFrame:
    """Our rows beside the paper's (columns suffixed ``_paper``); paper-only rows (YOPO, EGO-Planner) kept."""
    cols = ["ACR", "SR", "CR", "NT", "SPL"]
    p = paper.rename(columns={c: f"{c}_paper" for c in cols})
    out = p.merge(ours, on=list(keys), how="outer", sort=False)
    # rows in the paper's order (then any row of ours the paper lacks): outer merges may sort the keys
    rank = {tuple(k): i for i, k in enumerate(p[list(keys)].itertuples(index=False, name=None))}
    pos = [rank.get(tuple(k), len(rank) + i) for i, k in enumerate(out[list(keys)].itertuples(index=False, name=None))]
    return out.iloc[np.argsort(pos, kind="stable")].reset_index(drop=True)


def quality_floor(model: Any, name: str, cfg: Ch06Config, episodes: int = 5) -> dict:
    """Floor recorded with an agent: its success rate on the first ``episodes`` Map-2 tasks (env of ``cfg``).

    At quick budgets agents may succeed rarely; then ``min`` is None and ``reason`` says why (a finding)."""
    ep = evaluate(model, name, "map2", episodes, cfg)
    rate = float(ep["success"].mean())
    floor = {"metric": "success_rate", "episodes": episodes, "map": "map2", "measured": round(rate, 3)}
    if rate >= 0.6:
        return {**floor, "min": 0.2}
    if rate >= 0.2:
        return {**floor, "min": 0.0}
    return {**floor, "min": None, "reason": f"reached the goal in {rate:.0%} of the check tasks at this budget: "
                                            "no floor (a finding, not a usable agent)"}


def agent_quality(record: Any, episodes: int) -> float:
    """The ``quality_floor`` metric of a pretrained record, measured again (the shipped-agent test)."""
    from navlab.pretrained import load_record_model

    name = agent_key(record.name)
    cfg = CONFIG(record.budget)
    model = load_record_model(record, recorded_env_params(AGENTS[name], cfg))
    return float(evaluate(model, name, "map2", episodes, cfg)["success"].mean())


def seed_spread(episodes: pd.DataFrame) -> pd.DataFrame:
    """Std over seeds of each metric per agent and map (``ACR_sd`` ... ``SPL_sd``) and the number of seeds.

    Each seed is summarised on its own (:func:`summarise`), then the per-seed values' sample std (ddof=1) is
    taken; NaN for one seed. With the same tasks per seed the pooled ACR, SR, CR and SPL equal the means of the
    per-seed values, so a Table 1 cell reads "pooled (= mean over seeds) ± std over seeds".
    """
    cols = ["ACR", "SR", "CR", "NT", "SPL"]
    if not len(episodes) or "seed" not in episodes:
        return pd.DataFrame(columns=["agent", "map", "seeds"] + [f"{c}_sd" for c in cols])
    per_seed = pd.concat([summarise(g).assign(seed=s) for s, g in episodes.groupby("seed")], ignore_index=True)
    out = per_seed.groupby(["agent", "map"], sort=False).agg(
        seeds=("seed", "nunique"), **{f"{c}_sd": (c, lambda v: float(np.std(v, ddof=1)) if len(v) > 1 else np.nan)
                                      for c in cols}).reset_index()
    return out
