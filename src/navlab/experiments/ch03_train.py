"""Chapter 03's configuration, env, agents and training (re-exported by :mod:`navlab.experiments.ch03`).

:data:`CONFIG` holds one :class:`Ch03Config` per budget. The CLI entry points (:func:`train`, and
``run`` in :mod:`navlab.experiments.ch03`) resolve it once and pass the config down; the functions
below take that object. Only the public entry points that notebook 03 and the widget call with a
budget name (:func:`reward_variant_flights`, ``retrain_and_fly``) also accept one, through
:func:`as_config`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from navlab.agents.sb3.callbacks import BestCheckpointCallback, TqdmCallback
from navlab.budget import PerBudget, agent_set, agent_set_tag
from navlab.envs.connectivity_city import START_POINTS, CityConfig, ConnectivityCity
from navlab.envs.radio import Scene
from navlab.pretrained import (agent_name, check_training_allowed, find_pretrained, list_pretrained, load_pretrained,
                               save_pretrained)

STUDY = "connectivity_thesis"
CHAPTER = "ch03"
ALGORITHMS = ("DQN", "A2C")
MODE = {"DQN": "discrete", "A2C": "continuous"}
START_LABELS = tuple(f"[{x:g}, {y:g}]" for x, y in START_POINTS)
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
    """The chapter's sizes at one budget (:data:`CONFIG` holds one per budget). Both algorithms get
    ``steps`` env steps at every budget (a fair comparison).

    steps: training timesteps for DQN and for A2C (the thesis gives none; full = 300 000).
    dqn, a2c: hyperparameters. At full they are Tables 5.3 / 5.2 exactly, and SB3's defaults for
    what the tables leave out (A2C: one env, ``n_steps = 5``, ``log_std_init = 0``). At quick and
    smoke (the deviations, listed in ``docs/ch03.md``): DQN's learning rate is 5e-4 instead of 1e-4,
    learning starts after 1 000 steps instead of 5 000, the target net is copied every 1 000 steps
    instead of 10 000 and the replay holds 50 000 steps (with Table 5.3 as printed, a run of this
    length would copy its target net a handful of times); A2C keeps Table 5.2 but runs 8 parallel
    envs per update (``n_steps = 5`` each) and starts from a policy standard deviation of e^−1 ≈ 0.37
    (``log_std_init = −1``), so that a short run sees enough varied rollouts.
    seeds: the default seeds.
    eval_every: every so many steps the greedy policy flies from the :data:`VALIDATION_STARTS` and
    the best checkpoint so far is kept (most validation starts reaching the goal, then highest
    mean return), SB3's ``EvalCallback`` idea; training returns that checkpoint.
    train_start_jitter_m: training starts are Table 5.1's, their x drawn from ±this many metres
    (``CityConfig.start_jitter_m``), so that the validation starts are inside the training
    distribution while never being the evaluation starts themselves.
    budget: the budget whose set of pretrained agents (:func:`navlab.budget.agent_set`) this config
    reads and writes; ``"custom"`` for one built by hand. A label: left out of comparisons and of
    what agent records store (they store the hyperparameters and the jitter, not this).
    """

    steps: int
    dqn: DQNHyper
    a2c: A2CHyper
    seeds: tuple[int, ...]
    eval_every: int
    train_start_jitter_m: float = 20.0
    budget: str = field(default="custom", compare=False)

    @property
    def dqn_steps(self) -> int:
        """DQN's training steps: the same as A2C's (``steps``)."""
        return self.steps

    @property
    def a2c_steps(self) -> int:
        """A2C's training steps: the same as DQN's (``steps``)."""
        return self.steps


CONFIG: PerBudget[Ch03Config] = PerBudget(
    smoke=Ch03Config(steps=400, dqn=DQNHyper(5e-4, 0.9, 5_000, 32, 100, 0.2, 100),
                     a2c=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
                     seeds=(0,), eval_every=200, budget="smoke"),
    quick=Ch03Config(steps=100_000, dqn=DQNHyper(5e-4, 0.9, 50_000, 32, 1_000, 0.2, 1_000),
                     a2c=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
                     seeds=(0, 1, 2), eval_every=2_000, budget="quick"),
    full=Ch03Config(steps=300_000, dqn=DQNHyper(1e-4, 0.9, 1_000_000, 32, 5_000, 0.2, 10_000),
                    a2c=A2CHyper(7e-4, 0.9, 1e-4, n_envs=1, log_std_init=0.0),
                    seeds=(0, 1, 2), eval_every=10_000, budget="full"),
)


def as_config(cfg: Ch03Config | str | None) -> Ch03Config:
    """``cfg`` itself if it is a :class:`Ch03Config`, else ``CONFIG(cfg)`` (a budget name, or ``None``
    for ``$NAVLAB_BUDGET``): for the public entry points notebook 03 and the widget call with a budget name."""
    return cfg if isinstance(cfg, Ch03Config) else CONFIG(cfg)


def default_seeds(budget: str | None = None) -> list[int]:
    """The default seeds at ``budget``: ``CONFIG(budget).seeds`` as a list."""
    return list(CONFIG(budget).seeds)


#: Where the best checkpoint is chosen: inside the training starts' jitter, never an evaluation start.
VALIDATION_STARTS: tuple[tuple[float, float], ...] = ((10.0, 0.0), (85.0, 0.0), (185.0, 0.0))


# --------------------------------------------------------------------------- env and agents
def make_env(algorithm: str, start: int | str | Sequence[float] = "random", omega: Sequence[float] = DEFAULT_OMEGA,
             scene: Scene | None = None, render_mode: str | None = None,
             config: CityConfig | None = None) -> ConnectivityCity:
    """The env an ``algorithm`` ("DQN" or "A2C") flies in (the reproduction's :class:`CityConfig`
    unless ``config`` is given)."""
    algorithm = _check_algorithm(algorithm)
    return ConnectivityCity(MODE[algorithm], start=start, omega=omega, scene=scene, render_mode=render_mode,
                            config=config)


def training_config(cfg: Ch03Config, omega: Sequence[float] = DEFAULT_OMEGA) -> CityConfig:
    """The env configuration agents train in: the task's, with the start jitter of ``cfg``."""
    return CityConfig(omega1=float(omega[0]), omega2=float(omega[1]), start_jitter_m=cfg.train_start_jitter_m)


