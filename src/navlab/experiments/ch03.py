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
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from navlab.budget import PerBudget, agent_set, agent_set_tag, resolve_budget
from navlab.envs.connectivity_city import START_POINTS, CityConfig, ConnectivityCity, default_scene
from navlab.envs.radio import Scene, heatmap
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.papers import side_by_side, table
from navlab import claims as C
from navlab.agents.sb3.callbacks import BestCheckpointCallback, TqdmCallback
from navlab.pretrained import agent_name, find_pretrained, list_pretrained, load_pretrained, save_pretrained

STUDY = "connectivity_thesis"
CHAPTER = "ch03"
ALGORITHMS = ("DQN", "A2C")
MODE = {"DQN": "discrete", "A2C": "continuous"}
START_LABELS = tuple(f"[{x:g}, {y:g}]" for x, y in START_POINTS)
PAPER_TABLES = {0: "table5_4", 1: "table5_5", 2: "table5_6"}
METRICS = ("avg_sinr_db", "best_sinr_db", "worst_sinr_db", "flight_distance_m")
# the (ω1, ω2) settings shipped for the widget: distance only, balanced (default), signal first. The thesis
# gives no ω values. Signal first is ω2 = 0.7, not 0.8 (release 1): without an exit penalty (the thesis has
# none), A2C at ω = (0.2, 0.8) learned to leave the area in its first step (docs/ch03.md).
OMEGA_SETTINGS: tuple[tuple[float, float], ...] = ((1.0, 0.0), (0.5, 0.5), (0.3, 0.7))
DEFAULT_OMEGA = (0.5, 0.5)


@dataclass(frozen=True)
class DQNHyper:
    """SB3 ``DQN`` arguments (Table 5.3 at full)."""

    learning_rate: float
    gamma: float
    buffer_size: int
    batch_size: int
    learning_starts: int
    exploration_fraction: float
    target_update_interval: int
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class A2CHyper:
    """SB3 ``A2C`` arguments (Table 5.2 at full). The thesis is silent on the rest: ``n_steps`` and
    ``gae_lambda`` are SB3's defaults; ``n_envs`` parallel copies of the env feed each update."""

    learning_rate: float
    gamma: float
    ent_coef: float
    n_steps: int = 5
    gae_lambda: float = 1.0
    n_envs: int = 1
    log_std_init: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class Ch03Config:
    """Sizes per budget. Both algorithms get ``steps`` env steps at every budget (a fair comparison).

    steps: training timesteps for DQN and for A2C (the thesis gives none; full = 300 000).
    dqn, a2c: hyperparameters. At full they are Tables 5.3 / 5.2 exactly, and SB3's defaults for
    what the tables leave out (A2C: one env, ``n_steps = 5``, ``log_std_init = 0``). At quick and
    smoke (the deviations, listed in ``docs/ch03.md``): DQN's learning rate is 5e-4 instead of 1e-4,
    learning starts after 1 000 steps instead of 5 000, the target net is copied every 1 000 steps
    instead of 10 000 and the replay holds 50 000 steps (with Table 5.3 as printed, a run of this
    length would copy its target net a handful of times); A2C keeps Table 5.2 but runs 8 parallel
    envs per update (``n_steps = 5`` each) and starts from a policy standard deviation of e^−1 ≈ 0.37
    (``log_std_init = −1``), so that a short run sees enough varied rollouts.
    seeds: default seeds per budget.
    eval_every: every so many steps the greedy policy flies from the :data:`VALIDATION_STARTS` and
    the best checkpoint so far is kept (most validation starts reaching the goal, then highest
    mean return), SB3's ``EvalCallback`` idea; training returns that checkpoint.
    train_start_jitter_m: training starts are Table 5.1's, their x drawn from ±this many metres
    (``CityConfig.start_jitter_m``), so that the validation starts are inside the training
    distribution while never being the evaluation starts themselves.
    """

    steps: PerBudget[int] = PerBudget(smoke=400, quick=100_000, full=300_000)
    dqn: PerBudget[DQNHyper] = PerBudget(
        smoke=DQNHyper(5e-4, 0.9, 5_000, 32, 100, 0.2, 100),
        quick=DQNHyper(5e-4, 0.9, 50_000, 32, 1_000, 0.2, 1_000),
        full=DQNHyper(1e-4, 0.9, 1_000_000, 32, 5_000, 0.2, 10_000),
    )
    a2c: PerBudget[A2CHyper] = PerBudget(
        smoke=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
        quick=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
        full=A2CHyper(7e-4, 0.9, 1e-4, n_envs=1, log_std_init=0.0),
    )
    seeds: PerBudget[tuple[int, ...]] = PerBudget(smoke=(0,), quick=(0, 1, 2), full=(0, 1, 2))
    eval_every: PerBudget[int] = PerBudget(smoke=200, quick=2_000, full=10_000)
    train_start_jitter_m: float = 20.0

    @property
    def dqn_steps(self) -> PerBudget[int]:
        """DQN's training steps: the same as A2C's (``steps``)."""
        return self.steps

    @property
    def a2c_steps(self) -> PerBudget[int]:
        """A2C's training steps: the same as DQN's (``steps``)."""
        return self.steps


