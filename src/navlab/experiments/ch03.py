"""Chapter 03: DQN (8 fixed headings) vs A2C (continuous headings) for connectivity-aware UAV
trajectories, after the connectivity thesis (``shared/papers/004``, Chapters 3–5).

``run`` evaluates, for each start of Table 5.1 and each algorithm, one greedy flight per seed and
reports what Tables 5.4–5.6 report (average, best and worst SINR along the flight, flight distance)
beside the thesis's numbers, with the trajectories over the SINR heat map (Figs. 5.2/5.4/5.6) and
the SINR along the flight (Figs. 5.3/5.5/5.7).

Agents are Stable-Baselines3 ``DQN`` (``discrete`` mode) and ``A2C`` (``continuous`` mode). At
every budget both get the same number of env steps. At ``full`` they use the hyperparameters of
Tables 5.2 and 5.3 exactly and SB3's defaults for everything the tables leave out (checked by a
test against the transcribed tables); ``quick`` and ``smoke`` change what the budget forces and say
so in :class:`Ch03Config` (listed in ``docs/ch03.md``). One policy per algorithm is trained with
the start drawn at each reset from the three starts, its x jittered by up to
``CONFIG.train_start_jitter_m`` (the state holds the UAV position, so one policy serves all three),
then evaluated greedily from each exact start. The best checkpoint is chosen on
:data:`VALIDATION_STARTS`, never on the evaluation starts.

At ``smoke`` and ``quick``, ``run`` uses the pretrained agents (your own in
``results/pretrained/ch03`` first, else the shipped ones in ``data/pretrained/ch03``, made by
``navlab train ch03 --budget quick --seed 0-2 --ship``) and trains only seeds that have none.

The chapter lives in three modules; this one re-exports the other two, so that ``from
navlab.experiments.ch03 import X`` works for every name:

* :mod:`navlab.experiments.ch03_train`: :data:`CONFIG` (one :class:`Ch03Config` per budget), the env,
  the agents, training and the pretrained agents;
* :mod:`navlab.experiments.ch03_batches`: the algorithms on a fixed batch (Exercises 4 and 5);
* this module: evaluation against Tables 5.4–5.6, the claims, the widget's flights in another city,
  :func:`run` and the "feel it first" path of your own.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.envs.connectivity_city import START_POINTS, default_scene
from navlab.envs.radio import Scene, heatmap
from navlab.experiments.base import Experiment, ExperimentResult
# the batches of Exercises 4-5 and the config, agents and training, re-exported under their old names
from navlab.experiments.ch03_batches import A2CBatch, DQNBatch, a2c_fixed_rollout, dqn_fixed_batch  # noqa: F401
from navlab.experiments.ch03_train import (  # noqa: F401
    ALGORITHMS, CHAPTER, CONFIG, DEFAULT_OMEGA, MODE, OMEGA_SETTINGS, QUALITY_FLOOR, START_LABELS, STUDY,
    VALIDATION_STARTS, A2CHyper, Ch03Config, DQNHyper, _check_algorithm, as_config, available_agents,
    build_model, current_env_params, default_seeds, fly, get_agents, load_agent, make_env, pretrained_name,
    reward_variant_flights, starts_reaching_goal, train, train_agent, training_config, training_jobs)
from navlab.papers import side_by_side, table
from navlab.pretrained import list_pretrained

PAPER_TABLES = {0: "table5_4", 1: "table5_5", 2: "table5_6"}
METRICS = ("avg_sinr_db", "best_sinr_db", "worst_sinr_db", "flight_distance_m")


# --------------------------------------------------------------------------- evaluation
def metrics_frame(runs: Sequence[dict]) -> pd.DataFrame:
    """One row per (start, algorithm, seed) with the metrics of Tables 5.4–5.6."""
    rows = [{"start": r["start_label"], "algorithm": r["algorithm"], "seed": r["seed"],
             **{m: r[m] for m in METRICS}, "reached_goal": r["reached_goal"],
             "collisions": r["collisions"], "return": r["return"]} for r in runs]
    return pd.DataFrame(rows)


def paper_results() -> pd.DataFrame:
    """Tables 5.4–5.6 of the thesis in one long frame (labelled as the paper's in ``attrs``)."""
    frames = [table(STUDY, name) for name in PAPER_TABLES.values()]
    out = pd.concat(frames, ignore_index=True)
    out.attrs.update({"paper": frames[0].attrs["paper"], "paper_table": "Tables 5.4–5.6"})
    return out


def compare_with_paper(ours: pd.DataFrame, budget: str, seeds: Sequence[int]) -> pd.DataFrame:
    """Our metrics (mean ± std over seeds) beside Tables 5.4–5.6."""
    return side_by_side(ours, paper_results(), keys=["start", "algorithm"], metrics=METRICS,
                        budget=budget, seeds=list(seeds), paper_label="thesis Tables 5.4–5.6")


def goal_decision(reached: dict[tuple[str, str], pd.Series]) -> tuple[C.Decision, int, int]:
    """"Both reach the goal from every start", a universal claim over the greedy flights.

    ``reached[(start, algorithm)]``: one bool per seed (a flight each). Each (start, algorithm) is a case of
    :func:`navlab.claims.every`: ``yes`` when all its flights reach the goal, ``no`` when any does not; so
    one failed flight refutes the claim (the thesis flies each start once and every flight arrives).
    Returns the decision, the flights that reach the goal and all flights.
    """
    cases = {}
    for (s, a), v in reached.items():
        k, n = int(np.asarray(v, dtype=bool).sum()), int(len(v))
        cases[f"{s} {a}"] = (C.Decision("yes" if k == n else "no",
                                        f"rule: every greedy flight reaches the goal; {k}/{n} flights do")
                             if n else C.undetermined("rule: every greedy flight reaches the goal; no flights"))
    n_ok = sum(int(np.asarray(v, dtype=bool).sum()) for v in reached.values())
    n_all = sum(len(v) for v in reached.values())
    return C.every(cases, what="start and algorithm pairs"), n_ok, n_all


def claims(ours: pd.DataFrame, similar_distance: float = 0.05, same_best_db: float = 0.5) -> pd.DataFrame:
    """The thesis's claims (Section 5.4) judged on our per-seed metrics (schema of :mod:`navlab.claims`).

    Each per-start comparison is decided over seeds (:func:`navlab.claims.greater` /
    :func:`~navlab.claims.similar`), then joined over the three starts with
    :func:`~navlab.claims.every`: the thesis states each claim for every start (Section 5.4 compares
    the two algorithms start by start), so one start where it is refuted refutes it ("no"), and a
    start left undetermined leaves it undetermined. "Similar distance" means within
    ``similar_distance`` (5 %; the thesis's own largest gap is 3.7 %); "the same best SINR" within
    ``same_best_db`` dB. "Both reach the goal from every start" is universal too: every greedy flight
    (start, algorithm, seed) must reach the goal, and one flight that does not makes it "no".
    """
    paper = paper_results().set_index(["start", "algorithm"])
    starts = [s for s in START_LABELS if {"A2C", "DQN"} <= set(ours.loc[ours.start == s, "algorithm"])]

    def per_seed(start: str, algorithm: str, metric: str) -> pd.Series:
        return ours[(ours.start == start) & (ours.algorithm == algorithm)][metric]

    def paper_pair(metric: str, unit: str) -> str:
        return "; ".join(f"{s}: A2C {paper.loc[(s, 'A2C'), metric]:g}, DQN {paper.loc[(s, 'DQN'), metric]:g} {unit}"
                         for s in starts)

    def ours_pair(metric: str, unit: str) -> str:
        return "; ".join(f"{s}: A2C {C.fmt_spread(per_seed(s, 'A2C', metric))}, "
                         f"DQN {C.fmt_spread(per_seed(s, 'DQN', metric))} {unit}" for s in starts)

    names = ("A2C", "DQN")
    if not starts:
        nothing = C.undetermined("rule: universal claim over the starts; no start flown by both algorithms")
        sinr = dist = best = goal = nothing
        n_ok = n_all = 0
    else:
        sinr = C.every({s: C.greater(per_seed(s, "A2C", "avg_sinr_db"), per_seed(s, "DQN", "avg_sinr_db"),
                                     names=names) for s in starts}, what="starts")
        dist = C.every({s: C.similar(per_seed(s, "A2C", "flight_distance_m"), per_seed(s, "DQN", "flight_distance_m"),
                                     similar_distance, relative=True, names=names) for s in starts}, what="starts")
        best = C.every({s: C.similar(per_seed(s, "A2C", "best_sinr_db"), per_seed(s, "DQN", "best_sinr_db"),
                                     same_best_db, names=names) for s in starts}, what="starts")
        goal, n_ok, n_all = goal_decision({(s, a): per_seed(s, a, "reached_goal") for s in starts for a in ALGORITHMS})
    rows = [
        C.claim("A2C keeps a higher average SINR than DQN from every start", paper_pair("avg_sinr_db", "dB"),
                ours_pair("avg_sinr_db", "dB"), sinr),
        C.claim(f"over similar flight distances (within {100 * similar_distance:.0f} %)",
                paper_pair("flight_distance_m", "m"), ours_pair("flight_distance_m", "m"), dist),
        C.claim(f"both reach the same best SINR (within {same_best_db:g} dB)", paper_pair("best_sinr_db", "dB"),
                ours_pair("best_sinr_db", "dB"), best),
        C.claim("both reach the goal from every start", "one flight per algorithm and start, each reaches the goal",
                f"{n_ok}/{n_all} flights reach the goal", goal),
    ]
    return C.claims_table(rows)


# --------------------------------------------------------------------------- flights in another city
# (the widget panel's computation: pretrained policies flown in a city with one BS moved, or retrained there)
OMEGA2_CHOICES = tuple(w2 for _, w2 in OMEGA_SETTINGS)
_AGENTS: dict[tuple[str, int, tuple[float, float]], Any] = {}


def pretrained_agent(algorithm: str, seed: int, omega: tuple[float, float]):
    """The pretrained agent (user-trained first, else shipped), loaded once per session with the
    env-parameter check of ``load_agent`` and kept in a module-level cache."""
    key = (algorithm, int(seed), tuple(omega))
    if key not in _AGENTS:
        _AGENTS[key] = load_agent(algorithm, seed, omega)
    return _AGENTS[key]


def omega_from_slider(omega2: float) -> tuple[float, float]:
    """The slider sets ω2; ω1 = 1 − ω2. Only the shipped settings are accepted (others would need
    a retrain), and the error lists them."""
    for w1, w2 in OMEGA_SETTINGS:
        if math.isclose(float(omega2), w2, abs_tol=1e-9):
            return (w1, w2)
    raise ValueError(f"no pretrained policies at ω2 = {omega2!r}; shipped ω2 values: "
                     f"{', '.join(f'{w:g}' for w in OMEGA2_CHOICES)}")


def scene_with_bs(bs_index: int, x: float, y: float, base: Scene | None = None) -> Scene:
    """The default scene with base station ``bs_index`` moved to (x, y) m (validated by :class:`Scene`:
    a BS inside a building or outside the area raises a ``ValueError`` naming it)."""
    base = base or default_scene()
    if not 0 <= int(bs_index) < len(base.base_stations):
        raise ValueError(f"bs_index must be 0..{len(base.base_stations) - 1}, got {bs_index!r}")
    pos = [(b.x, b.y, b.height) for b in base.base_stations]
    pos[int(bs_index)] = (float(x), float(y), base.base_stations[int(bs_index)].height)
    return base.with_base_stations(pos)


def fly_pretrained(omega2: float, start: int, scene: Scene | None = None, seed: int = 0) -> list[dict]:
    """Greedy flights of the pretrained DQN and A2C (seed ``seed``, trained at ω2 on the default city)
    from ``start``, flown in ``scene`` (default: the city they were trained on)."""
    omega = omega_from_slider(omega2)
    runs = []
    for algorithm in ALGORITHMS:
        model = pretrained_agent(algorithm, seed, omega)
        r = fly(model, algorithm, int(start), omega, scene)
        r["seed"] = seed
        runs.append(r)
    return runs


def retrain_and_fly(omega2: float, start: int, scene: Scene, budget: Ch03Config | str = "smoke", seed: int = 0,
                    timesteps: int | None = None, progress: bool = False) -> list[dict]:
    """Train DQN and A2C on ``scene`` at ``budget``'s size (or ``timesteps``) and fly them from ``start``.
    ω2 may be any value in [0, 1) here (ω1 = 1 − ω2). ``budget``: a :class:`Ch03Config` or a budget name
    (the widget and notebook 03 pass a name; see :func:`~navlab.experiments.ch03_train.as_config`)."""
    if not 0.0 <= float(omega2) < 1.0:
        raise ValueError(f"omega2 must be in [0, 1) so that ω1 = 1 − ω2 > 0, got {omega2!r}")
    omega = (1.0 - float(omega2), float(omega2))
    cfg = as_config(budget)
    runs = []
    for algorithm in ALGORITHMS:
        model, _, _ = train_agent(algorithm, cfg, seed, omega, scene=scene, timesteps=timesteps, progress=progress)
        r = fly(model, algorithm, int(start), omega, scene)
        r["seed"] = seed
        runs.append(r)
    return runs


# --------------------------------------------------------------------------- the experiment
def evaluate_agents(agents: dict[tuple[str, int], Any], omega: Sequence[float] = DEFAULT_OMEGA,
                    scene: Scene | None = None) -> list[dict]:
    """Greedy flights of every agent from every start."""
    runs = []
    for (algorithm, seed), model in agents.items():
        for s in range(len(START_POINTS)):
            r = fly(model, algorithm, s, omega, scene)
            r["seed"] = seed
            runs.append(r)
    return runs


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True) -> ExperimentResult:
    """Tables 5.4–5.6 and Figs. 5.2–5.7 for our city (see the module doc)."""
    from navlab.plotting.ch03 import heatmap_figure, sinr_figure, trajectories_figure

    cfg = CONFIG(budget)
    budget = cfg.budget
    seeds = list(seeds) if seeds is not None else list(cfg.seeds)
    scene = default_scene()
    heat = heatmap(scene, 2.0)
    agents = get_agents(cfg, seeds, progress=progress)
    runs = evaluate_agents(agents)
    ours = metrics_frame(runs)
    result = ExperimentResult(name=CHAPTER, budget=budget, seeds=seeds, claims=claims(ours))
    result.tables["metrics_per_seed"] = ours
    result.tables["tables5_4_to_5_6_side_by_side"] = compare_with_paper(ours, budget, seeds)
    result.figures["heatmap"] = heatmap_figure(scene, heat)
    result.figures["trajectories"] = trajectories_figure(scene, runs, heat)
    result.figures["sinr_along_flight"] = sinr_figure(runs)
    result.extra.update({"runs": runs, "agents": agents, "heat": heat, "scene": scene})
    return result


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="DQN vs A2C for connectivity-aware UAV trajectories (connectivity thesis, Ch. 3–5)",
    study=STUDY,
    run=run,
    key_figures=("trajectories", "sinr_along_flight"),
    agent_quality=starts_reaching_goal,
    default_seeds=default_seeds,
    train=train,
)