def _check_algorithm(algorithm: str) -> str:
    name = str(algorithm).upper()
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; valid: {', '.join(ALGORITHMS)}")
    return name


def build_model(algorithm: str, env: Any, cfg: Ch03Config, seed: int, env_fn: Callable[[], Any] | None = None):
    """An untrained SB3 model with the hyperparameters of ``cfg`` (``cfg.dqn`` or ``cfg.a2c``).

    ``env`` is a :class:`ConnectivityCity` (or any Gymnasium env when ``env_fn`` is given); A2C with
    ``n_envs > 1`` runs ``n_envs`` copies made by ``env_fn`` (default: copies of ``env``'s city)."""
    import stable_baselines3 as sb3

    algorithm = _check_algorithm(algorithm)
    if algorithm == "DQN":
        h = cfg.dqn
        return sb3.DQN("MlpPolicy", env, learning_rate=h.learning_rate, gamma=h.gamma,
                       buffer_size=h.buffer_size, batch_size=h.batch_size,
                       learning_starts=h.learning_starts, exploration_fraction=h.exploration_fraction,
                       target_update_interval=h.target_update_interval,
                       policy_kwargs={"net_arch": list(h.net_arch)}, seed=seed, device="cpu", verbose=0)
    h = cfg.a2c
    if h.n_envs > 1:
        from stable_baselines3.common.env_util import make_vec_env

        if env_fn is None:
            if not isinstance(env, ConnectivityCity):
                raise ValueError("A2C with n_envs > 1 on another env than ConnectivityCity needs env_fn")
            omega, scene, city = (env.config.omega1, env.config.omega2), env.scene, env.config
            env_fn = lambda: make_env("A2C", "random", omega, scene, config=city)  # noqa: E731
        env = make_vec_env(env_fn, n_envs=h.n_envs, seed=seed)
    return sb3.A2C("MlpPolicy", env, learning_rate=h.learning_rate, gamma=h.gamma, ent_coef=h.ent_coef,
                   n_steps=h.n_steps, gae_lambda=h.gae_lambda,
                   policy_kwargs={"net_arch": list(h.net_arch), "log_std_init": h.log_std_init}, seed=seed,
                   device="cpu", verbose=0)


def train_agent(algorithm: str, cfg: Ch03Config, seed: int, omega: Sequence[float] = DEFAULT_OMEGA,
                scene: Scene | None = None, timesteps: int | None = None, progress: bool = False):
    """Train one agent; returns ``(model, env_params, seconds)``. ``env_params`` are the task's (the
    evaluation env's); the training env differs only by ``cfg.train_start_jitter_m``. ``cfg.steps`` env
    steps unless ``timesteps`` is given."""
    import torch

    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    algorithm = _check_algorithm(algorithm)
    env = make_env(algorithm, "random", omega, scene, config=training_config(cfg, omega))
    seed_everything(seed, env)
    model = build_model(algorithm, env, cfg, seed)
    steps = int(timesteps if timesteps is not None else cfg.steps)
    t0 = time.perf_counter()

    def validation_score(m: Any) -> tuple[float, float]:
        # validation starts reaching the goal, then mean return: never the evaluation starts
        flights = [fly(m, algorithm, s, omega, scene) for s in VALIDATION_STARTS]
        return sum(f["reached_goal"] for f in flights), float(np.mean([f["return"] for f in flights]))

    best = BestCheckpointCallback(validation_score, cfg.eval_every)
    model.learn(steps, callback=[TqdmCallback(steps, f"{algorithm} seed {seed}", progress), best])
    model.navlab_eval_history = best.history
    return model, make_env(algorithm, "random", omega, scene).params(), time.perf_counter() - t0