#: Where the best checkpoint is chosen: inside the training starts' jitter, never an evaluation start.
VALIDATION_STARTS: tuple[tuple[float, float], ...] = ((10.0, 0.0), (85.0, 0.0), (185.0, 0.0))


CONFIG = Ch03Config()


# --------------------------------------------------------------------------- env and agents
def make_env(algorithm: str, start: int | str | Sequence[float] = "random", omega: Sequence[float] = DEFAULT_OMEGA,
             scene: Scene | None = None, render_mode: str | None = None,
             config: CityConfig | None = None) -> ConnectivityCity:
    """The env an ``algorithm`` ("DQN" or "A2C") flies in (the reproduction's :class:`CityConfig`
    unless ``config`` is given)."""
    algorithm = _check_algorithm(algorithm)
    return ConnectivityCity(MODE[algorithm], start=start, omega=omega, scene=scene, render_mode=render_mode,
                            config=config)


def training_config(omega: Sequence[float] = DEFAULT_OMEGA) -> CityConfig:
    """The env configuration agents train in: the task's, with the start jitter of :class:`Ch03Config`."""
    return CityConfig(omega1=float(omega[0]), omega2=float(omega[1]), start_jitter_m=CONFIG.train_start_jitter_m)


def _check_algorithm(algorithm: str) -> str:
    name = str(algorithm).upper()
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; valid: {', '.join(ALGORITHMS)}")
    return name


def build_model(algorithm: str, env: Any, budget: str, seed: int, env_fn: Callable[[], Any] | None = None):
    """An untrained SB3 model with the budget's hyperparameters.

    ``env`` is a :class:`ConnectivityCity` (or any Gymnasium env when ``env_fn`` is given); A2C with
    ``n_envs > 1`` runs ``n_envs`` copies made by ``env_fn`` (default: copies of ``env``'s city)."""
    import stable_baselines3 as sb3

    algorithm = _check_algorithm(algorithm)
    if algorithm == "DQN":
        h = CONFIG.dqn(budget)
        return sb3.DQN("MlpPolicy", env, learning_rate=h.learning_rate, gamma=h.gamma,
                       buffer_size=h.buffer_size, batch_size=h.batch_size,
                       learning_starts=h.learning_starts, exploration_fraction=h.exploration_fraction,
                       target_update_interval=h.target_update_interval,
                       policy_kwargs={"net_arch": list(h.net_arch)}, seed=seed, device="cpu", verbose=0)
    h = CONFIG.a2c(budget)
    if h.n_envs > 1:
        from stable_baselines3.common.env_util import make_vec_env

        if env_fn is None:
            if not isinstance(env, ConnectivityCity):
                raise ValueError("A2C with n_envs > 1 on another env than ConnectivityCity needs env_fn")
            omega, scene, cfg = (env.config.omega1, env.config.omega2), env.scene, env.config
            env_fn = lambda: make_env("A2C", "random", omega, scene, config=cfg)  # noqa: E731
        env = make_vec_env(env_fn, n_envs=h.n_envs, seed=seed)
    return sb3.A2C("MlpPolicy", env, learning_rate=h.learning_rate, gamma=h.gamma, ent_coef=h.ent_coef,
                   n_steps=h.n_steps, gae_lambda=h.gae_lambda,
                   policy_kwargs={"net_arch": list(h.net_arch), "log_std_init": h.log_std_init}, seed=seed,
                   device="cpu", verbose=0)