# --------------------------------------------------------------------------- feel it first: a path of your own
def path_sinr(waypoints: Sequence[Sequence[float]], scene: Scene | None = None, spacing: float = 5.0) -> dict:
    """SINR along the polyline through ``waypoints`` ((k, 2) x, y in m) at the UAV altitude, sampled
    every ``spacing`` m: ``{"points": (N, 2), "sinr_db": (N,), "length_m", "avg_sinr_db", "worst_sinr_db",
    "crosses_tall_building"}``. The average is over distance (equal spacing), like the agents' flights
    sampled once per 30 m step. Raises ``ValueError`` for fewer than 2 waypoints or a point outside the area."""
    from navlab.envs.radio import sinr_db

    scene = scene or default_scene()
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
        raise ValueError(f"waypoints must be a (k >= 2, 2) array of x, y in m, got shape {wp.shape}")
    w, h = scene.size
    if (wp < 0).any() or (wp[:, 0] > w).any() or (wp[:, 1] > h).any():
        raise ValueError(f"every waypoint must lie in the {w:g} m × {h:g} m area, got {wp.tolist()}")
    if spacing <= 0:
        raise ValueError(f"spacing must be > 0 m, got {spacing}")
    seg = np.diff(wp, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    length = float(seg_len.sum())
    s = np.linspace(0.0, length, max(2, int(math.ceil(length / spacing)) + 1))
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    pts = np.column_stack([np.interp(s, cum, wp[:, 0]), np.interp(s, cum, wp[:, 1])])
    z = np.full((len(pts), 1), scene.uav_height)
    sinr = np.asarray(sinr_db(np.hstack([pts, z]), scene), dtype=float)
    tall = [b for b in scene.buildings if b.height > scene.uav_height]
    boxes = np.array([[*b.bounds] for b in tall]).reshape(-1, 4)
    hits = bool(len(boxes)) and any(_segment_crosses_footprint(p, q, boxes) for p, q in zip(wp[:-1], wp[1:]))
    return {"points": pts, "sinr_db": sinr, "length_m": length, "avg_sinr_db": float(sinr.mean()),
            "worst_sinr_db": float(sinr.min()), "crosses_tall_building": hits}


def _segment_crosses_footprint(p: np.ndarray, q: np.ndarray, boxes: np.ndarray, samples: int = 200) -> bool:
    """Whether the horizontal segment p→q passes over a footprint (x0, x1, y0, y1) of ``boxes``."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    xy = p[None, :2] + t * (q[None, :2] - p[None, :2])
    inside = ((xy[:, None, 0] >= boxes[None, :, 0]) & (xy[:, None, 0] <= boxes[None, :, 1])
              & (xy[:, None, 1] >= boxes[None, :, 2]) & (xy[:, None, 1] <= boxes[None, :, 3]))
    return bool(inside.any())


def eval_histories(omega: Sequence[float] = DEFAULT_OMEGA) -> dict[str, list[pd.DataFrame]]:
    """The training curves the pretrained agents' records keep (``extra["eval_history"]``, written
    while training: every ``eval_every`` steps the greedy policy flew from the three starts), per
    algorithm, one DataFrame per seed with columns ``step, starts_reaching_goal, mean_return``.
    Agents of other ω and records without a history are left out."""
    want = tuple(float(w) for w in omega)
    out: dict[str, list[pd.DataFrame]] = {a: [] for a in ALGORITHMS}
    for r in list_pretrained(CHAPTER):
        cfg = r.env_params.get("config", {})
        if tuple(float(cfg.get(k, -1)) for k in ("omega1", "omega2")) != want:
            continue
        hist = r.extra.get("eval_history") or []
        if hist:
            df = pd.DataFrame(hist, columns=["step", "starts_reaching_goal", "mean_return"])
            df.attrs["seed"] = r.seed
            out[_check_algorithm(r.algorithm)].append(df)
    return out


def goal_rates(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Per start and algorithm: how many seeds' greedy flights reached the goal, with the Wilson 95 %
    interval of that rate (``navlab.claims.fmt_rate``) — with 3 seeds, 3/3 still allows a true rate
    near 44 %. ``per_seed`` is ``result.tables["metrics_per_seed"]`` (a boolean ``reached_goal``)."""
    rows = []
    for (start, algo), g in per_seed.groupby(["start", "algorithm"], sort=False):
        k, n = int(g["reached_goal"].astype(bool).sum()), int(len(g))
        lo, hi = C.wilson_interval(k, n)
        rows.append({"start": start, "algorithm": algo, "reached": k, "flights": n,
                     "rate (Wilson 95 %)": C.fmt_rate(k, n), "low": lo, "high": hi})
    return pd.DataFrame(rows)
