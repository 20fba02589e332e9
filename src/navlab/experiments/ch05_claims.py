"""Chapter 05's claim rules that read only its tables and training curves (no model, no simulator):
:func:`navlab.experiments.ch05.claims` assembles the chapter's claims table from them and from its own comparisons.

* :func:`training_curve_stats` and :func:`q_rises_within_seeds`: Fig. 10's "Q keeps rising", paired within each seed;
* :func:`noise_free_claims`: Table 5's error-std and smoothness claims without pixel noise, the condition the
  agents trained in (``rhomboid_table(..., noise_px=0)``).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C

#: the rhomboid metrics :func:`noise_free_claims` reads (columns of ``ch05.rhomboid_table``)
NOISE_FREE_METRICS = ("ex_std_px", "ey_std_px", "smoothness_mps_per_step")


def training_curve_stats(curve: Sequence[Sequence[float]]) -> dict[str, float]:
    """From ``[[timestep, return, q_mean, q_sum], ...]``: late return (last 20 % of episodes) and
    Q early (episodes 10-30 %) vs late (last 20 %)."""
    arr = np.asarray(curve, float)
    n = len(arr)
    if n < 10:
        return {"late_return": np.nan, "q_early": np.nan, "q_late": np.nan, "episodes": n}
    late = arr[int(0.8 * n):]
    early = arr[int(0.1 * n):max(int(0.3 * n), int(0.1 * n) + 1)]
    return {"late_return": float(late[:, 1].mean()), "q_early": float(early[:, 2].mean()),
            "q_late": float(late[:, 2].mean()), "episodes": n}


def _q_windows(curve: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Per-episode mean Q of the early window (episodes 10-30 %) and the late one (last 20 %), as in
    :func:`training_curve_stats` (empty arrays under 10 episodes)."""
    arr = np.asarray(curve, float)
    n = len(arr)
    if n < 10:
        return np.empty(0), np.empty(0)
    return arr[int(0.1 * n):max(int(0.3 * n), int(0.1 * n) + 1), 2], arr[int(0.8 * n):, 2]


def q_rises_within_seeds(curves: Mapping[int, Any]) -> C.Decision:
    """"Q keeps rising", judged within each seed (paired), then over seeds with :func:`navlab.claims.every`.

    Each seed's curve carries Q per episode (``[timestep, return, q_mean, q_sum]``): its late Q (last 20 % of
    episodes) must lie above its own early Q (episodes 10-30 %) beyond its own episode-to-episode spread
    (:func:`navlab.claims.greater` on the per-episode values of the two windows), and every seed must rise: one
    seed whose Q falls beyond its noise refutes it. Comparing the seeds' early and late means across seeds
    instead would mix the seeds' different Q scales into the noise; pairing within each seed removes them.
    (Episodes next to each other are correlated, so the per-episode spread is a rough measure of a seed's noise;
    the non-overlap of mean ± std ranges keeps the rule conservative.)
    """
    per_seed = {}
    for s, c in curves.items():
        early, late = _q_windows(c)
        per_seed[f"seed {s}"] = (C.greater(late, early, names=("Q late", "Q early")) if early.size and late.size
                                 else C.undetermined("fewer than 10 recorded episodes"))
    if not per_seed:
        return C.undetermined("rule: Q late above Q early within each seed; no training curve")
    return C.every(per_seed, what="seeds (each against its own early Q)")



def noise_free_claims(rows: pd.DataFrame, paper5: str) -> list[dict]:
    """The error-std and smoothness claims without pixel noise (the agents' training condition). Classic IBVS is
    deterministic there (one run), so each RL seed's value is held against that one number (:func:`navlab.claims.below`:
    the whole RL range mean ± std over seeds below it)."""
    if (rows.noise_px != 0).any():
        raise ValueError("rows_noise_free: rhomboid rows at noise_px=0 expected (rhomboid_table(..., noise_px=0))")
    cl = rows[rows.approach == "Classic"]
    rl = rows[rows.approach == "RL"].groupby("seed")[list(NOISE_FREE_METRICS)].mean()
    if len(cl) != 1 or not len(rl):
        return []
    c = cl.iloc[0]
    where = "no pixel noise, as the agents trained"
    dec = C.every({ax: C.below(rl[f"e{ax}_std_px"], float(c[f"e{ax}_std_px"]), name=f"RL e_{ax} std px")
                   for ax in "xy"}, what="axes")
    std = C.claim(f"RL's error std is below classic IBVS's (λ = 0.75), {where}", paper5,
                  f"RL x {C.fmt_spread(rl.ex_std_px)}, y {C.fmt_spread(rl.ey_std_px)}; classic x {c.ex_std_px:.2f}, "
                  f"y {c.ey_std_px:.2f} px (deterministic: one run)", dec)
    dec = C.below(rl.smoothness_mps_per_step, float(c.smoothness_mps_per_step), name="RL mean |Δa| per step",
                  fmt="{:.4f}")
    smooth = C.claim(f"RL's commands are smoother (mean |Δa| per step), {where}",
                     "§5.3.2: 'slightly lower oscillatory response'",
                     f"RL {C.fmt_spread(rl.smoothness_mps_per_step, '{:.4f}')}, classic {c.smoothness_mps_per_step:.4f} "
                     "m/s per step (deterministic: one run)", dec)
    return [std, smooth]