def train_agent(algorithm: str, budget: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA,
                scene: Scene | None = None, timesteps: int | None = None, progress: bool = False):
    """Train one agent; returns ``(model, env_params, seconds)``. ``env_params`` are the task's (the
    evaluation env's); the training env differs only by ``CONFIG.train_start_jitter_m``."""
    import torch

    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    algorithm = _check_algorithm(algorithm)
    budget = resolve_budget(budget)
    env = make_env(algorithm, "random", omega, scene, config=training_config(omega))
    seed_everything(seed, env)
    model = build_model(algorithm, env, budget, seed)
    steps = int(timesteps if timesteps is not None else CONFIG.steps(budget))
    t0 = time.perf_counter()

    def validation_score(m: Any) -> tuple[float, float]:
        # validation starts reaching the goal, then mean return: never the evaluation starts
        flights = [fly(m, algorithm, s, omega, scene) for s in VALIDATION_STARTS]
        return sum(f["reached_goal"] for f in flights), float(np.mean([f["return"] for f in flights]))

    best = BestCheckpointCallback(validation_score, CONFIG.eval_every(budget))
    model.learn(steps, callback=[TqdmCallback(steps, f"{algorithm} seed {seed}", progress), best])
    model.navlab_eval_history = best.history
    return model, make_env(algorithm, "random", omega, scene).params(), time.perf_counter() - t0


def reward_variant_flights(algorithm: str, budget: str = "quick", seed: int = 0,
                           omega: Sequence[float] = DEFAULT_OMEGA, progress: bool = False, **config: Any) -> list[dict]:
    """Train one agent in a variant of the env (``config``: :class:`CityConfig` fields, e.g.
    ``sinr_reward="literal"``), keep its *final* weights (no checkpoint selection, which would favour a
    checkpoint that reaches the goal), and fly it greedily from the three starts in that variant.

    Returns one dict per start: ``start``, ``reached_goal``, ``steps``, ``truncated``, ``end`` (m),
    ``end_to_goal_m``, ``flown_m``, ``return``. At quick this is the evidence in ``docs/ch03.md`` that with
    Eq. 6 as printed both agents circle next to the goal until the step limit (a few CPU-minutes)."""
    import torch

    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    algorithm = _check_algorithm(algorithm)
    budget = resolve_budget(budget)
    train_cfg = CityConfig(omega1=float(omega[0]), omega2=float(omega[1]),
                           start_jitter_m=CONFIG.train_start_jitter_m, **config)
    env = make_env(algorithm, "random", omega, config=train_cfg)
    seed_everything(seed, env)
    model = build_model(algorithm, env, budget, seed)
    steps = int(CONFIG.steps(budget))
    model.learn(steps, callback=TqdmCallback(steps, f"{algorithm} seed {seed} ({config})", progress))
    out = []
    for s in range(len(START_POINTS)):
        e = make_env(algorithm, s, omega, config=replace(train_cfg, start_jitter_m=0.0))
        obs, info = e.reset(seed=0)
        done, n, ret, trunc = False, 0, 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = e.step(action)
            n, ret, done = n + 1, ret + float(r), term or trunc
        end = info["position"]
        out.append({"start": START_LABELS[s], "reached_goal": bool(info["reached_goal"]), "steps": n,
                    "truncated": bool(trunc), "end": [round(float(v), 1) for v in end],
                    "end_to_goal_m": float(math.hypot(end[0] - 250.0, end[1] - 500.0)),
                    "flown_m": float(info["distance_flown"]), "return": ret})
    return out


