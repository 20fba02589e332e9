"""Chapter 05: DDPG image-based visual servoing against classic IBVS, and CNN against HOG + LR/SVM
target classifiers (Sampedro et al., §4.3.2, §4.4.2, §5.2, §5.3, Tables 2-5).

Pipeline, top to bottom:

1. :func:`train` (``navlab train ch05``) trains the RL-IBVS agents — the two-rate DDPG of
   :mod:`navlab.agents.sb3.ddpg` on ``navlab/RLIBVS-v0`` — one resumable run per seed
   (:mod:`navlab.experiments.ch05_train`), the policy chosen on fixed validation episodes, and
   saves them through :mod:`navlab.pretrained`.
2. :func:`rhomboid_table` runs classic IBVS (λ = 0.75, mean interaction matrix) and each RL seed on
   the §5.3.2 rhomboid (:func:`navlab.envs.servo.rhomboid_path`) with the same lag, saturation and
   pixel-noise seeds, and measures Table 5's metrics (:func:`tracking_metrics`) plus the smoothness
   of the commands; again without pixel noise (``noise_px=0``), the condition the agents trained in.
3. :func:`lambda_sweep` runs classic IBVS over a grid of gains (the fair comparison: λ = 0.75 was
   tuned for Gazebo, not for this simulator); :data:`SWEEP` exposes it to ``navlab sweep ch05``.
   :func:`tuned_gain` picks the tuned λ under a PO limit: 10 % on both axes (:data:`MAX_TUNED_PO`), or RL's own
   mean PO per axis (:func:`rl_mean_po`), the comparison at matched overshoot.
4. :func:`static_convergence` shows noiseless classic IBVS converging exponentially and what the
   RL policy does from the same starts; :func:`fig10_conventions` gives Fig. 10's training return under both
   conventions for ``shaping_{t-1}`` at an episode's first step (:attr:`ServoParams.first_shaping`).
5. :func:`classifier_table` builds the synthetic data set, trains HOG + L2R-LR / L-SVM and the eight
   CNNs of Table 2 on the paper's split and on a split grouped by source image, and measures
   precision, recall, F1 and ms per image (Tables 3-4).
6. :func:`claims` judges the paper's claims with the noise-aware rules of :mod:`navlab.claims`.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.envs.servo import (FIRST_SHAPING, ServoEnv, ServoParams, TrackingRun, project_corners, rhomboid_path,
                               roi_error, rollout_tracking, shaping)
from navlab.experiments import ch05_train as T
from navlab.experiments.ch05_claims import (classifier_claims, noise_free_claims, q_rises_within_seeds,  # noqa: F401
                                            training_curve_stats)
from navlab.experiments.ch05_classifiers import (SCORE_COLS, classifier_fit, classifier_rows_from_sweep,  # noqa: F401
                                              classifier_rows, classifier_sweep_one, classifier_sweep_runs,
                                              classifier_table, fit_coverage, shipped_classifier_rows,
                                              shipped_fits_dir, table4_ours, tradeoff_distance)
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.experiments.ch05_config import AGENT_WEIGHTS, CONFIG, Ch05Config, as_config, default_seeds  # noqa: F401 (re-exported)
from navlab.pretrained import agent_name, find_pretrained, get_or_train, save_pretrained, training_allowed
from navlab.sweep import Sweep, SweepRun

STUDY = "sampedro"
CHAPTER = "ch05"
PAPER_GAIN = 0.75
NOISE_PX = 1.0
"""Gaussian noise on each detected corner in the rhomboid runs, px (the paper's detector noise is not given)."""
RHOMBOID_START_OFFSET = (-0.4, -0.3)
"""Vehicle start relative to the target's first corner, m (the first of the five approaches)."""
SS_WINDOW_S = 1.0
"""e_ss is the mean |error| over the last second of each stop."""
PO_MIN_STEP_PX = 2.0
"""An approach whose initial error on an axis is below this is not used for that axis' PO."""
NOISE_SEED_BASE = 20_000


def params() -> ServoParams:
    """The chapter's simulator parameters (training and evaluation)."""
    return ServoParams()


# ------------------------------------------------------------------------------------------ agents
def agent(seed: int, weights: str = "selected") -> str:
    """The agent's name: ``ddpg_seed<N>`` for the validation-selected policy, ``ddpg_last_seed<N>`` for the run's
    last weights (:attr:`Ch05Config.agent_weights`)."""
    if weights not in AGENT_WEIGHTS:
        raise ValueError(f"weights must be one of {AGENT_WEIGHTS}, got {weights!r}")
    return agent_name("ddpg", f"seed{int(seed)}" if weights == "selected" else f"last_seed{int(seed)}")


def _command(budget: str, seed: int, ship: bool) -> str:
    """The ``navlab train`` command line recorded with an agent trained at ``budget``."""
    return f"navlab train ch05 --budget {budget} --seed {seed}" + (" --ship" if ship else "")


def train_agent(seed: int, cfg: Ch05Config, progress: bool = False,
                weights: str = "selected") -> tuple[Any, dict[str, Any]]:
    """Train (or resume) RL-IBVS run ``seed`` to ``cfg.train_steps``; returns ``(policy, record extra)``: the
    validation-selected policy (``weights="selected"``) or the run's last weights (``"last"``)."""
    budget, steps = cfg.budget, cfg.train_steps
    state = T.train_seed(seed, cfg, progress=progress)
    if weights == "last":
        model = T.load_last(seed, cfg)
        val = T.validation_score(model, params())
        sel = {"step": steps, **val}
        note = ("the run's last weights, at the budget's step count (the paper's agent: 'the weights obtained at "
                "episode 1400', §5.3.1); scored on the fixed validation starts, not selected on them")
    elif weights == "selected":
        model = T.load_best(seed, cfg)
        sel = T.selection(state, cfg)
        val = T.validation_score(model, params())
        if abs(val["score"] - sel["score"]) > 1e-3:
            raise RuntimeError(f"seed {seed}: the loaded checkpoint scores {val['score']:.4f} on validation, the "
                               f"selection recorded {sel['score']:.4f} (step {sel['step']}); the run folder is inconsistent")
        note = "checkpoint chosen on fixed validation starts (ch05_train.VALIDATION_SEED), never on the rhomboid"
    else:
        raise ValueError(f"weights must be one of {AGENT_WEIGHTS}, got {weights!r}")
    wall = [e for e in state.get("chunk_wall", []) if e[0] <= steps]
    extra = {
        "train_steps": int(steps), "steps_reached": int(state["steps_done"]),
        "episodes": len([e for e in state["episodes"] if e["timestep"] <= steps]),
        "selected_step": int(sel["step"]), "validation_at_selection": val,
        "wall_s": float(state.get("milestones", {}).get(budget, {}).get("wall_s", wall[-1][1] if wall else state["wall_s"])),
        "resumed_at": state["resumed_at"],
        "ddpg": state["config"],
        "curve": [[e["timestep"], e["return"], e["q_mean"], e["q_sum"]] for e in state["episodes"]
                  if e["timestep"] <= steps],
        "eval_history": [v for v in state["validation"] if v["step"] <= steps],
        # a regression guard: the validation score (−mean final error, px; 400 px per lost episode) may not
        # fall more than max(5 px, 25 %) below the score the agent was selected with
        "quality_floor": {"metric": "validation_score", "min": round(val["score"] - max(5.0, 0.25 * abs(val["score"])), 2),
                          "episodes": T.N_VALIDATION},
        "note": note,
    }
    if weights == "last":
        extra["weights"] = "last"  # absent for the selected policy, as in the agents shipped before it existed
    return model, extra


def get_agent(seed: int, cfg: Ch05Config, progress: bool = False, weights: str | None = None) -> tuple[Any, Any]:
    """The RL-IBVS agent of ``seed``: a pretrained one of ``cfg.budget`` or larger, else trained now to ``cfg``;
    ``weights`` (default ``cfg.agent_weights``): ``"selected"`` or ``"last"``."""
    weights = cfg.agent_weights if weights is None else weights
    return get_or_train(CHAPTER, agent(seed, weights), env_params=T.env_params(),
                        train_fn=lambda: train_agent(seed, cfg, progress, weights), budget=cfg.budget, seed=seed,
                        command=_command(cfg.budget, seed, False))


def agent_quality(record: Any, episodes: int) -> float:
    """The agent's validation score (−mean final error in px over the 12 validation starts, a lost
    episode counting 400 px), its quality-floor metric."""
    from navlab.pretrained import load_record_model

    model = load_record_model(record, T.env_params())
    return T.validation_score(model, params())["score"]


def train(budget: str, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch05",
          ship: bool = False, force: bool = False, weights: Sequence[str] = AGENT_WEIGHTS) -> list[Path]:
    """``navlab train ch05``: train (resume) each seed's run to the budget and save its selected policy and its
    last weights (``weights``: the ones to save; the run is trained once for both)."""
    cfg = CONFIG(budget)
    budget = cfg.budget
    bad = [w for w in weights if w not in AGENT_WEIGHTS]
    if bad or not weights:
        raise ValueError(f"weights must be some of {AGENT_WEIGHTS}, got {list(weights)!r}")
    out = []
    for seed in seeds:
        for w in weights:
            model, extra = train_agent(seed, cfg, progress, w)
            out.append(save_pretrained(model, CHAPTER, agent(seed, w), command=_command(budget, seed, ship), seed=seed,
                                       budget=budget, env_params=T.env_params(), extra=extra, ship=ship, force=force))
    return out


# ------------------------------------------------------------------------------------------ controllers
def classic_controller(gain: float = PAPER_GAIN, mode: str = "mean") -> Callable:
    from navlab.agents.ibvs import VehicleIBVS

    return VehicleIBVS(params(), gain=gain, mode=mode)


def rl_controller(model: Any) -> Callable:
    from navlab.agents.sb3.ddpg import actor_controller

    return actor_controller(model)


# ------------------------------------------------------------------------------------------ rhomboid
def rhomboid_run(controller: Callable, noise_seeds: Sequence[int], noise_px: float = NOISE_PX) -> TrackingRun:
    """``controller`` on the rhomboid, one batch member per noise seed (the same seeds for every controller)."""
    p = params()
    path, stops = rhomboid_path(p)
    start = path[0] + np.array(RHOMBOID_START_OFFSET)
    starts = np.repeat(start[None], len(noise_seeds), axis=0)
    rngs = [np.random.default_rng(NOISE_SEED_BASE + int(s)) for s in noise_seeds]
    return rollout_tracking(controller, path, starts, p, noise_px, rngs, stops)


def step_metrics(e: np.ndarray, stop_mask: np.ndarray, dt: float) -> tuple[float, float]:
    """(e_ss px, PO %) of one axis averaged over the stops (the approaches of Table 5).

    For each stop: ``e_ss`` = mean |e| over its last :data:`SS_WINDOW_S`; PO = the largest excursion
    past zero, opposite in sign to the error when the stop began, in % of that error (0 if none;
    approaches starting under :data:`PO_MIN_STEP_PX` are skipped).
    """
    n = int(round(SS_WINDOW_S / dt))
    ess, po = [], []
    for k in sorted(set(stop_mask[stop_mask >= 0].tolist())):
        idx = np.flatnonzero(stop_mask == k)
        w = e[idx]
        ess.append(float(np.mean(np.abs(w[-n:]))))
        e0 = w[0]
        if abs(e0) >= PO_MIN_STEP_PX:
            po.append(float(max(0.0, np.max(-np.sign(e0) * w)) / abs(e0) * 100.0))
    return float(np.mean(ess)), float(np.mean(po)) if po else float("nan")


def tracking_metrics(run: TrackingRun, dt: float) -> pd.DataFrame:
    """Table 5's metrics per batch member: mean/std of e_x, e_y (px), e_ss, PO, smoothness, lost."""
    rows = []
    for b in range(run.error_px.shape[1]):
        ex, ey = run.error_px[:, b, 0], run.error_px[:, b, 1]
        ss_x, po_x = step_metrics(ex, run.stop_mask, dt)
        ss_y, po_y = step_metrics(ey, run.stop_mask, dt)
        da = np.linalg.norm(np.diff(run.commands[:, b], axis=0), axis=1)
        rows.append({"ex_mean_px": ex.mean(), "ex_std_px": ex.std(), "ey_mean_px": ey.mean(), "ey_std_px": ey.std(),
                     "ex_ss_px": ss_x, "ey_ss_px": ss_y, "po_ex_pct": po_x, "po_ey_pct": po_y,
                     "smoothness_mps_per_step": float(da.mean()), "lost": bool(run.lost[b])})
    return pd.DataFrame(rows)


METRICS = ["ex_mean_px", "ex_std_px", "ey_mean_px", "ey_std_px", "ex_ss_px", "ey_ss_px", "po_ex_pct", "po_ey_pct",
           "smoothness_mps_per_step"]


def rhomboid_table(models: Mapping[int, Any], cfg: Ch05Config | str | None = None,
                   gain: float = PAPER_GAIN, noise_px: float = NOISE_PX) -> tuple[pd.DataFrame, dict]:
    """Per-run metrics of classic IBVS (one row per noise seed, ``cfg.noise_seeds`` of them) and each RL
    seed (one row per seed and noise seed); returns ``(rows, runs)`` with the raw :class:`TrackingRun` of
    each controller. ``cfg``: a :class:`Ch05Config`, or a budget name (notebook 05 passes one).

    ``noise_px``: σ of the Gaussian noise on each detected corner (px). The default, 1 px, is the chapter's
    Table 5; ``0`` is the condition the agents were trained in (no pixel noise), where a run is deterministic, so
    one "noise seed" is run and classic IBVS has one row.
    """
    if noise_px < 0 or not np.isfinite(noise_px):
        raise ValueError(f"rhomboid_table: noise_px is a standard deviation in px (>= 0), got {noise_px!r}")
    noise = list(range(as_config(cfg).noise_seeds)) if noise_px > 0 else [0]
    dt = params().dt
    runs = {"classic": rhomboid_run(classic_controller(gain), noise, noise_px)}
    frames = [tracking_metrics(runs["classic"], dt).assign(approach="Classic", seed=-1, noise_seed=noise, gain=gain)]
    for seed, model in models.items():
        runs[f"rl{seed}"] = rhomboid_run(rl_controller(model), noise, noise_px)
        frames.append(tracking_metrics(runs[f"rl{seed}"], dt).assign(approach="RL", seed=seed, noise_seed=noise, gain=np.nan))
    return pd.concat(frames, ignore_index=True).assign(noise_px=float(noise_px)), runs


def table5_ours(rows: pd.DataFrame) -> pd.DataFrame:
    """Table 5 layout: classic = mean over noise seeds; RL = mean over training seeds of their noise means."""
    out = []
    cl = rows[rows.approach == "Classic"]
    out.append({"approach": f"Classic (λ={cl.gain.iloc[0]:g}, ours)", **cl[METRICS].mean().to_dict(), "n": len(cl)})
    rl = rows[rows.approach == "RL"]
    if len(rl):
        per_seed = rl.groupby("seed")[METRICS].mean()
        out.append({"approach": f"RL (ours, {len(per_seed)} seeds)", **per_seed.mean().to_dict(), "n": len(per_seed)})
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------------------ λ sweep
def sweep_lambda_one(p: Mapping[str, Any]) -> dict[str, Any]:
    """One λ of the classic-IBVS sweep (top-level, for :mod:`navlab.sweep`): metrics averaged over noise seeds."""
    noise = list(range(int(p["noise_seeds"])))
    df = tracking_metrics(rhomboid_run(classic_controller(float(p["gain"]), str(p.get("mode", "mean"))), noise),
                          params().dt)
    return {"gain": float(p["gain"]), "mode": str(p.get("mode", "mean")), **{k: float(df[k].mean()) for k in METRICS},
            "ex_std_values": df["ex_std_px"].tolist(), "ey_std_values": df["ey_std_px"].tolist(),
            "lost": int(df["lost"].sum())}


def lambda_sweep(cfg: Ch05Config | str | None = None, gains: Sequence[float] | None = None) -> pd.DataFrame:
    """The classic-IBVS sweep over ``gains`` (default ``cfg.gains``), one row per λ (:func:`sweep_lambda_one`).
    ``cfg``: a :class:`Ch05Config`, or a budget name (notebook 05 passes one)."""
    cfg = as_config(cfg)
    gains = cfg.gains if gains is None else gains
    return pd.DataFrame([sweep_lambda_one({"gain": g, "noise_seeds": cfg.noise_seeds}) for g in gains])


def _sweep_runs(budget: str, seeds: Sequence[int], options: Mapping[str, str]) -> list[SweepRun]:
    """``navlab sweep ch05``: one run per λ of the budget's grid; with ``--set study=classifiers`` one run per
    classifier fit of the budget (Tables 3-4; ``--set models=CNN5,CNN6`` keeps those)."""
    cfg = CONFIG(budget)
    study = options.get("study", "lambda")
    if study == "classifiers":
        from navlab.vision import cnn as V
        from navlab.vision import hog as H

        models = [m.strip() for m in options["models"].split(",") if m.strip()] if options.get("models") else None
        known = [*V.TABLE2, *H.LINEAR_MODELS]
        bad = [m for m in models or [] if m not in known]
        if bad:
            raise ValueError(f"models: unknown classifier(s) {', '.join(bad)}; known: {', '.join(known)}")
        return classifier_sweep_runs(cfg, models)
    if study != "lambda":
        raise ValueError(f"study must be 'lambda' (the classic-IBVS gains) or 'classifiers', got {study!r}")
    if options.get("models"):
        raise ValueError("models= is an option of --set study=classifiers")
    mode = options.get("mode", "mean")
    return [SweepRun(f"gain{g:g}_{mode}", {"gain": float(g), "mode": mode, "noise_seeds": cfg.noise_seeds})
            for g in cfg.gains]


def sweep_run_one(params: Mapping[str, Any]) -> dict[str, Any]:
    """One run of ``navlab sweep ch05`` (top-level, picklable): a λ of the sweep, or a classifier fit."""
    return classifier_sweep_one(params) if params.get("study") == "classifiers" else sweep_lambda_one(params)


def _summarise(results: list[dict]) -> pd.DataFrame:
    clf = classifier_rows_from_sweep(results)
    return clf if len(clf) else pd.DataFrame(results)


SWEEP = Sweep(runs=_sweep_runs, run_one=sweep_run_one,
              options={"mode": "interaction-matrix estimate: current, desired or mean (default)",
                       "study": "lambda (default: the classic-IBVS gains) or classifiers (Tables 3-4, one run per fit)",
                       "models": "with study=classifiers: the classifiers to fit, e.g. CNN5,CNN6,L2R-LR (default: all "
                                 "of the budget's)"},
              summarise=_summarise)


MAX_TUNED_PO = 10.0
"""A tuned classic IBVS may overshoot at most this much (% on both axes); without the limit the lowest error
std always goes to the largest λ of the grid, with PO above 100 %."""

POLimit = float | tuple[float, float] | Mapping[str, float]
"""A PO limit in %: one value for both axes, an ``(x, y)`` pair, or ``{"x": ..., "y": ...}``."""


def _po_limits(max_po: POLimit) -> tuple[float, float]:
    """``max_po`` as ``(x limit, y limit)`` in %."""
    if isinstance(max_po, Mapping):
        return float(max_po["x"]), float(max_po["y"])
    if isinstance(max_po, (tuple, list)):
        if len(max_po) != 2:
            raise ValueError(f"a per-axis PO limit is an (x, y) pair, got {max_po!r}")
        return float(max_po[0]), float(max_po[1])
    return float(max_po), float(max_po)


def tuned_gain(sweep: pd.DataFrame, max_po: POLimit = MAX_TUNED_PO) -> float | None:
    """The λ with the lowest mean error std over both axes among runs that lost nothing and overshoot at
    most ``max_po`` % on each axis (one limit for both, or a per-axis ``(x, y)`` pair); ``None`` if no λ
    qualifies. A NaN PO (no approach started above :data:`PO_MIN_STEP_PX`) counts as no overshoot."""
    lim_x, lim_y = _po_limits(max_po)
    ok = sweep[sweep.lost == 0]
    tuned = ok[(ok.po_ex_pct.fillna(0) <= lim_x) & (ok.po_ey_pct.fillna(0) <= lim_y)]
    if not len(tuned):
        return None
    return float(tuned.loc[(tuned.ex_std_px + tuned.ey_std_px).idxmin(), "gain"])


def best_gain(sweep: pd.DataFrame, max_po: POLimit = MAX_TUNED_PO) -> float:
    """:func:`tuned_gain` (``max_po`` one limit for both axes or a per-axis ``(x, y)`` pair, %), falling back
    to the lowest-std λ among the runs that lost nothing when no λ meets the PO limit."""
    g = tuned_gain(sweep, max_po)
    if g is not None:
        return g
    ok = sweep[sweep.lost == 0]
    return float(ok.loc[(ok.ex_std_px + ok.ey_std_px).idxmin(), "gain"])


def rl_mean_po(rows: pd.DataFrame) -> tuple[float, float]:
    """RL's percent overshoot per axis, %: each training seed's mean of ``po_ex_pct`` / ``po_ey_pct`` over its
    noise seeds (the columns :func:`tracking_metrics` fills for every controller, as the sweep's PO), then the
    mean over seeds, the number Table 5 ours shows (NaN for an axis with no RL PO measured)."""
    rl = rows[rows.approach == "RL"]
    if not len(rl):
        return float("nan"), float("nan")
    per_seed = rl.groupby("seed")[["po_ex_pct", "po_ey_pct"]].mean()
    return float(per_seed.po_ex_pct.mean()), float(per_seed.po_ey_pct.mean())


# ------------------------------------------------------------------------------------------ static convergence
def static_convergence(controller: Callable, steps: int = 400) -> np.ndarray:
    """Mean error norm (px) per step over the validation starts, static bucket, no noise: (steps,)."""
    p = params()
    starts = T.validation_starts(p)
    run = rollout_tracking(controller, np.zeros((steps, 2)), starts, p, 0.0,
                           [np.random.default_rng(0) for _ in starts])
    return np.linalg.norm(run.error_px, axis=2).mean(axis=1)


# ------------------------------------------------------------------------------------------ Fig. 10 conventions
FIG10_EPISODES = {"smoke": 2, "quick": 6, "full": 20}
"""Episodes per agent and ``first_shaping`` convention in :func:`fig10_conventions`' evaluation, per budget; a
hand-made config gets the quick count. Each is 400 steps through :class:`ServoEnv`, about 1 ms a step on an idle
core and 3-4 ms on the loaded 2-core box (quick: 3 seeds × 2 conventions × 6 episodes = 14 400 steps). Few are
needed: under ``"zero"`` the return of a policy that centres the bucket hardly varies, and under
``"reset_state"`` it varies with the start by the std of ``shaping_0`` (:func:`reset_shaping_stats`, ~11.5)."""
FIG10_SEED_BASE = 30_000
"""Env seed of evaluation episode k is ``FIG10_SEED_BASE + k``, the same under both conventions (apart from
``ch05_train.VALIDATION_SEED`` and the rhomboid's :data:`NOISE_SEED_BASE`)."""
FIG10_FROM_EPISODE = 200
"""Fig. 10's text: the return "reaches a stable value around zero from episode 200"."""


def reset_shaping_stats(p: ServoParams | None = None, n: int = 400) -> tuple[float, float]:
    """Mean and std of ``shaping_0`` (Eq. 6 at the reset state: de = 0, a = 0) over the start distribution,
    the uniform square of half-width ``start_half_width`` (midpoint rule on an ``n × n`` grid; deterministic).

    This is the expected difference between an episode's return under ``first_shaping="zero"`` and under
    ``"reset_state"`` (only r_0 differs, by ``shaping_0``); the training records keep no start per episode, so
    the recorded training returns can be moved to the other convention only by this mean.
    """
    p = p or params()
    h = p.start_half_width
    g = -h + (np.arange(n) + 0.5) * (2 * h / n)
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    e = roi_error(project_corners(xy, np.zeros_like(xy), p, noise=0.0), p.camera)
    s0 = shaping(e, np.zeros_like(e), np.zeros_like(e), p)
    return float(s0.mean()), float(s0.std())


def episode_returns(model: Any, first_shaping: str, episodes: int = FIG10_EPISODES["quick"],
                    seed_base: int = FIG10_SEED_BASE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The deterministic actor of ``model`` for ``episodes`` full episodes of :class:`ServoEnv` under the
    ``first_shaping`` convention, episode k from env seed ``seed_base + k`` (run in lockstep, one actor call
    per step for all). Returns ``(return (episodes,), shaping_0 (episodes,), lost (episodes,) bool)``: the
    undiscounted episode return, the reset state's Eq. 6 shaping (de = 0, a = 0) and whether the target left
    the image (a -100 terminal step)."""
    p = dataclasses.replace(params(), first_shaping=first_shaping)
    act = rl_controller(model)
    envs = [ServoEnv(p) for _ in range(episodes)]
    obs, s0 = [], []
    for k, env in enumerate(envs):
        o, info = env.reset(seed=seed_base + k)
        obs.append(o)
        e0 = np.asarray(info["error_px"]) / np.array([p.camera.width, p.camera.height])
        s0.append(float(shaping(e0, np.zeros(2), np.zeros(2), p)))
    obs_arr = np.array(obs)
    ret, lost = np.zeros(episodes), np.zeros(episodes, bool)
    live = np.ones(episodes, bool)
    while live.any():
        a = np.clip(act(None, obs_arr), -p.v_max, p.v_max)
        for k in np.flatnonzero(live):
            o, r, term, trunc, _ = envs[k].step(a[k])
            obs_arr[k], ret[k] = o, ret[k] + r
            lost[k] |= term
            live[k] = not (term or trunc)
    return ret, np.array(s0), lost


def fig10_conventions(curves: Mapping[int, Any], models: Mapping[int, Any],
                      episodes: int = FIG10_EPISODES["quick"]) -> pd.DataFrame:
    """Fig. 10's return under both ``first_shaping`` conventions, one row per seed and convention.

    ``train_late_return`` / ``train_from_ep200_return``: the training curve's mean return over its last 20 % of
    episodes (the statistic of the Fig. 10 claim) and from episode :data:`FIG10_FROM_EPISODE` on. The agents were
    trained under ``"reset_state"``, so those are the recorded values; under ``"zero"`` they are the recorded ones
    plus the mean ``shaping_0`` of the start distribution (:func:`reset_shaping_stats`; the record has no
    per-episode start), an estimate with standard error ``train_shift_se`` (std of ``shaping_0`` over
    √episodes of the window). ``eval_*``: the selected (shipped) policy's deterministic actor over ``episodes``
    episodes from the same env seeds under each convention (:func:`episode_returns`): measured, not estimated;
    ``eval_shaping0_mean`` is the mean ``shaping_0`` of those episodes, the exact gap between the two
    conventions' ``eval_return_mean``. Returns are undiscounted sums of Eq. 7's rewards.
    """
    s0_mean, s0_std = reset_shaping_stats()
    out = []
    for seed in sorted(set(curves) | set(models)):
        arr = np.asarray(curves.get(seed, []), float)
        n = len(arr)
        late = arr[int(0.8 * n):, 1] if n >= 10 else np.empty(0)
        from200 = arr[FIG10_FROM_EPISODE:, 1] if n > FIG10_FROM_EPISODE else np.empty(0)
        evals = {c: episode_returns(models[seed], c, episodes) for c in FIRST_SHAPING} if seed in models else {}
        for conv in FIRST_SHAPING:
            shift = 0.0 if conv == "reset_state" else s0_mean  # the curves were recorded under "reset_state"
            row: dict[str, Any] = {
                "seed": seed, "first_shaping": conv,
                "train_basis": "recorded" if conv == "reset_state" else "recorded + mean shaping_0 (estimate)",
                "train_late_return": float(late.mean() + shift) if late.size else np.nan,
                "train_from_ep200_return": float(from200.mean() + shift) if from200.size else np.nan,
                "train_shift_se": 0.0 if conv == "reset_state" or not late.size else float(s0_std / np.sqrt(late.size)),
                "train_episodes": n,
            }
            if conv in evals:
                ret, s0, lost = evals[conv]
                row |= {"eval_return_mean": float(ret.mean()), "eval_return_std": float(ret.std(ddof=1)),
                        "eval_shaping0_mean": float(s0.mean()), "eval_lost": int(lost.sum()), "eval_episodes": len(ret)}
            out.append(row)
    return pd.DataFrame(out)


# ------------------------------------------------------------------------------------------ claims
def _tuned_claim(rl: pd.DataFrame, sweep: pd.DataFrame, limit: tuple[float, float], which: str, limit_text: str,
                 paper: str, limit_rule: str) -> dict[str, str]:
    """One "RL's error std is below <which> classic IBVS" row: the classic λ of :func:`tuned_gain` under the
    per-axis PO ``limit`` (%, x and y) against RL's per-seed stds (``rl``: one row per seed), each axis with
    :func:`navlab.claims.greater` and the axes joined with :func:`navlab.claims.every`. Undetermined (and why)
    when the limit is not measured or no λ of the sweep qualifies."""
    text = f"RL's error std is below {which} classic IBVS on our simulator"
    rule = (f"rule: classic λ = the lowest mean error std of the λ sweep among the runs that lost nothing with "
            f"PO ≤ {limit_rule}")
    if not all(np.isfinite(limit)):
        return C.claim(f"{text} ({limit_text})", paper, "RL's PO not measured",
                       C.undetermined(f"{rule}; RL's PO is NaN on an axis (no approach started above "
                                      f"{PO_MIN_STEP_PX:g} px): no limit to match"))
    g = tuned_gain(sweep, limit)
    if g is None:
        grid = ", ".join(f"λ={r.gain:g} (PO {r.po_ex_pct:.1f} / {r.po_ey_pct:.1f} %, lost {int(r.lost)})"
                         for r in sweep.itertuples())
        return C.claim(f"{text} ({limit_text}: no λ qualifies)", paper, "no classic λ of the sweep qualifies",
                       C.undetermined(f"{rule}; no λ of the sweep lost nothing with PO ≤ {limit[0]:.1f} / "
                                      f"{limit[1]:.1f} % (x / y), so there is no classic run to compare with: {grid}"))
    best = sweep[sweep.gain == g].iloc[0]
    dec = C.every({ax: C.greater(rl[f"e{ax}_std_px"], best[f"e{ax}_std_values"], names=("RL", f"classic λ={g:g}"),
                                 higher_is_better=False) for ax in "xy"}, what="axes")
    # the matched λ and its PO go into the rule itself, ahead of the per-axis numbers, so the row says what it
    # compared with; the Decision keeps its verdict and its why tag
    matched = (f"{rule}, here ≤ {limit[0]:.1f} / {limit[1]:.1f} % (x / y): picked λ = {g:g}, PO "
               f"{best.po_ex_pct:.1f} / {best.po_ey_pct:.1f} %; then ")
    dec = C.Decision(dec.holds, matched + dec.evidence.removeprefix("rule: "), dec.why)
    return C.claim(f"{text} (λ = {g:g}, {limit_text})", paper,
                   f"classic λ={g:g}: x {best.ex_std_px:.1f}, y {best.ey_std_px:.1f} px, PO {best.po_ex_pct:.1f} / "
                   f"{best.po_ey_pct:.1f} %, roughness {best.smoothness_mps_per_step:.4f} m/s per step", dec)


def claims(rows: pd.DataFrame, sweep: pd.DataFrame, conv: Mapping[str, np.ndarray], curves: Mapping[int, Any],
           clf: pd.DataFrame | None, rows_noise_free: pd.DataFrame | None = None,
           clf_cfg: Ch05Config | None = None) -> pd.DataFrame:
    """The paper's claims judged on this run (see the module docstring).

    ``rows_noise_free``: :func:`rhomboid_table` with ``noise_px=0``, the condition the agents trained in. Given, the
    two claims that pixel noise moves most (error std, smoothness) are judged there too, so that the verdict at
    1 px is not read as the agents' own roughness: they never saw noise while training. ``clf_cfg``: the config
    whose classifiers Tables 3-4's claims are about (a fit it has and ``clf`` lacks is an undetermined case; see
    :func:`~navlab.experiments.ch05_claims.classifier_claims`); ``None``: the classifiers in ``clf``.
    """
    out = []
    cl = rows[rows.approach == "Classic"]
    rl = rows[rows.approach == "RL"].groupby("seed")[METRICS].mean()
    paper5 = "Table 5: RL 34.6 / 34.2 px vs classic 41.3 / 39.3 px"
    if len(rl):
        dec = C.every({ax: C.greater(rl[f"e{ax}_std_px"], cl[f"e{ax}_std_px"], names=("RL", "classic λ=0.75"),
                                     higher_is_better=False) for ax in "xy"}, what="axes")
        out.append(C.claim("RL's error std is below classic IBVS's (λ = 0.75)", paper5,
                           f"RL x {C.fmt_spread(rl.ex_std_px)}, y {C.fmt_spread(rl.ey_std_px)}; classic x "
                           f"{C.fmt_spread(cl.ex_std_px)}, y {C.fmt_spread(cl.ey_std_px)} px", dec))
        out.append(_tuned_claim(rl, sweep, (MAX_TUNED_PO, MAX_TUNED_PO), "the best-tuned",
                                f"PO ≤ {MAX_TUNED_PO:g} %", "not in the paper (λ = 0.75 was tuned for Gazebo)",
                                f"{MAX_TUNED_PO:g} % on both axes (a fixed limit)"))
        # RL overshoots far more than 10 % on our simulator, so the row above holds classic to a tighter
        # overshoot than RL itself; this one lets classic overshoot as much as RL does, axis by axis
        po_x, po_y = rl_mean_po(rows)
        out.append(_tuned_claim(rl, sweep, (po_x, po_y), "the overshoot-matched",
                                f"PO ≤ RL's {po_x:.1f} / {po_y:.1f} %",
                                "not in the paper (Table 5's 'percentage overshoot (PO)': RL 3.46 / 1.46 %, classic "
                                "1.74 / 1.35 %, about matched there)",
                                f"RL's own mean PO on each axis (the mean over {len(rl)} seeds of each seed's mean "
                                "over its noise seeds)"))
        dec = C.every({ax: C.below(rl[f"e{ax}_mean_px"].abs(), 1.0, name=f"|mean e_{ax}| px") for ax in "xy"}, what="axes")
        out.append(C.claim("RL's mean error is under 1 px", "Table 5: -0.4 / -0.9 px",
                           f"x {C.fmt_spread(rl.ex_mean_px)}, y {C.fmt_spread(rl.ey_mean_px)} px", dec))
        dec = C.every({ax: C.below(rl[f"e{ax}_ss_px"], 0.5, name=f"e_{ax}(ss) px") for ax in "xy"}, what="axes")
        out.append(C.claim("RL's steady-state error is under 0.5 px", "Table 5: 0.22 / 0.12 px",
                           f"x {C.fmt_spread(rl.ex_ss_px)}, y {C.fmt_spread(rl.ey_ss_px)} px; classic "
                           f"{cl.ex_ss_px.mean():.2f} / {cl.ey_ss_px.mean():.2f} px", dec))
        dec = C.greater(rl.smoothness_mps_per_step, cl.smoothness_mps_per_step, names=("RL", "classic λ=0.75"),
                        higher_is_better=False)
        out.append(C.claim("RL's commands are smoother (mean |Δa| per step)", "§5.3.2: 'slightly lower oscillatory response'",
                           f"RL {C.fmt_spread(rl.smoothness_mps_per_step, '{:.4f}')}, classic "
                           f"{C.fmt_spread(cl.smoothness_mps_per_step, '{:.4f}')} m/s per step", dec))
        if rows_noise_free is not None:
            out += noise_free_claims(rows_noise_free, paper5)
    else:
        for text, paper in (("RL's error std is below classic IBVS's (λ = 0.75)", paper5),
                            ("RL's mean error is under 1 px", "Table 5"), ("RL's steady-state error is under 0.5 px", "Table 5"),
                            ("RL's commands are smoother (mean |Δa| per step)", "§5.3.2")):
            out.append(C.claim(text, paper, "no RL agent", C.undetermined("no RL agent was available")))
    stats = {s: training_curve_stats(c) for s, c in curves.items()}
    good = {s: v for s, v in stats.items() if np.isfinite(v["late_return"])}
    if good:
        late = [v["late_return"] for v in good.values()]
        dec = C.every({"return ≈ 0": C.below(np.abs(late), 10.0, name="|late return|"),
                       "Q rises": q_rises_within_seeds({s: curves[s] for s in good})}, what="parts")
        out.append(C.claim("Training: the return settles near 0 while Q keeps rising (Fig. 10)",
                           "Fig. 10: return ≈ 0 from episode 200; Q rises until episode 1250",
                           f"late return {C.fmt_spread(late)}; Q early {C.fmt_spread([v['q_early'] for v in good.values()])}"
                           f" → late {C.fmt_spread([v['q_late'] for v in good.values()])} "
                           f"({', '.join(str(v['episodes']) for v in good.values())} episodes)", dec))
    else:
        out.append(C.claim("Training: the return settles near 0 while Q keeps rising (Fig. 10)", "Fig. 10",
                           "no training curve", C.undetermined("too few recorded episodes")))
    if "classic" in conv:
        final_c = float(conv["classic"][-20:].mean())
        rl_final = [float(v[-20:].mean()) for k, v in conv.items() if k.startswith("rl")]
        parts = {"classic → 0": C.below(final_c, 0.01, name="classic final |e| px", fmt="{:.2g}")}
        if rl_final:
            parts["RL bias"] = C.above(rl_final, 0.5, name="RL final |e| px")
        out.append(C.claim("Noiseless, static target: classic IBVS converges exponentially to 0, RL keeps a bias",
                           "not claimed by the paper (a finding of this simulator)",
                           f"final |e|: classic {final_c:.2g} px, RL {C.fmt_spread(rl_final) if rl_final else 'n/a'}",
                           C.every(parts, what="parts")))
    if clf is not None and len(clf):
        out += classifier_claims(clf, clf_cfg)
    return C.claims_table(out)


# ------------------------------------------------------------------------------------------ run
def load_models(seeds: Sequence[int], cfg: Ch05Config | str | None, progress: bool = False,
                weights: str | None = None) -> tuple[dict[int, Any], dict[int, Any]]:
    """RL agents per seed (pretrained of ``cfg.budget`` or larger, else trained now) and their records.
    ``cfg``: a :class:`Ch05Config`, or a budget name (notebook 05 passes one); ``weights`` (default
    ``cfg.agent_weights``): the validation-selected policies or the runs' last weights."""
    cfg = as_config(cfg)
    models, records = {}, {}
    for s in seeds:
        models[s], records[s] = get_agent(s, cfg, progress, weights)
    return models, records


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = False,
        classifiers: bool = True) -> ExperimentResult:
    """The whole chapter at ``budget``: Table 5 ours beside the paper's, the λ sweep, convergence, Tables 3-4, claims."""
    from navlab import papers
    from navlab.plotting import ch05 as P

    cfg = CONFIG(budget)
    budget = cfg.budget
    seeds = list(cfg.seeds) if seeds is None else list(seeds)
    models, records = load_models(seeds, cfg, progress)
    rows, runs = rhomboid_table(models, cfg)
    # the agents trained without pixel noise: the same run without it, beside the chapter's 1 px (#21)
    rows0, _ = rhomboid_table(models, cfg, noise_px=0.0)
    sweep = lambda_sweep(cfg)
    conv = {"classic": static_convergence(classic_controller())}
    for s, m in models.items():
        conv[f"rl{s}"] = static_convergence(rl_controller(m))
    curves = {s: r.extra.get("curve", []) for s, r in records.items()}
    # Fig. 10 depends on shaping_{-1}, which the paper leaves open: the return under both conventions
    fig10 = fig10_conventions(curves, models, FIG10_EPISODES.get(budget, FIG10_EPISODES["quick"]))
    # The classifiers of Tables 3-4 are trained by the run itself (no shipped weights), except at full: there the
    # paper's scale costs days of CPU, so the run reads the fits the resumable sweep wrote into data/sweeps/ (a subset;
    # the claims count what is missing as undetermined). With none shipped, a run on shipped agents only (`navlab
    # report --no-train`) leaves the classifiers out and says so.
    clf = (classifier_rows(cfg, progress=progress, train=cfg.budget != "full" or training_allowed())
           if classifiers else None)
    skip_clf = classifiers and clf is None
    tables = {"rhomboid_runs": rows, "table5": pd.concat([table5_ours(rows), papers.table(STUDY, "table5").assign(
        approach=lambda d: d.approach + " (paper)")], ignore_index=True), "table5_noise_free": table5_ours(rows0),
        "lambda_sweep": sweep.drop(
        columns=["ex_std_values", "ey_std_values"]), "fig10_conventions": fig10}
    figures = {"rhomboid": P.plot_rhomboid(runs, params()), "lambda_frontier": P.plot_lambda_frontier(sweep, rows),
               "convergence": P.plot_convergence(conv, params().dt),
               "training": P.plot_training(curves, zero_shift=reset_shaping_stats()[0])}
    if clf is not None:
        tables["classifier_runs"] = clf
        tables["table4"] = table4_ours(clf, "paper")
        tables["table3"] = table4_ours(clf, "paper", "train")
        if (clf.split == "grouped").any():
            tables["table4_grouped"] = table4_ours(clf, "grouped")
        figures["tradeoff"] = P.plot_tradeoff(tables["table4"], papers.table(STUDY, "table4"))
    table = claims(rows, sweep, conv, curves, clf, rows0, clf_cfg=cfg)
    if skip_clf:
        table = C.claims_table([*table.to_dict("records"), C.claim(
            "Tables 3-4: the CNN classifiers (every CNN beats HOG + LR/SVM; CNN5 the best trade-off)",
            "Tables 3-4", "not run",
            C.undetermined("rule: not run; the classifiers at the paper's scale are trained by the run itself "
                           "(no shipped weights) and training is off (NAVLAB_NO_TRAIN=1): "
                           "`navlab run ch05 --budget full` trains them"))])
    return ExperimentResult(name=CHAPTER, budget=budget, seeds=list(seeds), tables=tables, figures=figures,
                            claims=table,
                            extra={"models": models, "records": records, "runs": runs, "convergence": conv})


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="DDPG image-based visual servoing vs classic IBVS; CNN vs HOG + LR/SVM (Sampedro et al., Tables 2-5)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=train,
    sweep=SWEEP,
    key_figures=("rhomboid", "lambda_frontier", "tradeoff"),
    agent_quality=agent_quality,
)
