"""Chapter 05's claim rules that read only its tables and training curves (no model, no simulator):
:func:`navlab.experiments.ch05.claims` assembles the chapter's claims table from them and from its own comparisons.

* :func:`training_curve_stats` and :func:`q_rises_within_seeds`: Fig. 10's "Q keeps rising", paired within each seed;
* :func:`noise_free_claims`: Table 5's error-std and smoothness claims without pixel noise, the condition the
  agents trained in (``rhomboid_table(..., noise_px=0)``);
* :func:`classifier_claims`: Tables 3-4 and Fig. 8 on the classifier rows (every CNN beats the linear models, 5 × 5
  beats 3 × 3, CNN5 the best trade-off), counting a fit the config has and the rows lack as undetermined.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.experiments.ch05_classifiers import SPLITS, fit_coverage, tradeoff_distance
from navlab.experiments.ch05_config import Ch05Config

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


def _f1(clf: pd.DataFrame, split: str, name: str) -> pd.Series:
    d = clf[(clf.split == split) & (clf.set == "test") & (clf.classifier == name)]
    return d.set_index("test")[["f1_c1", "f1_c2"]].mean(axis=1)


def classifier_claims(clf: pd.DataFrame, cfg: Ch05Config | None = None) -> list[dict]:
    """Tables 3-4 and Fig. 8's claims on the classifier rows ``clf``.

    With ``cfg``, the classifiers the claims are about are ``cfg``'s (:func:`models_of`), each with
    ``cfg.clf_tests`` fits per split; a classifier with fewer fits in ``clf`` (the shipped fits of the paper's scale
    are a subset: :func:`shipped_classifier_rows`) is an *undetermined* case, so a universal claim over a subset is
    never "yes", while one refuted case still refutes it. Without ``cfg``, the classifiers in ``clf`` are the cases.
    """
    lin_names = ("L2R-LR", "L-SVM")
    out = []
    for split in SPLITS:
        here = set(clf[clf.split == split].classifier)
        if cfg is not None:
            cover = fit_coverage(clf, cfg, split)
            if not any(cover.values()):
                continue
            n_fits = cfg.clf_tests
        else:
            cover = {m: int(clf[(clf.split == split) & (clf.classifier == m)].test.nunique()) for m in sorted(here)}
            n_fits = max(cover.values(), default=0)
        complete = [m for m, k in cover.items() if k >= n_fits]
        cn = [c for c in cover if c.startswith("CNN")]
        lin = [m for m in lin_names if m in cover]
        if not cn or not lin:
            continue
        lin_in = [m for m in lin if m in complete]
        best_lin = pd.concat([_f1(clf, split, m) for m in lin_in], axis=1).max(axis=1) if len(lin_in) == len(lin) else None
        cases = {}
        for c in cn:
            if best_lin is None or c not in complete:
                missing = [f"{m} {cover[m]}/{n_fits}" for m in [c, *lin] if cover[m] < n_fits]
                cases[c] = C.undetermined(f"{c}: not every fit is in at this budget ({', '.join(missing)} fits)")
            else:
                cases[c] = C.greater(_f1(clf, split, c), best_lin, names=(c, "best linear"), fmt="{:.4f}")
        dec = C.every(cases, what="CNNs")
        ours = ", ".join(f"{m} {_f1(clf, split, m).mean():.3f}" + ("" if cover[m] >= n_fits else f" ({cover[m]}/{n_fits} fits)")
                         for m in cn + lin if cover[m])
        absent = [m for m in cn + lin if not cover[m]]
        out.append(C.claim(f"Every CNN beats L2R-LR and L-SVM on test F1 ({split} split)",
                           "Table 4: CNNs 0.976-0.989, L2R-LR 0.961, L-SVM 0.965",
                           ours + (f"; not fitted: {', '.join(absent)}" if absent else ""), dec))
    cover = fit_coverage(clf, cfg, "paper") if cfg is not None else None
    n_fits = cfg.clf_tests if cfg is not None else None
    cnns = [c for c in (cover or {m: 0 for m in clf.classifier.unique()}) if c.startswith("CNN")]
    pairs = [(a, b) for a, b in (("CNN3", "CNN1"), ("CNN8", "CNN7")) if {a, b} <= set(cnns)]
    if pairs:
        cases = {}
        for a, b in pairs:
            short = [f"{m} {cover[m]}/{n_fits}" for m in (a, b) if cover is not None and cover[m] < n_fits]
            cases[f"{a} vs {b}"] = (C.undetermined(f"{a} vs {b}: not every fit is in ({', '.join(short)} fits)") if short else
                                    C.greater(_f1(clf, "paper", a), _f1(clf, "paper", b), names=(a, b), fmt="{:.4f}"))
        shown = [(a, b) for a, b in pairs if not _f1(clf, "paper", a).empty and not _f1(clf, "paper", b).empty]
        out.append(C.claim("5 × 5 filters beat 3 × 3 (CNN3 > CNN1, CNN8 > CNN7)", "Table 4: 0.989 vs 0.985, 0.988 vs 0.986",
                           ", ".join(f"{a} {_f1(clf, 'paper', a).mean():.3f} vs {b} {_f1(clf, 'paper', b).mean():.3f}"
                                     for a, b in shown) or "not fitted at this budget",
                           C.every(cases, what="pairs")))
    d = clf[(clf.split == "paper") & (clf.set == "test")]
    if cover is not None and "CNN5" in cover and any(k < n_fits for k in cover.values()):
        short = [f"{m} {k}/{n_fits}" for m, k in cover.items() if k < n_fits]
        out.append(C.claim("CNN5 is the best speed-accuracy trade-off (Fig. 8)", "Fig. 8: CNN5 nearest to (0 ms, F1 1)",
                           "not every classifier is fitted at this budget",
                           C.undetermined(f"rule: Fig. 8 ranks every classifier of Table 4 in each evaluation test; "
                                          f"fits missing: {', '.join(short)}")))
    elif "CNN5" in set(d.classifier):
        winners = []
        for test, g in d.groupby("test"):
            dist = tradeoff_distance(g.reset_index(drop=True))
            winners.append(str(dist.idxmin()))
        k = winners.count("CNN5")
        holds = "yes" if k == len(winners) else "no" if k == 0 else "partly"
        out.append(C.claim("CNN5 is the best speed-accuracy trade-off (Fig. 8)", "Fig. 8: CNN5 nearest to (0 ms, F1 1)",
                           f"nearest per test: {', '.join(winners)}",
                           C.Decision(holds, f"rule: CNN5 nearest to (time 0, F1 1) after min-max normalisation in every "
                                             f"evaluation test -> yes, in none -> no, else partly; CNN5 in {k}/{len(winners)} tests; "
                                             "times are this machine's (orderings only)")))
    return out