# --------------------------------------------------------------------------- evaluation
def fly(model: Any, algorithm: str, start: int | Sequence[float], omega: Sequence[float] = DEFAULT_OMEGA,
        scene: Scene | None = None) -> dict:
    """One greedy flight from ``start`` (an index of Table 5.1's starts or a point in m); returns path
    (T, 2) m, sinr (T,) dB, distance (T,) m and the metrics of Tables 5.4–5.6 (SINR over every
    visited point, the start included)."""
    env = make_env(algorithm, start, omega, scene)
    obs, info = env.reset(seed=0)
    done = False
    ret = 0.0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(action)
        ret += r
        done = term or trunc
    sinr = np.asarray(env.sinr_trace)
    path = np.asarray(env.path)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    label = START_LABELS[env.current_start] if env.current_start is not None else f"[{path[0][0]:g}, {path[0][1]:g}]"
    return {
        "algorithm": _check_algorithm(algorithm),
        "start": int(env.current_start) if env.current_start is not None else -1, "start_label": label,
        "path": path, "sinr": sinr, "distance": dist, "return": ret,
        "reached_goal": bool(info["reached_goal"]), "collisions": int(info["collisions"]),
        "avg_sinr_db": float(sinr.mean()), "best_sinr_db": float(sinr.max()),
        "worst_sinr_db": float(sinr.min()), "flight_distance_m": float(info["distance_flown"]),
        "steps": int(len(path) - 1 + info["collisions"]),
    }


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


# --------------------------------------------------------------------------- pretrained agents
def pretrained_name(algorithm: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA, budget: str = "quick") -> str:
    """``dqn_w050-050_seed0``; an agent of the full set (:func:`navlab.budget.agent_set`)
    ``dqn_w050-050_full_seed0``, so that shipping the full agents keeps the quick ones."""
    w1, w2 = (int(round(100 * w)) for w in omega)
    return agent_name(_check_algorithm(algorithm).lower(), f"w{w1:03d}-{w2:03d}", agent_set_tag(budget), f"seed{seed}")


def current_env_params(algorithm: str, omega: Sequence[float] = DEFAULT_OMEGA,
                       scene: Scene | None = None) -> dict:
    """The env parameters the current code builds for ``algorithm`` (what records are checked against)."""
    return make_env(algorithm, "random", omega, scene).params()


def load_agent(algorithm: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA, budget: str = "quick"):
    """Load an agent of the set of ``budget`` (user-trained first, else shipped); raises ``FileNotFoundError`` if absent and
    :class:`~navlab.pretrained.PretrainedMismatchError` (listing each difference) if it was trained
    on other env parameters than the current code uses."""
    return load_pretrained(CHAPTER, pretrained_name(algorithm, seed, omega, budget),
                           current_env_params(algorithm, omega))


def available_agents() -> pd.DataFrame:
    """The agents the chapter uses (user-trained first, else shipped) and their records."""
    return pd.DataFrame([{"name": r.name, "algorithm": r.algorithm, "seed": r.seed, "budget": r.budget,
                          "source": r.source,
                          "omega": tuple(r.env_params["config"][k] for k in ("omega1", "omega2")),
                          "train_s": r.extra.get("train_seconds"), "command": r.command}
                         for r in list_pretrained(CHAPTER)])


def training_jobs(budget: str, seeds: Sequence[int]) -> list[tuple[str, int, tuple[float, float]]]:
    """``(algorithm, seed, ω)`` of the agents :func:`train` produces: DQN and A2C at the default ω for
    every seed; at smoke and quick also the other :data:`OMEGA_SETTINGS` for the first seed (the
    widget flies quick agents, so the full set does not repeat them)."""
    if not len(seeds):
        raise ValueError("training_jobs needs at least one seed")
    jobs = [(a, int(s), DEFAULT_OMEGA) for s in seeds for a in ALGORITHMS]
    if agent_set(budget) == "quick":
        jobs += [(a, int(seeds[0]), w) for w in OMEGA_SETTINGS if w != DEFAULT_OMEGA for a in ALGORITHMS]
    return jobs