def reward_variant_flights(algorithm: str, budget: Ch03Config | str = "quick", seed: int = 0,
                           omega: Sequence[float] = DEFAULT_OMEGA, progress: bool = False, **config: Any) -> list[dict]:
    """Train one agent in a variant of the env (``config``: :class:`CityConfig` fields, e.g.
    ``sinr_reward="literal"``), keep its *final* weights (no checkpoint selection, which would favour a
    checkpoint that reaches the goal), and fly it greedily from the three starts in that variant.

    Returns one dict per start: ``start``, ``reached_goal``, ``steps``, ``truncated``, ``end`` (m),
    ``end_to_goal_m``, ``flown_m``, ``return``. At quick this is the evidence in ``docs/ch03.md`` that with
    Eq. 6 as printed both agents circle next to the goal until the step limit (a few CPU-minutes).
    ``budget``: a :class:`Ch03Config`, or a budget name (notebook 03 calls it with one; see :func:`as_config`)."""
    import torch

    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    algorithm = _check_algorithm(algorithm)
    cfg = as_config(budget)
    train_cfg = CityConfig(omega1=float(omega[0]), omega2=float(omega[1]),
                           start_jitter_m=cfg.train_start_jitter_m, **config)
    env = make_env(algorithm, "random", omega, config=train_cfg)
    seed_everything(seed, env)
    model = build_model(algorithm, env, cfg, seed)
    steps = int(cfg.steps)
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


def training_jobs(cfg: Ch03Config, seeds: Sequence[int]) -> list[tuple[str, int, tuple[float, float]]]:
    """``(algorithm, seed, ω)`` of the agents :func:`train` produces: DQN and A2C at the default ω for
    every seed; at smoke and quick also the other :data:`OMEGA_SETTINGS` for the first seed (the
    widget flies quick agents, so the full set does not repeat them)."""
    if not len(seeds):
        raise ValueError("training_jobs needs at least one seed")
    jobs = [(a, int(s), DEFAULT_OMEGA) for s in seeds for a in ALGORITHMS]
    if agent_set(cfg.budget) == "quick":
        jobs += [(a, int(seeds[0]), w) for w in OMEGA_SETTINGS if w != DEFAULT_OMEGA for a in ALGORITHMS]
    return jobs


def train(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
          command: str = "navlab train ch03", ship: bool = False, force: bool = False) -> list[Path]:
    """``navlab train ch03``: for each seed, a DQN and an A2C agent at the default ω; at smoke and
    quick, for the first seed also at the other :data:`OMEGA_SETTINGS` (for the widget, which flies
    the quick agents). Full agents are named apart (:func:`pretrained_name`). Returns the written
    ``.zip`` paths (``results/pretrained/ch03``, or ``data/pretrained/ch03`` with ``ship``)."""
    cfg = CONFIG(budget)
    budget = cfg.budget
    seeds = list(seeds) if seeds is not None else list(cfg.seeds)
    written = []
    for algorithm, seed, omega in training_jobs(cfg, seeds):
        model, params, secs = train_agent(algorithm, cfg, seed, omega, progress=progress)
        evals = [fly(model, algorithm, s, omega) for s in range(len(START_POINTS))]
        extra = {"train_seconds": round(secs, 1), "timesteps": int(model.num_timesteps),
                 "train_start_jitter_m": cfg.train_start_jitter_m,
                 "validation_starts": [list(p) for p in VALIDATION_STARTS],
                 "eval_history": model.__dict__.pop("navlab_eval_history", []),
                 "hyperparameters": asdict(cfg.dqn if algorithm == "DQN" else cfg.a2c),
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


def get_agents(cfg: Ch03Config, seeds: Sequence[int], omega: Sequence[float] = DEFAULT_OMEGA,
               progress: bool = False, use_pretrained: bool = True) -> dict[tuple[str, int], Any]:
    """``{(algorithm, seed): model}``: the pretrained agent of the set of ``cfg.budget``
    (:func:`navlab.budget.agent_set`: smoke and quick read the quick agents, full the full ones)
    where one exists, trained otherwise (``use_pretrained=False``: always trained)."""
    budget = cfg.budget
    agents = {}
    for seed in seeds:
        for algorithm in ALGORITHMS:
            model = None
            if use_pretrained and find_pretrained(CHAPTER, pretrained_name(algorithm, seed, omega, budget)) is not None:
                model = load_agent(algorithm, seed, omega, budget)
            if model is None:
                check_training_allowed(CHAPTER, pretrained_name(algorithm, seed, omega, budget), budget)
                model, _, _ = train_agent(algorithm, cfg, seed, omega, progress=progress)
            agents[(algorithm, seed)] = model
    return agents


