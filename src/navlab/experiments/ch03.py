"""Chapter 03: DQN (8 fixed headings) vs A2C (continuous headings) for connectivity-aware UAV
trajectories, after the connectivity thesis (``shared/papers/004``, Chapters 3–5).

``run`` evaluates, for each start of Table 5.1 and each algorithm, one greedy flight per seed and
reports what Tables 5.4–5.6 report (average, best and worst SINR along the flight, flight distance)
beside the thesis's numbers, with the trajectories over the SINR heat map (Figs. 5.2/5.4/5.6) and
the SINR along the flight (Figs. 5.3/5.5/5.7).

Agents are Stable-Baselines3 ``DQN`` (``discrete`` mode) and ``A2C`` (``continuous`` mode). At
the ``full`` budget they use the hyperparameters of Tables 5.2 and 5.3 exactly (checked by a test
against the transcribed tables); ``quick`` and ``smoke`` shrink what the budget must shrink (steps,
and for DQN the warm-up, target interval and replay size that only make sense at scale) and say so
in :class:`Ch03Config`. One policy per algorithm is trained with the start drawn at each reset
from the three starts (the state holds the UAV position, so one policy serves all three), then
evaluated greedily from each start.

At ``smoke`` and ``quick``, ``run`` uses the pretrained agents in ``data/pretrained/ch03``
(``navlab train ch03 --budget quick --seed 0-2``) and trains only seeds that have none.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from navlab.budget import PerBudget, resolve_budget
from navlab.envs.connectivity_city import START_POINTS, CityConfig, ConnectivityCity, default_scene
from navlab.envs.radio import Scene, heatmap
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.papers import side_by_side, table
from navlab.pretrained import (PretrainedMismatchError, list_pretrained, load_pretrained,
                               pretrained_dir, save_pretrained)

STUDY = "connectivity_thesis"
CHAPTER = "ch03"
ALGORITHMS = ("DQN", "A2C")
MODE = {"DQN": "discrete", "A2C": "continuous"}
START_LABELS = tuple(f"[{x:g}, {y:g}]" for x, y in START_POINTS)
PAPER_TABLES = {0: "table5_4", 1: "table5_5", 2: "table5_6"}
METRICS = ("avg_sinr_db", "best_sinr_db", "worst_sinr_db", "flight_distance_m")
# the (ω1, ω2) settings shipped for the widget: distance only, balanced (default), signal first
OMEGA_SETTINGS: tuple[tuple[float, float], ...] = ((1.0, 0.0), (0.5, 0.5), (0.2, 0.8))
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
    """Sizes per budget.

    dqn_steps, a2c_steps: training timesteps (the thesis does not give them; full = 300 000).
    dqn, a2c: hyperparameters. At full they are Tables 5.3 / 5.2. At quick and smoke, DQN's
    learning rate is 5e-4 instead of 1e-4, learning starts after 1 000 steps instead of 5 000, the
    target net is copied every 1 000 steps instead of 10 000 and the replay holds 50 000 steps:
    with Table 5.3 as printed, a 40 000-step run would copy its target net four times and learn
    nothing. A2C keeps Table 5.2 at every budget; what the thesis does not fix is our choice at
    every budget: 8 parallel envs per update (SB3's ``n_steps = 5`` each) and an initial policy
    standard deviation of e^−1 ≈ 0.37 (``log_std_init = −1``; with SB3's default of 1 the sampled
    headings are close to uniform and a 40 000-step run often never learns to pass the buildings).
    seeds: default seeds per budget.
    eval_every: every so many steps the greedy policy flies from the three starts and the best
    checkpoint so far is kept (most starts reaching the goal, then highest mean return), SB3's
    ``EvalCallback`` idea; training returns that checkpoint.
    """

    dqn_steps: PerBudget[int] = PerBudget(smoke=400, quick=25_000, full=300_000)
    a2c_steps: PerBudget[int] = PerBudget(smoke=400, quick=150_000, full=300_000)
    dqn: PerBudget[DQNHyper] = PerBudget(
        smoke=DQNHyper(5e-4, 0.9, 5_000, 32, 100, 0.2, 100),
        quick=DQNHyper(5e-4, 0.9, 50_000, 32, 1_000, 0.2, 1_000),
        full=DQNHyper(1e-4, 0.9, 1_000_000, 32, 5_000, 0.2, 10_000),
    )
    a2c: PerBudget[A2CHyper] = PerBudget(
        smoke=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
        quick=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
        full=A2CHyper(7e-4, 0.9, 1e-4, n_envs=8, log_std_init=-1.0),
    )
    seeds: PerBudget[tuple[int, ...]] = PerBudget(smoke=(0,), quick=(0, 1, 2), full=(0, 1, 2, 3, 4))
    eval_every: PerBudget[int] = PerBudget(smoke=200, quick=2_000, full=10_000)


CONFIG = Ch03Config()


# --------------------------------------------------------------------------- env and agents
def make_env(algorithm: str, start: int | str = "random", omega: Sequence[float] = DEFAULT_OMEGA,
             scene: Scene | None = None, render_mode: str | None = None) -> ConnectivityCity:
    """The env an ``algorithm`` ("DQN" or "A2C") flies in."""
    algorithm = _check_algorithm(algorithm)
    return ConnectivityCity(MODE[algorithm], start=start, omega=omega, scene=scene, render_mode=render_mode)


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
            omega, scene = (env.config.omega1, env.config.omega2), env.scene
            env_fn = lambda: make_env("A2C", "random", omega, scene)  # noqa: E731
        env = make_vec_env(env_fn, n_envs=h.n_envs, seed=seed)
    return sb3.A2C("MlpPolicy", env, learning_rate=h.learning_rate, gamma=h.gamma, ent_coef=h.ent_coef,
                   n_steps=h.n_steps, gae_lambda=h.gae_lambda,
                   policy_kwargs={"net_arch": list(h.net_arch), "log_std_init": h.log_std_init}, seed=seed,
                   device="cpu", verbose=0)


def _tqdm_callback(total: int, desc: str, enabled: bool):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class TqdmCallback(BaseCallback):
        """A tqdm bar over training timesteps (SB3's own bar needs ``rich``)."""

        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, desc=desc, disable=not enabled, leave=False)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return TqdmCallback()


def _best_flight_callback(algorithm: str, omega: Sequence[float], scene: Scene | None, every: int):
    import copy

    from stable_baselines3.common.callbacks import BaseCallback

    class BestFlightCallback(BaseCallback):
        """Every ``every`` steps, fly greedily from the three starts; keep the best policy weights
        (score: starts that reach the goal, then mean return) and restore them at the end."""

        def _on_training_start(self) -> None:
            self.best_score: tuple[int, float] | None = None
            self.best_state = None
            self.last_eval = 0
            self.history: list[tuple[int, int, float]] = []

        def _evaluate(self) -> None:
            flights = [fly(self.model, algorithm, s, omega, scene) for s in range(len(START_POINTS))]
            score = (sum(f["reached_goal"] for f in flights), float(np.mean([f["return"] for f in flights])))
            self.history.append((int(self.num_timesteps), *score))
            if self.best_score is None or score > self.best_score:
                self.best_score = score
                self.best_state = copy.deepcopy(self.model.policy.state_dict())

        def _on_step(self) -> bool:
            if self.num_timesteps - self.last_eval >= every:
                self.last_eval = self.num_timesteps
                self._evaluate()
            return True

        def _on_training_end(self) -> None:
            self._evaluate()
            if self.best_state is not None:
                self.model.policy.load_state_dict(self.best_state)

    return BestFlightCallback()


def train_agent(algorithm: str, budget: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA,
                scene: Scene | None = None, timesteps: int | None = None, progress: bool = False):
    """Train one agent; returns ``(model, env_params, seconds)``."""
    import torch

    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    algorithm = _check_algorithm(algorithm)
    budget = resolve_budget(budget)
    env = make_env(algorithm, "random", omega, scene)
    seed_everything(seed, env)
    model = build_model(algorithm, env, budget, seed)
    steps = int(timesteps if timesteps is not None else
                (CONFIG.dqn_steps if algorithm == "DQN" else CONFIG.a2c_steps)(budget))
    t0 = time.perf_counter()
    best = _best_flight_callback(algorithm, omega, scene, CONFIG.eval_every(budget))
    model.learn(steps, callback=[_tqdm_callback(steps, f"{algorithm} seed {seed}", progress), best])
    model.navlab_eval_history = best.history
    return model, env.params(), time.perf_counter() - t0


# --------------------------------------------------------------------------- evaluation
def fly(model: Any, algorithm: str, start: int, omega: Sequence[float] = DEFAULT_OMEGA,
        scene: Scene | None = None) -> dict:
    """One greedy flight from ``start``; returns path (T, 2) m, sinr (T,) dB, distance (T,) m and
    the metrics of Tables 5.4–5.6 (SINR over every visited point, the start included)."""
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
    return {
        "algorithm": _check_algorithm(algorithm), "start": int(start), "start_label": START_LABELS[start],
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


def claim_check(ours: pd.DataFrame) -> pd.DataFrame:
    """Per start: does A2C keep a higher average SINR than DQN (the thesis's claim), over a
    similar distance? Means over seeds, reached-goal rates beside them."""
    g = ours.groupby(["start", "algorithm"], sort=False)
    mean = g[["avg_sinr_db", "flight_distance_m", "reached_goal"]].mean()
    rows = []
    for s in START_LABELS:
        if (s, "A2C") not in mean.index or (s, "DQN") not in mean.index:
            continue
        a, d = mean.loc[(s, "A2C")], mean.loc[(s, "DQN")]
        rows.append({
            "start": s,
            "avg SINR A2C − DQN (dB, ours)": a["avg_sinr_db"] - d["avg_sinr_db"],
            "A2C higher avg SINR (ours)": bool(a["avg_sinr_db"] > d["avg_sinr_db"]),
            "distance A2C − DQN (m, ours)": a["flight_distance_m"] - d["flight_distance_m"],
            "goal rate A2C": a["reached_goal"], "goal rate DQN": d["reached_goal"],
        })
    return pd.DataFrame(rows)


def verdicts(ours: pd.DataFrame, similar_distance: float = 0.05, same_best_db: float = 0.5) -> pd.DataFrame:
    """The thesis's claims (Section 5.4) checked on our per-seed metrics.

    Returns one row per claim: ``claim``, ``holds here`` (``yes``, ``partly`` or ``no``) and
    ``evidence`` (our numbers). "Similar distance" means within ``similar_distance`` (5 %, the
    thesis's own largest gap is 3.7 %); "the same best SINR" within ``same_best_db`` dB.
    """
    g = ours.groupby(["start", "algorithm"], sort=False)
    mean = g[list(METRICS) + ["reached_goal"]].mean()
    starts = [s for s in START_LABELS if (s, "A2C") in mean.index and (s, "DQN") in mean.index]

    def level(n: int) -> str:
        return "yes" if n == len(starts) else ("no" if n == 0 else "partly")

    wins = [s for s in starts if mean.loc[(s, "A2C"), "avg_sinr_db"] > mean.loc[(s, "DQN"), "avg_sinr_db"]]
    seed_wins = []
    for s in starts:
        a = ours[(ours.start == s) & (ours.algorithm == "A2C")].set_index("seed")["avg_sinr_db"]
        d = ours[(ours.start == s) & (ours.algorithm == "DQN")].set_index("seed")["avg_sinr_db"]
        common = a.index.intersection(d.index)
        seed_wins.append(f"{s}: {int((a[common] > d[common]).sum())}/{len(common)} seeds, "
                         f"{a[common].mean() - d[common].mean():+.2f} dB")
    rel = {s: (mean.loc[(s, "A2C"), "flight_distance_m"] - mean.loc[(s, "DQN"), "flight_distance_m"])
           / mean.loc[(s, "DQN"), "flight_distance_m"] for s in starts}
    similar = [s for s in starts if abs(rel[s]) <= similar_distance]
    best = {s: mean.loc[(s, "A2C"), "best_sinr_db"] - mean.loc[(s, "DQN"), "best_sinr_db"] for s in starts}
    same_best = [s for s in starts if abs(best[s]) <= same_best_db]
    goals = [s for s in starts if mean.loc[(s, "A2C"), "reached_goal"] == 1 and mean.loc[(s, "DQN"), "reached_goal"] == 1]
    rows = [
        ("A2C keeps a higher average SINR than DQN from every start", level(len(wins)),
         f"A2C higher at {len(wins)}/{len(starts)} starts; per start, seeds where A2C is higher: " + "; ".join(seed_wins)),
        (f"over similar flight distances (within {100 * similar_distance:.0f} %)", level(len(similar)),
         "A2C − DQN distance: " + "; ".join(f"{s}: {100 * rel[s]:+.1f} %" for s in starts)),
        (f"both reach the same best SINR (within {same_best_db:g} dB)", level(len(same_best)),
         "A2C − DQN best SINR: " + "; ".join(f"{s}: {best[s]:+.2f} dB" for s in starts)),
        ("both reach the goal from every start (every seed)", level(len(goals)),
         "; ".join(f"{s}: A2C {mean.loc[(s, 'A2C'), 'reached_goal']:.0%}, DQN {mean.loc[(s, 'DQN'), 'reached_goal']:.0%}"
                   for s in starts)),
    ]
    return pd.DataFrame(rows, columns=["claim (thesis, Section 5.4)", "holds here", "evidence"])


# --------------------------------------------------------------------------- pretrained agents
def pretrained_name(algorithm: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA) -> str:
    w1, w2 = (int(round(100 * w)) for w in omega)
    return f"{_check_algorithm(algorithm).lower()}_w{w1:03d}-{w2:03d}_seed{seed}"


def current_env_params(algorithm: str, omega: Sequence[float] = DEFAULT_OMEGA,
                       scene: Scene | None = None) -> dict:
    """The env parameters the current code builds for ``algorithm`` (what records are checked against)."""
    return make_env(algorithm, "random", omega, scene).params()


def load_agent(algorithm: str, seed: int, omega: Sequence[float] = DEFAULT_OMEGA,
               folder: str | Path | None = None):
    """Load a shipped agent; raises ``FileNotFoundError`` if absent and
    :class:`~navlab.pretrained.PretrainedMismatchError` (listing each difference) if it was trained
    on other env parameters than the current code uses."""
    folder = Path(folder) if folder is not None else pretrained_dir(CHAPTER)
    path = folder / f"{pretrained_name(algorithm, seed, omega)}.zip"
    if not path.exists():
        raise FileNotFoundError(f"no pretrained agent {path.name} in {folder}; produce it with "
                                f"`navlab train ch03 --budget quick --seed {seed}`")
    return load_pretrained(path, current_env_params(algorithm, omega))


def available_agents(folder: str | Path | None = None) -> pd.DataFrame:
    """The shipped agents and their records."""
    if folder is None:
        recs = list_pretrained(CHAPTER)
    else:
        from navlab.pretrained import read_record
        recs = [read_record(p) for p in sorted(Path(folder).glob("*.json"))]
    return pd.DataFrame([{"name": r.name, "algorithm": r.algorithm, "seed": r.seed, "budget": r.budget,
                          "omega": tuple(r.env_params["config"][k] for k in ("omega1", "omega2")),
                          "train_s": r.extra.get("train_seconds"), "command": r.command} for r in recs])


def train(budget: str | None = None, seeds: Sequence[int] | None = None, out_dir: str | Path | None = None,
          progress: bool = True, command: str = "navlab train ch03") -> list[Path]:
    """``navlab train ch03``: for each seed, a DQN and an A2C agent at the default ω; for the first
    seed also at the other :data:`OMEGA_SETTINGS` (for the widget). Returns the written ``.zip`` paths."""
    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else list(CONFIG.seeds(budget))
    out = Path(out_dir) if out_dir is not None else pretrained_dir(CHAPTER)
    jobs = [(a, s, DEFAULT_OMEGA) for s in seeds for a in ALGORITHMS]
    jobs += [(a, seeds[0], w) for w in OMEGA_SETTINGS if w != DEFAULT_OMEGA for a in ALGORITHMS]
    written = []
    for algorithm, seed, omega in jobs:
        model, params, secs = train_agent(algorithm, budget, seed, omega, progress=progress)
        evals = [fly(model, algorithm, s, omega) for s in range(len(START_POINTS))]
        extra = {"train_seconds": round(secs, 1), "timesteps": int(model.num_timesteps),
                 "eval_history": model.__dict__.pop("navlab_eval_history", []),
                 "hyperparameters": asdict((CONFIG.dqn if algorithm == "DQN" else CONFIG.a2c)(budget)),
                 "reached_goal": [e["reached_goal"] for e in evals],
                 "avg_sinr_db": [round(e["avg_sinr_db"], 2) for e in evals]}
        written.append(save_pretrained(model, out / pretrained_name(algorithm, seed, omega),
                                       command=command, seed=seed, budget=budget,
                                       env_params=params, extra=extra))
    return written


def get_agents(budget: str, seeds: Sequence[int], omega: Sequence[float] = DEFAULT_OMEGA,
               progress: bool = False, use_pretrained: bool | None = None) -> dict[tuple[str, int], Any]:
    """``{(algorithm, seed): model}``: pretrained at smoke/quick where shipped, trained otherwise."""
    budget = resolve_budget(budget)
    if use_pretrained is None:
        use_pretrained = budget in ("smoke", "quick")
    agents = {}
    for seed in seeds:
        for algorithm in ALGORITHMS:
            model = None
            if use_pretrained:
                try:
                    model = load_agent(algorithm, seed, omega)
                except FileNotFoundError:
                    model = None
            if model is None:
                model, _, _ = train_agent(algorithm, budget, seed, omega, progress=progress)
            agents[(algorithm, seed)] = model
    return agents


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
    result = ExperimentResult(name=CHAPTER, budget=budget, seeds=seeds)
    result.tables["metrics_per_seed"] = ours
    result.tables["tables5_4_to_5_6_side_by_side"] = compare_with_paper(ours, budget, seeds)
    result.tables["claim_check"] = claim_check(ours)
    result.tables["verdicts"] = verdicts(ours)
    result.figures["heatmap"] = heatmap_figure(scene, heat)
    result.figures["trajectories"] = trajectories_figure(scene, runs, heat)
    result.figures["sinr_along_flight"] = sinr_figure(runs)
    result.extra.update({"runs": runs, "agents": agents, "heat": heat, "scene": scene})
    return result


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="DQN vs A2C for connectivity-aware UAV trajectories (connectivity thesis, Ch. 3–5)",
    run=run,
    default_seeds=lambda budget: list(CONFIG.seeds(budget)),
    train=train,
)