def train(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
          command: str = "navlab train ch03", ship: bool = False, force: bool = False) -> list[Path]:
    """``navlab train ch03``: for each seed, a DQN and an A2C agent at the default ω; at smoke and
    quick, for the first seed also at the other :data:`OMEGA_SETTINGS` (for the widget, which flies
    the quick agents). Full agents are named apart (:func:`pretrained_name`). Returns the written
    ``.zip`` paths (``results/pretrained/ch03``, or ``data/pretrained/ch03`` with ``ship``)."""
    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else list(CONFIG.seeds(budget))
    written = []
    for algorithm, seed, omega in training_jobs(budget, seeds):
        model, params, secs = train_agent(algorithm, budget, seed, omega, progress=progress)
        evals = [fly(model, algorithm, s, omega) for s in range(len(START_POINTS))]
        extra = {"train_seconds": round(secs, 1), "timesteps": int(model.num_timesteps),
                 "train_start_jitter_m": CONFIG.train_start_jitter_m,
                 "validation_starts": [list(p) for p in VALIDATION_STARTS],
                 "eval_history": model.__dict__.pop("navlab_eval_history", []),
                 "hyperparameters": asdict((CONFIG.dqn if algorithm == "DQN" else CONFIG.a2c)(budget)),
                 "reached_goal": [e["reached_goal"] for e in evals],
                 "avg_sinr_db": [round(e["avg_sinr_db"], 2) for e in evals],
                 "quality_floor": QUALITY_FLOOR}
        written.append(save_pretrained(model, CHAPTER, pretrained_name(algorithm, seed, omega, budget), command=command,
                                       seed=seed, budget=budget, env_params=params, extra=extra,
                                       ship=ship, force=force))
    return written


# every shipped agent must fly to the goal from all 3 starts (checked by a test)
QUALITY_FLOOR = {"metric": "starts_reaching_goal", "min": 3, "episodes": len(START_POINTS)}


def starts_reaching_goal(record: Any, episodes: int = len(START_POINTS)) -> float:
    """How many of the three starts a pretrained agent's greedy flight reaches the goal from."""
    omega = (record.env_params["config"]["omega1"], record.env_params["config"]["omega2"])
    model = load_agent(record.algorithm, record.seed, omega, record.budget)
    return float(sum(fly(model, record.algorithm, s, omega)["reached_goal"] for s in range(episodes)))


def get_agents(budget: str, seeds: Sequence[int], omega: Sequence[float] = DEFAULT_OMEGA,
               progress: bool = False, use_pretrained: bool = True) -> dict[tuple[str, int], Any]:
    """``{(algorithm, seed): model}``: the pretrained agent of the budget's set
    (:func:`navlab.budget.agent_set`: smoke and quick read the quick agents, full the full ones)
    where one exists, trained otherwise (``use_pretrained=False``: always trained)."""
    budget = resolve_budget(budget)
    agents = {}
    for seed in seeds:
        for algorithm in ALGORITHMS:
            model = None
            if use_pretrained and find_pretrained(CHAPTER, pretrained_name(algorithm, seed, omega, budget)) is not None:
                model = load_agent(algorithm, seed, omega, budget)
            if model is None:
                model, _, _ = train_agent(algorithm, budget, seed, omega, progress=progress)
            agents[(algorithm, seed)] = model
    return agents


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


def retrain_and_fly(omega2: float, start: int, scene: Scene, budget: str = "smoke", seed: int = 0,
                    timesteps: int | None = None, progress: bool = False) -> list[dict]:
    """Train DQN and A2C on ``scene`` at ``budget``'s size (or ``timesteps``) and fly them from ``start``.
    ω2 may be any value in [0, 1) here (ω1 = 1 − ω2)."""
    if not 0.0 <= float(omega2) < 1.0:
        raise ValueError(f"omega2 must be in [0, 1) so that ω1 = 1 − ω2 > 0, got {omega2!r}")
    omega = (1.0 - float(omega2), float(omega2))
    runs = []
    for algorithm in ALGORITHMS:
        model, _, _ = train_agent(algorithm, budget, seed, omega, scene=scene, timesteps=timesteps,
                                       progress=progress)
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

    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else list(CONFIG.seeds(budget))
    scene = default_scene()
    heat = heatmap(scene, 2.0)
    agents = get_agents(budget, seeds, progress=progress)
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
    default_seeds=lambda budget: list(CONFIG.seeds(budget)),
    train=train,
)


# --------------------------------------------------------------------------- the algorithms on a fixed batch
# (Section 3a of the notebook, Exercises 4 and 5: the student's TD loss / A2C losses against SB3's own)
@dataclass
class DQNBatch:
    """One replay batch of the chapter's DQN and SB3's loss on it.

    Arrays (B transitions): ``observations`` (B, 20), ``actions`` (B,) int in 0..7, ``rewards`` (B,),
    ``next_observations`` (B, 20), ``dones`` (B,) 1.0 where the episode *terminated* (a time-limit
    truncation is 0: the episode did not end, it was cut), ``q_online`` (B, 8) the online net's
    Q(s, ·), ``q_next_online`` (B, 8) the online net's Q(s', ·), ``q_next_target`` (B, 8) the
    target net's Q(s', ·); ``gamma``; ``sb3_loss`` the Huber loss SB3's ``DQN.train`` computed on
    exactly this batch (logged ``train/loss``, before its gradient step)."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_observations: np.ndarray
    dones: np.ndarray
    q_online: np.ndarray
    q_next_online: np.ndarray
    q_next_target: np.ndarray
    gamma: float
    sb3_loss: float


def dqn_fixed_batch(seed: int = 0, steps: int = 250, batch_size: int = 64) -> DQNBatch:
    """Train the chapter's DQN (smoke hyperparameters) for ``steps`` steps, so that the online net
    has moved away from its last target copy, draw ``batch_size`` transitions from its replay
    buffer (seeded; every terminal transition in the buffer first, up to a quarter of the batch),
    and let SB3's own ``DQN.train`` compute its loss on that batch. Seconds on a CPU."""
    import torch
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    torch.set_num_threads(1)
    env = make_env("DQN", "random")
    model = build_model("DQN", env, "smoke", seed)
    model.learn(int(steps), progress_bar=False)
    buf = model.replay_buffer
    n = buf.buffer_size if buf.full else buf.pos
    dones_all = (buf.dones[:n, 0] * (1 - buf.timeouts[:n, 0])).astype(np.float32)
    rng = np.random.default_rng(seed)
    term = np.flatnonzero(dones_all > 0)
    first = rng.permutation(term)[: batch_size // 4]
    rest = rng.choice(np.setdiff1d(np.arange(n), first), size=batch_size - len(first), replace=False)
    inds = np.concatenate([first, rest])
    inds = inds[rng.permutation(len(inds))]
    obs = buf.observations[inds, 0].astype(np.float32)
    nxt = buf.next_observations[inds, 0].astype(np.float32)
    acts = buf.actions[inds, 0].reshape(-1).astype(np.int64)
    rews = buf.rewards[inds, 0].astype(np.float32)
    dones = dones_all[inds]
    with torch.no_grad():
        t = lambda a: torch.as_tensor(a)  # noqa: E731
        q_online = model.q_net(t(obs)).numpy()
        q_next_online = model.q_net(t(nxt)).numpy()
        q_next_target = model.q_net_target(t(nxt)).numpy()
    if np.allclose(q_next_online, q_next_target):
        raise RuntimeError("the target net equals the online net; choose steps not a multiple of the target interval")
    samples = ReplayBufferSamples(t(obs), t(acts.reshape(-1, 1)), t(nxt), t(dones.reshape(-1, 1)), t(rews.reshape(-1, 1)))
    model.replay_buffer.sample = lambda *a, **k: samples  # SB3's train() on exactly this batch
    model.train(gradient_steps=1, batch_size=batch_size)
    sb3_loss = float(model.logger.name_to_value["train/loss"])
    return DQNBatch(obs, acts, rews, nxt, dones, q_online, q_next_online, q_next_target, float(model.gamma), sb3_loss)


@dataclass
class A2CBatch:
    """One rollout of the chapter's A2C (8 envs × ``n_steps``) and SB3's losses on it.

    Arrays are (n_steps, n_envs): ``rewards``, ``values`` V(s_t) of the critic, ``episode_starts``
    (1.0 where s_t is the first state of an episode), ``log_prob`` log π(a_t|s_t) and ``entropy``
    of the current policy; ``last_values`` (n_envs,) V of the state after the rollout and
    ``last_dones`` (n_envs,) whether the last step ended its episode; ``gamma``, ``gae_lambda``
    (1.0 for A2C: plain n-step returns), ``ent_coef``, ``vf_coef``; SB3's ``advantages`` and
    ``returns`` from ``RolloutBuffer.compute_returns_and_advantage`` and the losses its
    ``A2C.train`` logged on this rollout: ``sb3_losses`` = {policy_loss, value_loss, entropy_loss}."""

    rewards: np.ndarray
    values: np.ndarray
    episode_starts: np.ndarray
    last_values: np.ndarray
    last_dones: np.ndarray
    log_prob: np.ndarray
    entropy: np.ndarray
    gamma: float
    gae_lambda: float
    ent_coef: float
    vf_coef: float
    advantages: np.ndarray
    returns: np.ndarray
    sb3_losses: dict


def a2c_fixed_rollout(seed: int = 0, warmup_steps: int = 400, n_steps: int = 16) -> A2CBatch:
    """Collect one rollout of the chapter's A2C (Table 5.2 hyperparameters, ``n_steps`` per env
    instead of 5 so that episodes end inside it) after ``warmup_steps`` steps of training, then let
    SB3 compute the advantages and its ``A2C.train`` the three losses on that rollout."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    h = CONFIG.a2c("smoke")
    venv = make_vec_env(lambda: make_env("A2C", "random"), n_envs=h.n_envs, seed=seed)
    model = sb3.A2C("MlpPolicy", venv, learning_rate=h.learning_rate, gamma=h.gamma, ent_coef=h.ent_coef,
                    n_steps=n_steps, gae_lambda=h.gae_lambda,
                    policy_kwargs={"net_arch": list(h.net_arch), "log_std_init": h.log_std_init}, seed=seed,
                    device="cpu", verbose=0)
    if warmup_steps:
        model.learn(int(warmup_steps), progress_bar=False)
    seen = {}
    buf = model.rollout_buffer
    original = buf.compute_returns_and_advantage

    def spy(last_values, dones):
        seen["last_values"], seen["dones"] = last_values.clone().cpu().numpy().flatten(), np.asarray(dones, float)
        return original(last_values=last_values, dones=dones)

    buf.compute_returns_and_advantage = spy
    _, callback = model._setup_learn(n_steps * h.n_envs, callback=None, reset_num_timesteps=False)
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, buf, n_rollout_steps=n_steps)
    obs = torch.as_tensor(buf.observations.reshape(-1, buf.observations.shape[-1]))
    acts = torch.as_tensor(buf.actions.reshape(-1, buf.actions.shape[-1]))
    with torch.no_grad():
        _, log_prob, entropy = model.policy.evaluate_actions(obs, acts)
    shape = buf.rewards.shape
    batch = A2CBatch(buf.rewards.copy(), buf.values.copy(), buf.episode_starts.copy(), seen["last_values"],
                     seen["dones"], log_prob.numpy().reshape(shape), entropy.numpy().reshape(shape),
                     float(model.gamma), float(model.gae_lambda), float(model.ent_coef), float(model.vf_coef),
                     buf.advantages.copy(), buf.returns.copy(), {})
    model.train()
    batch.sb3_losses = {k: float(model.logger.name_to_value[f"train/{k}"])
                        for k in ("policy_loss", "value_loss", "entropy_loss")}
    return batch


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
