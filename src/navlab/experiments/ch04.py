"""Chapter 04: PPO reward-weight trade-offs for USV collision avoidance (study 001, Tables 2-4).

Pipeline, top to bottom:

1. :func:`train_agent` trains SB3 PPO (SB3's own defaults, :data:`PPO_SETTINGS`) on one scenario
   with one reward configuration ``C_i_j`` (Table 1), starting with ``curriculum_episodes``
   obstacle-free episodes (§2.2.4), and records a training curve on validation variations.
2. :func:`continue_with_disturbance` is D2: the agent continues training with wind and waves.
3. :func:`evaluate` runs the scenario's fixed evaluation variations (the same seeds for every agent)
   and returns one row per episode: outcome, theoretical mean velocity, minimum obstacle distance,
   minimum TTC and PET against the dynamic obstacles.
4. :func:`training_plan` is the reproduction set (issue #12): the whole grid plus D2 for the first
   seed, the CA1 grid for the replicate seeds, and the CA1 grid with the kit's earlier PPO tuning as
   a sensitivity. :func:`train` (``navlab train ch04``) and :data:`SWEEP` (``navlab sweep ch04``)
   both work through it, one agent at a time, resumable.
5. :func:`run` evaluates the agents (reading the evaluation cache, :func:`cached_episodes`), puts
   Tables 2-4 beside the paper's and judges the paper's findings (:func:`claims`).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.budget import PerBudget, agent_set, agent_set_tag, resolve_budget
from navlab.envs.usv import RewardConfig, USVEnv, USVParams, grid_names, reward_terms, sample_layout, scenario_config
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.metrics import OUTCOME_LABELS, OUTCOMES, outcome_rates, pet, theoretical_mean_velocity, ttc
from navlab.agents.sb3.callbacks import BestCheckpointCallback
from navlab.pretrained import (agent_name, find_pretrained, get_or_train, list_pretrained, load_pretrained,
                               read_record, save_pretrained, shipped_dir, user_dir)
from navlab.sweep import Sweep, SweepRun

STUDY = "maritime_reward_tradeoffs"
CHAPTER = "ch04"
SCENARIOS: tuple[str, ...] = ("CA1", "CA2", "CA3")
#: the agent each scenario's disturbance rows use (Tables 2-4)
DISTURBED_AGENT: dict[str, str] = {"CA1": "C_2_1", "CA2": "C_1_3", "CA3": "C_2_1"}
#: evaluation variation k of scenario s is ``reset(seed=EVAL_SEED + 1000 * index(s) + k)``
EVAL_SEED = 900_000
#: validation variations for training curves: other seeds than the evaluation ones
VALIDATION_SEED = 800_000


# ------------------------------------------------------------------ PPO settings
#: the PPO hyperparameters :class:`PPOConfig` holds (SB3 ``PPO.__init__`` keywords)
PPO_FIELDS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
              "ent_coef", "vf_coef", "max_grad_norm", "normalize_advantage")


def sb3_ppo_defaults() -> dict[str, Any]:
    """SB3's own defaults for :data:`PPO_FIELDS`, read from ``stable_baselines3.PPO.__init__``'s
    signature (so they follow the installed SB3, never a copied number)."""
    from stable_baselines3 import PPO

    sig = inspect.signature(PPO.__init__)
    return {k: sig.parameters[k].default for k in PPO_FIELDS}


_SB3 = sb3_ppo_defaults()


@dataclass(frozen=True)
class PPOConfig:
    """SB3 PPO hyperparameters. The defaults are SB3's own (read from SB3 at import): the paper
    trains SB3 PPO and gives no hyperparameters, so SB3's defaults are the faithful reading.

    ``net_arch=None`` is SB3's default policy for ``MlpPolicy`` (separate 64-64 tanh actor and
    critic). ``name`` labels the setting in agent names and records (``"sb3_defaults"`` adds no
    suffix to an agent's name)."""

    name: str = "sb3_defaults"
    learning_rate: float = _SB3["learning_rate"]
    n_steps: int = _SB3["n_steps"]
    batch_size: int = _SB3["batch_size"]
    n_epochs: int = _SB3["n_epochs"]
    gamma: float = _SB3["gamma"]
    gae_lambda: float = _SB3["gae_lambda"]
    clip_range: float = _SB3["clip_range"]
    ent_coef: float = _SB3["ent_coef"]
    vf_coef: float = _SB3["vf_coef"]
    max_grad_norm: float = _SB3["max_grad_norm"]
    normalize_advantage: bool = _SB3["normalize_advantage"]
    net_arch: tuple[int, ...] | None = None

    def kwargs(self) -> dict[str, Any]:
        """Keywords for ``stable_baselines3.PPO``."""
        kw = {k: getattr(self, k) for k in PPO_FIELDS}
        if self.net_arch is not None:
            import torch

            kw["policy_kwargs"] = {"net_arch": list(self.net_arch), "activation_fn": torch.nn.Tanh}
        return kw


#: The named PPO settings. ``sb3_defaults`` is the reproduction setting at every budget; ``tuned`` is
#: the kit's earlier tuning (n_steps 1024, batch 128, 5 epochs), kept as a documented sensitivity
#: (agents named ``<scenario>_<C_i_j>_tuned_s<seed>``).
PPO_SETTINGS: dict[str, PPOConfig] = {
    "sb3_defaults": PPOConfig(),
    "tuned": PPOConfig(name="tuned", n_steps=1024, batch_size=128, n_epochs=5),
}
DEFAULT_PPO = "sb3_defaults"


def ppo_setting(ppo: str | PPOConfig | None = None) -> PPOConfig:
    """The :class:`PPOConfig` named ``ppo`` (``None``: :data:`DEFAULT_PPO`); a clear error names the known ones."""
    if isinstance(ppo, PPOConfig):
        return ppo
    name = ppo or DEFAULT_PPO
    if name not in PPO_SETTINGS:
        raise ValueError(f"unknown PPO setting {name!r}; known: {', '.join(PPO_SETTINGS)}")
    return PPO_SETTINGS[name]


@dataclass(frozen=True)
class Ch04Config:
    """Sizes per budget. Full is the paper's: 240 000 steps, 150 curriculum episodes, 400 D2
    episodes, 200 evaluation variations."""

    train_steps: PerBudget = PerBudget(smoke=1024, quick=40_000, full=240_000)
    curriculum_episodes: PerBudget = PerBudget(smoke=1, quick=40, full=150)
    d2_episodes: PerBudget = PerBudget(smoke=2, quick=60, full=400)
    eval_episodes: PerBudget = PerBudget(smoke=3, quick=200, full=200)
    # training curve: success on validation_episodes fixed validation variations every eval_every steps
    eval_every: PerBudget = PerBudget(smoke=512, quick=5_000, full=20_000)
    validation_episodes: PerBudget = PerBudget(smoke=2, quick=10, full=20)
    #: ``None``: the env's default, the paper's force/moment action [X, Y, N] (Eq. 2) through thrust
    #: allocation (Eq. 1); ``"direct"`` (raw thruster forces) is a documented option
    allocation: str | None = None
    ppo: PPOConfig = field(default_factory=PPOConfig)


CONFIG = Ch04Config()


def chapter_allocation() -> str:
    """The allocation mode the chapter's agents use (:attr:`Ch04Config.allocation`, else the env's default)."""
    return CONFIG.allocation or USVParams().allocation


def reward_for(agent: str) -> RewardConfig:
    """Table 1 weights of ``"C_i_j"`` (any suffix such as ``_D1``, ``_D2``, ``_tuned`` is ignored)."""
    return RewardConfig.from_name("_".join(agent.split("_")[:3]))


def env_params(scenario: str, agent: str, disturbance: bool = False, allocation: str | None = None) -> USVParams:
    """The env parameters an agent is trained / evaluated with."""
    return USVParams(scenario=scenario, reward=reward_for(agent), allocation=allocation or chapter_allocation(),
                     disturbance=disturbance)


def agent_file_name(scenario: str, agent: str, seed: int, ppo: str = DEFAULT_PPO, budget: str = "quick") -> str:
    """``CA1_C_2_3_s0``; with another PPO setting than SB3's defaults ``CA1_C_2_3_tuned_s0``; an agent of
    the full set (``budget="full"``, :func:`agent_set`) ``CA1_C_2_3_full_s0`` / ``CA1_C_2_3_tuned_full_s0``."""
    return agent_name(scenario, agent, "" if ppo == DEFAULT_PPO else ppo, agent_set_tag(budget), f"s{seed}")


def build_ppo(env: USVEnv, seed: int, ppo: str | PPOConfig | None = None) -> Any:
    """The chapter's SB3 PPO on ``env`` (hyperparameters of :data:`PPO_SETTINGS` ``[ppo]``)."""
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ppo_setting(ppo).kwargs())


def train_agent(scenario: str, agent: str, seed: int, budget: str | None = None, progress: bool = False,
                ppo: str | PPOConfig | None = None) -> Any:
    """Train PPO for ``train_steps(budget)`` steps on ``scenario`` with the weights of ``agent``.

    The first ``curriculum_episodes(budget)`` episodes have no obstacles (§2.2.4). Every
    ``eval_every(budget)`` steps the policy is scored on ``validation_episodes(budget)`` fixed
    validation variations (never the evaluation ones); ``model.navlab_eval_history`` holds
    ``[(timestep, success rate, mean return), ...]``. The final weights are kept (the paper
    describes no checkpoint selection).
    """
    from navlab.seeding import seed_everything

    budget = resolve_budget(budget)
    env = USVEnv(env_params(scenario, agent), curriculum_episodes=CONFIG.curriculum_episodes(budget))
    seed_everything(seed, env)
    model = build_ppo(env, seed, ppo)
    curve = BestCheckpointCallback(lambda m: validation_score(m, scenario, agent, budget), CONFIG.eval_every(budget),
                                   restore_best=False)  # records the training curve; the final weights are kept
    model.learn(CONFIG.train_steps(budget), progress_bar=False, callback=curve)
    model.navlab_eval_history = curve.history
    return model


def validation_score(model: Any, scenario: str, agent: str, budget: str, disturbance: bool = False
                     ) -> tuple[float, float]:
    """(success rate, mean return) on the scenario's fixed *validation* variations (not the evaluation ones)."""
    n = CONFIG.validation_episodes(budget)
    seeds = [VALIDATION_SEED + 1000 * SCENARIOS.index(scenario) + k for k in range(n)]
    ep = evaluate(model, scenario, reward_for(agent), n, seeds=seeds, disturbance=disturbance)
    return float((ep["outcome"] == "target_reached").mean()), float(ep["return"].mean())


def custom_agent_name(reward: RewardConfig, scenario: str, seed: int) -> str:
    """The store name of an agent trained with weights off the Table 1 grid (:func:`train_with_reward`),
    e.g. ``CA1_oa0.3_tc0.05_d5_b25_s0``."""
    return agent_name(scenario, f"oa{reward.gamma_oa:g}", f"tc{reward.gamma_tc:g}", f"d{reward.delta:g}",
                      f"b{reward.beta:g}", f"s{seed}")


def _train_with_reward(reward: RewardConfig, scenario: str, seed: int, budget: str) -> Any:
    from navlab.seeding import seed_everything

    env = USVEnv(USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation()),
                 curriculum_episodes=CONFIG.curriculum_episodes(budget))
    seed_everything(seed, env)
    model = build_ppo(env, seed)
    model.learn(CONFIG.train_steps(budget), progress_bar=False)
    return model


def train_with_reward(reward: RewardConfig, scenario: str = "CA1", seed: int = 0, budget: str | None = None,
                      retrain: bool = False) -> Any:
    """The chapter's PPO trained with any reward weights (not only the Table 1 grid), as
    :func:`train_agent` does: ``train_steps(budget)`` steps after the obstacle-free curriculum.

    Through :func:`navlab.pretrained.get_or_train`: an agent already trained with these weights,
    scenario and seed at this budget or a larger one (yours, else a shipped one, e.g. the
    Exercise 3 pair that ``navlab train ch04`` ships) is loaded instead of trained again; a newly
    trained one is saved in your folder (``results/pretrained/ch04``). ``retrain=True`` trains anyway.
    """
    budget = resolve_budget(budget)
    params = USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation())
    name = custom_agent_name(reward, scenario, seed)

    def fit() -> tuple[Any, dict]:
        t0 = time.perf_counter()
        model = _train_with_reward(reward, scenario, seed, budget)
        return model, {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": CONFIG.train_steps(budget),
                       "ppo": asdict(ppo_setting(None)), "quality_floor": quality_floor(
                           _success_params(model, scenario, reward, False))}

    model, _ = get_or_train(CHAPTER, name, env_params=params.as_dict(), train_fn=fit, budget=budget, seed=seed,
                            command=f"navlab train ch04 --budget {budget} --seed {seed}", retrain=retrain)
    return model


def continue_with_disturbance(model: Any, scenario: str, agent: str, seed: int, budget: str | None = None) -> Any:
    """D2 (§3.1): continue training ``model`` for ``d2_episodes(budget)`` episodes with wind and waves."""
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    budget = resolve_budget(budget)
    env = USVEnv(env_params(scenario, agent, disturbance=True))
    env.reset(seed=seed + 10_000)
    model.set_env(env)
    episodes = CONFIG.d2_episodes(budget)
    model.learn(episodes * scenario_config(scenario).max_steps, reset_num_timesteps=False,
                callback=StopTrainingOnMaxEpisodes(max_episodes=episodes))
    return model


def eval_seeds(scenario: str, n_episodes: int) -> list[int]:
    """The fixed evaluation variations of ``scenario`` (the same for every agent)."""
    return [EVAL_SEED + 1000 * SCENARIOS.index(scenario) + k for k in range(n_episodes)]


def evaluate(model: Any, scenario: str, reward: RewardConfig, n_episodes: int, disturbance: bool = False,
             allocation: str | None = None, keep_paths: int = 0, progress: bool = False,
             batch: int = 50, seeds: Sequence[int] | None = None) -> pd.DataFrame:
    """Run ``n_episodes`` fixed evaluation variations with the deterministic policy.

    Episodes run in batches of ``batch`` envs so the policy is queried once per step for all.
    ``seeds`` replaces the scenario's evaluation variations (training curves use validation ones).
    ``allocation`` must be the one the agent was trained with (the action means thruster forces
    with ``"direct"`` and a wrench [X, Y, N] with ``"qp"``/``"slsqp"``); default: the chapter's (:func:`chapter_allocation`).

    Returns:
        One row per episode: ``variation, outcome, steps, mean_velocity`` (m/s, target reached
        only, else NaN), ``min_distance`` (m, centre to centre, NaN without obstacles),
        ``min_ttc`` (s, dynamic obstacles, approaching only), ``pet`` (s, Eq. 15, NaN when paths
        do not cross), ``return``. With ``keep_paths=k`` the first k episodes' records
        (:meth:`USVEnv.episode_record`) are in ``frame.attrs["paths"]``.
    """
    from tqdm.auto import tqdm

    params = USVParams(scenario=scenario, reward=reward, allocation=allocation or chapter_allocation(),
                       disturbance=disturbance)
    seeds = list(seeds) if seeds is not None else eval_seeds(scenario, n_episodes)
    if len(seeds) != n_episodes:
        raise ValueError(f"evaluate: {len(seeds)} seeds given for {n_episodes} episodes")
    rows: list[dict] = []
    records: list[dict] = []
    bar = tqdm(total=n_episodes, desc=f"evaluate {scenario}", disable=not progress, leave=False)
    for b0 in range(0, n_episodes, batch):
        envs = [USVEnv(params) for _ in seeds[b0:b0 + batch]]
        obs = np.stack([e.reset(seed=s)[0] for e, s in zip(envs, seeds[b0:b0 + batch])])
        n = len(envs)
        active = np.ones(n, bool)
        stats = [{"min_distance": np.inf, "min_ttc": np.inf, "return": 0.0, "outcome": None} for _ in envs]
        while active.any():
            actions, _ = model.predict(obs, deterministic=True)
            for k in np.flatnonzero(active):
                e = envs[k]
                o, r, term, trunc, info = e.step(actions[k])
                obs[k] = o
                st = stats[k]
                st["return"] += r
                d = e.obstacle_distances()
                if d.size:
                    st["min_distance"] = min(st["min_distance"], float(d.min()))
                if e.vessels:
                    p1, v1 = np.array(e.hull.position), np.array(e.hull.velocity)
                    for vb in e.vessels:
                        st["min_ttc"] = min(st["min_ttc"], float(ttc(p1, v1, np.array(vb.position), np.array(vb.velocity))))
                if term or trunc:
                    active[k] = False
                    st["outcome"] = info["outcome"]
                    bar.update(1)
        for k, e in enumerate(envs):
            st = stats[k]
            rec = e.episode_record()
            path, opath = rec["path"], rec["obstacle_path"]
            nb = rec["n_buoys"]
            pets = [pet(path, opath[:, nb + j, :]) for j in range(len(e.vessels))]
            pets = [p for p in pets if np.isfinite(p)]
            reached = st["outcome"] == "target_reached"
            rows.append({
                "variation": seeds[b0 + k],
                "outcome": st["outcome"],
                "steps": e.steps,
                "mean_velocity": theoretical_mean_velocity(rec["start"], rec["target"], e.steps * params.dt_agent) if reached else np.nan,
                "min_distance": st["min_distance"] if np.isfinite(st["min_distance"]) else np.nan,
                "min_ttc": st["min_ttc"] if np.isfinite(st["min_ttc"]) else np.nan,
                "pet": min(pets) if pets else np.nan,
                "return": st["return"],
            })
            if len(records) < keep_paths:
                records.append(rec)
    bar.close()
    frame = pd.DataFrame(rows)
    frame.attrs["paths"] = records
    return frame


def summarise(episodes: pd.DataFrame, keys: Sequence[str] = ("name", "seed")) -> pd.DataFrame:
    """Per agent (and seed): outcome percentages (the paper's columns), mean velocity and minimum
    distance over successful episodes, number of episodes."""
    rows = []
    for key, g in episodes.groupby(list(keys), sort=False):
        key = key if isinstance(key, tuple) else (key,)
        rates = outcome_rates(g["outcome"], labels=False)
        ok = g[g["outcome"] == "target_reached"]
        rows.append({**dict(zip(keys, key)), **rates,
                     "mean_velocity": ok["mean_velocity"].mean(), "min_distance": ok["min_distance"].mean(),
                     "episodes": len(g)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ the reproduction set
@dataclass(frozen=True)
class TrainJob:
    """One agent of the reproduction set: ``agent`` (``C_i_j``) in ``scenario`` with ``seed`` and the
    PPO setting ``ppo``; ``d2`` also continues it with disturbance into ``<agent>_D2``."""

    scenario: str
    agent: str
    seed: int
    ppo: str = DEFAULT_PPO
    d2: bool = False
    #: which agent set the job belongs to (:func:`agent_set`): ``"quick"`` or ``"full"``
    budget: str = "quick"

    @property
    def name(self) -> str:
        return agent_file_name(self.scenario, self.agent, self.seed, self.ppo, self.budget)

    @property
    def d2_name(self) -> str:
        return agent_file_name(self.scenario, self.agent + "_D2", self.seed, self.ppo, self.budget)

    @property
    def run_id(self) -> str:
        return self.name

    def names(self) -> list[str]:
        return [self.name] + ([self.d2_name] if self.d2 else [])


def training_plan(seeds: Sequence[int], scenarios: Sequence[str] = SCENARIOS, agents: Sequence[str] | None = None,
                  with_d2: bool = True, tuned: bool = True, replicates: Sequence[int] = (),
                  budget: str = "quick") -> list[TrainJob]:
    """The agents ``navlab train ch04`` / ``navlab sweep ch04`` produce (issue #12's full set).

    The first seed is the primary one: the 3x3 grid in every scenario of ``scenarios``, plus D2 of
    each scenario's :data:`DISTURBED_AGENT` (``with_d2``), plus — the sensitivity — the CA1 grid with
    the ``tuned`` PPO setting. The other seeds and ``replicates`` get the CA1 grid (SB3 defaults),
    so that CA1's findings have spread over seeds. Order: CA1 of the primary seed, CA1 of the
    replicate seeds, the other scenarios, the sensitivity (so an interrupted run has the most
    needed agents first).

    With ``seeds=[0]``, ``replicates=[1, 2]``: 27 grid agents + 3 D2 + 18 CA1 replicates + 9 tuned
    = 54 jobs, 57 agents. ``budget`` names the agent set (:func:`agent_set`) the jobs' agents belong to.
    """
    if not len(seeds):
        raise ValueError("training_plan needs at least one seed")
    agents = list(agents) if agents is not None else grid_names()
    for a in agents:
        reward_for(a)  # a clear error for an unknown agent name
    for sc in scenarios:
        scenario_config(sc)  # a clear error for an unknown scenario
    primary = int(seeds[0])
    tier = agent_set(budget)
    reps = [int(s) for s in list(seeds[1:]) + list(replicates) if int(s) != primary]
    reps = list(dict.fromkeys(reps))
    jobs: list[TrainJob] = []

    def grid(sc: str, seed: int, ppo: str = DEFAULT_PPO, d2: bool = False) -> list[TrainJob]:
        return [TrainJob(sc, a, seed, ppo, d2 and a == DISTURBED_AGENT[sc], tier) for a in agents]

    if "CA1" in scenarios:
        jobs += grid("CA1", primary, d2=with_d2)
        for s in reps:
            jobs += grid("CA1", s)
    for sc in scenarios:
        if sc != "CA1":
            jobs += grid(sc, primary, d2=with_d2)
    if tuned and "CA1" in scenarios:
        jobs += grid("CA1", primary, ppo="tuned")
    return jobs


#: Exercise 3's untested pair (γ_OA, γ_TC) on CA1; ``navlab train ch04`` ships its agent so the
#: notebook's quick run loads it instead of training it (the student's own pairs are trained)
EXERCISE_PAIR = (0.3, 0.05)


def exercise_reward() -> RewardConfig:
    return RewardConfig(gamma_oa=EXERCISE_PAIR[0], gamma_tc=EXERCISE_PAIR[1])


def train_job(job: TrainJob, budget: str, command: str, ship: bool = False, force: bool = False,
              save: bool = True, run_by: str | None = None) -> tuple[list[Path], dict]:
    """Train one job (and its D2 continuation), evaluate each agent on ``eval_episodes(budget)``
    fixed variations, and save it through :func:`navlab.pretrained.save_pretrained` (``ship``: into
    ``data/pretrained/ch04``) with its PPO setting, training curve and quality floor (from the first
    :data:`QUALITY_EPISODES` evaluation episodes); the evaluation goes into the evaluation cache
    beside it (:func:`cached_episodes`; also the smoke budget's first episodes, so a smoke run reads
    it too). Returns ``(paths, payload)``; ``payload`` holds per agent its ``extra`` record and
    evaluation episodes (what a sweep result file keeps)."""
    budget = resolve_budget(budget)
    cfg = ppo_setting(job.ppo)
    paths: list[Path] = []
    payload: dict[str, Any] = {}
    n_eval = CONFIG.eval_episodes(budget)
    t0 = time.perf_counter()
    model = train_agent(job.scenario, job.agent, job.seed, budget, ppo=cfg)
    extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": int(model.num_timesteps),
             "curriculum_episodes": CONFIG.curriculum_episodes(budget), "ppo": asdict(cfg),
             # (timestep, validation success rate, mean return): the PPO training curve
             "eval_history": [list(h) for h in model.__dict__.pop("navlab_eval_history", [])]}
    if run_by:
        extra["run_by"] = run_by
    if job.d2:
        # save the undisturbed agent first: D2 continues training the same model object
        saved = _save_job_agent(job, (job.name, job.agent, False, extra), budget, command, ship, force, save, model)
        paths += saved[0]
        payload.update(saved[1])
        # the D1 row: the undisturbed agent evaluated with wind and waves (cached under its own record)
        d1_env = env_params(job.scenario, job.agent, disturbance=True)
        d1 = _eval_params(model, d1_env, n_eval)
        if save:
            _store_evaluation(read_record(saved[0][0], "shipped" if ship else "user"), d1_env, d1, model)
        payload[job.name.replace(f"_s{job.seed}", f"_D1_s{job.seed}")] = {"extra": {}, "episodes": _frame_to_columns(d1)}
        t1 = time.perf_counter()
        model = continue_with_disturbance(model, job.scenario, job.agent, job.seed, budget)
        extra_d2 = {**extra, "d2_episodes": CONFIG.d2_episodes(budget), "d2_seconds": round(time.perf_counter() - t1, 1)}
        row = (job.d2_name, job.agent + "_D2", True, extra_d2)
    else:
        row = (job.name, job.agent, False, extra)
    saved = _save_job_agent(job, row, budget, command, ship, force, save, model)
    return paths + saved[0], {**payload, **saved[1]}


def _eval_for_record(model: Any, scenario: str, agent: str, disturbed: bool, n_eval: int) -> pd.DataFrame:
    ep = evaluate(model, scenario, reward_for(agent), n_eval, disturbance=disturbed)
    ep.attrs = {}
    return ep[list(EPISODE_COLUMNS)]


def _save_job_agent(job: TrainJob, row: tuple, budget: str, command: str, ship: bool, force: bool, save: bool,
                    model: Any) -> tuple[list[Path], dict]:
    name, agent, disturbed, extra = row
    extra = dict(extra)
    n_eval = CONFIG.eval_episodes(budget)
    ep = _eval_for_record(model, job.scenario, agent, disturbed, n_eval)
    if n_eval >= QUALITY_EPISODES:  # the check episodes are the first evaluation variations
        success = float((ep["outcome"].iloc[:QUALITY_EPISODES] == "target_reached").mean())
    else:
        success = _success(model, job.scenario, agent, disturbed)
    extra["quality_floor"] = quality_floor(success)
    paths: list[Path] = []
    if save:
        params = env_params(job.scenario, agent, disturbance=disturbed)
        path = save_pretrained(model, CHAPTER, name, command=command, seed=job.seed, budget=budget,
                               env_params=params.as_dict(), extra=extra, ship=ship, force=force)
        paths.append(path)
        _store_evaluation(read_record(path, "shipped" if ship else "user"), params, ep, model)
    return paths, {name: {"extra": extra, "episodes": _frame_to_columns(ep)}}


def train(budget: str, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch04",
          ship: bool = False, force: bool = False, scenarios: Sequence[str] = SCENARIOS,
          agents: Sequence[str] | None = None, with_d2: bool = True, tuned: bool = True,
          exercise: bool = True) -> list[Path]:
    """``navlab train ch04``: the reproduction set of :func:`training_plan` (the first of ``seeds``
    is the primary seed, the others get the CA1 grid), plus Exercise 3's agent (``exercise``).

    Every agent is saved through :func:`navlab.pretrained.save_pretrained` (``results/pretrained/ch04``,
    or ``data/pretrained/ch04`` with ``ship``), recording the command, seed, budget, env parameters,
    PPO setting, training curve and quality floor, and its evaluation is stored in the evaluation
    cache beside it (:func:`cached_episodes`). An agent already there at this budget is skipped
    (rerun = resume).
    """
    import torch
    from tqdm.auto import tqdm

    torch.set_num_threads(1)
    budget = resolve_budget(budget)
    source = "shipped" if ship else "user"
    jobs = training_plan(seeds, scenarios, agents, with_d2=with_d2, tuned=tuned, budget=budget)
    written: list[Path] = []

    def done(name: str) -> Path | None:
        rec = find_pretrained(CHAPTER, name, source)
        return rec.path if rec is not None and rec.budget == budget and not force else None

    for job in tqdm(jobs, desc="ch04 train", disable=not progress):
        if all(done(n) for n in job.names()):
            written += [done(n) for n in job.names()]
            for n, agent in zip(job.names(), [job.agent, job.agent + "_D2"]):
                _ensure_cached(find_pretrained(CHAPTER, n, source),
                               env_params(job.scenario, agent, disturbance=agent.endswith("_D2")), budget)
            continue
        paths, _ = train_job(job, budget, command, ship=ship, force=force)
        written += paths
    # Exercise 3's agent is a quick one (the notebook's classroom run loads it); a full run does not
    # retrain it, which would replace the shipped quick agent of the same name
    if exercise and "CA1" in scenarios and agent_set(budget) == "quick":
        reward = exercise_reward()
        name = custom_agent_name(reward, "CA1", int(seeds[0]))
        if not done(name):
            t0 = time.perf_counter()
            model = _train_with_reward(reward, "CA1", int(seeds[0]), budget)
            params = USVParams(scenario="CA1", reward=reward, allocation=chapter_allocation())
            ep = _eval_params(model, params, CONFIG.eval_episodes(budget))
            success = (float((ep["outcome"].iloc[:QUALITY_EPISODES] == "target_reached").mean())
                       if len(ep) >= QUALITY_EPISODES else _success_params(model, "CA1", reward, False))
            extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": int(model.num_timesteps),
                     "curriculum_episodes": CONFIG.curriculum_episodes(budget), "ppo": asdict(ppo_setting(None)),
                     "purpose": "Exercise 3's untested pair (notebook 04)", "quality_floor": quality_floor(success)}
            path = save_pretrained(model, CHAPTER, name, command=command, seed=int(seeds[0]), budget=budget,
                                   env_params=params.as_dict(), extra=extra, ship=ship, force=force)
            _store_evaluation(read_record(path, source), params, ep, model)
            written.append(path)
        else:
            written.append(done(name))
            _ensure_cached(find_pretrained(CHAPTER, name, source),
                           USVParams(scenario="CA1", reward=reward, allocation=chapter_allocation()), budget)
    return written


def _ensure_cached(record: Any, env: USVParams, budget: str) -> None:
    """Store the evaluations of a finished agent (``eval_episodes(budget)`` and smoke's) that the cache
    lacks (a ``navlab train`` rerun fills the cache)."""
    from navlab.pretrained import load_record_model

    model = None
    for n in dict.fromkeys([CONFIG.eval_episodes(budget), CONFIG.eval_episodes("smoke")]):
        if evaluation_key(record, env, n) not in _read_cache(cache_path(record.source, n)):
            model = model or load_record_model(record, env.as_dict())
            _write_cache_entries(cache_path(record.source, n),
                                 {evaluation_key(record, env, n): _frame_to_columns(_eval_params(model, env, n))})


def load_agent(scenario: str, agent: str, seed: int = 0, ppo: str = DEFAULT_PPO, budget: str = "quick") -> Any:
    """Load a pretrained agent of the set of ``budget`` (:func:`agent_set`; ``agent`` may end in
    ``_D2``; user-trained first, else shipped), checking its env parameters."""
    disturbance = agent.endswith("_D2")
    return load_pretrained(CHAPTER, agent_file_name(scenario, agent, seed, ppo, budget),
                           env_params(scenario, agent, disturbance=disturbance).as_dict())


def pretrained_seeds(scenarios: Sequence[str] = SCENARIOS, budget: str = "quick") -> list[int]:
    """Seeds for which the whole grid of every scenario in ``scenarios`` is available (user-trained or
    shipped) in the agent set of ``budget``, SB3-default agents only."""
    names = {r.name for r in list_pretrained(CHAPTER)}
    seeds = sorted({int(n.rsplit("_s", 1)[1]) for n in names if n.startswith("CA") and "_C_" in n
                    and n.rsplit("_s", 1)[1].isdigit()})
    return [s for s in seeds if all(agent_file_name(sc, a, s, budget=budget) in names
                                    for sc in scenarios for a in grid_names())]


#: episodes of the quality check every shipped agent must pass (the first fixed evaluation variations)
QUALITY_EPISODES = 10


def quality_floor(success_rate: float, episodes: int = QUALITY_EPISODES) -> dict:
    """The floor recorded with an agent, from its success over ``episodes`` check episodes.

    An agent that reached the target in at least 80 % of them must keep at least 50 %; one at
    20-80 % must keep at least 10 %; one below 20 % has learned nothing worth a floor at this budget
    (``min`` is ``None`` and ``reason`` says so: the paper's grid ships such agents as findings).
    """
    floor = {"metric": "success_rate", "episodes": int(episodes), "measured": round(float(success_rate), 3)}
    if success_rate >= 0.8:
        return {**floor, "min": 0.5}
    if success_rate >= 0.2:
        return {**floor, "min": 0.1}
    return {**floor, "min": None, "reason": f"reached the target in {success_rate:.0%} of the check episodes "
                                              "at this budget: no floor (a finding, not a usable agent)"}


def _record_task(record: Any) -> tuple[str, RewardConfig, bool]:
    """(scenario, reward weights, disturbance) of a pretrained record, from its own env parameters."""
    p = record.env_params
    reward = RewardConfig(**p["reward"])
    return p["scenario"], reward, bool(p["disturbance"])


def agent_success(record: Any, n_episodes: int) -> float:
    """Success rate of a pretrained agent on its own scenario's first ``n_episodes`` fixed
    evaluation variations (what a record's ``quality_floor`` is checked against). The agent is
    loaded against the env parameters the current code builds for its task."""
    from navlab.pretrained import load_record_model

    scenario, reward, disturbed = _record_task(record)
    params = USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation(), disturbance=disturbed)
    model = load_record_model(record, params.as_dict())
    return _success_params(model, scenario, reward, disturbed, n_episodes)


def _success_params(model: Any, scenario: str, reward: RewardConfig, disturbance: bool,
                    n_episodes: int = QUALITY_EPISODES) -> float:
    ep = evaluate(model, scenario, reward, n_episodes, disturbance=disturbance)
    return float((ep["outcome"] == "target_reached").mean())


def _success(model: Any, scenario: str, agent: str, disturbance: bool, n_episodes: int = QUALITY_EPISODES) -> float:
    return _success_params(model, scenario, reward_for(agent), disturbance, n_episodes)


# ------------------------------------------------------------------ the evaluation cache
#: bump when :func:`evaluate` changes what it measures: every cached evaluation is then recomputed
EVAL_VERSION = 1
EPISODE_COLUMNS = ("variation", "outcome", "steps", "mean_velocity", "min_distance", "min_ttc", "pet", "return")


#: How far a fresh evaluation may differ from a cached one, per episode, on the smoke variations the tests fly:
#: outcomes exactly; ``steps`` and the continuous columns within these *relative* bounds (of the cached value).
#: Why a bound at all: the cache was written on the CPU that trained the agents, and another CPU's MKL kernels
#: round the policy's float32 matrix products differently (``MKL_CBWR=COMPATIBLE``, MKL's CPU-independent path,
#: reproduces the effect on this machine; NumPy's SIMD, OpenBLAS's core type, ATen's CPU capability and the
#: thread count do not move a digit); near an obstacle the dynamics amplify the difference along the episode.
#: Measured with ``benchmarks/float_paths_ch04.py`` (this AMD EPYC, 7 float paths) on CA1 seed 0: at smoke
#: (33 episodes per path) no outcome flip, largest differences steps 13 (11 %), mean velocity 1.3 %, min distance
#: 0.064 %, return 0.48 %; the bounds are about 3-4x those (steps 35 %: an exit or time-out a few steps later).
#: At quick (1 000 episodes: 5 agents x 200) 4 episodes end differently than in the cache (failure kinds only:
#: every agent's success rate is equal) and single episodes move far (min distance up to 2.2x): a per-episode
#: bound cannot hold there, so the student-facing statement is per agent (docs/ch04.md, "the evaluation cache
#: across CPUs").
CACHE_TOLERANCE: dict[str, float] = {"steps": 0.35, "mean_velocity": 0.05, "min_distance": 0.01, "min_ttc": 0.05,
                                     "pet": 0.05, "return": 0.02}


def cache_differences(cached: pd.DataFrame, fresh: pd.DataFrame) -> dict[str, Any]:
    """How a fresh evaluation differs from a cached one (rows in the same order): ``outcome_flips`` (count),
    and per column of :data:`CACHE_TOLERANCE` the largest relative difference (NaN where both are NaN; a value
    present in one and missing in the other counts as ``inf``). :func:`within_cache_tolerance` judges it."""
    if len(cached) != len(fresh):
        raise ValueError(f"cached and fresh evaluations differ in length: {len(cached)} vs {len(fresh)}")
    out: dict[str, Any] = {"outcome_flips": int((cached["outcome"].to_numpy() != fresh["outcome"].to_numpy()).sum()),
                           "episodes": len(cached)}
    for c in CACHE_TOLERANCE:
        a, b = cached[c].to_numpy(float), fresh[c].to_numpy(float)
        both = np.isnan(a) & np.isnan(b)
        one = np.isnan(a) ^ np.isnan(b)
        rel = np.abs(a - b) / np.maximum(np.abs(a), 1e-9)
        rel = np.where(both, 0.0, np.where(one, np.inf, rel))
        out[c] = float(rel.max()) if len(rel) else 0.0
    return out


def within_cache_tolerance(diff: Mapping[str, Any]) -> list[str]:
    """The violations of :data:`CACHE_TOLERANCE` in a :func:`cache_differences` result (empty: agrees)."""
    bad = [f"{diff['outcome_flips']} outcome(s) differ"] if diff["outcome_flips"] else []
    bad += [f"{c} differs by {diff[c]:.3g} (relative) > {tol}" for c, tol in CACHE_TOLERANCE.items() if diff[c] > tol]
    return bad


def cache_path(source: str, n_episodes: int) -> Path:
    """Where the evaluations of ``n_episodes`` episodes are cached: ``data/pretrained/ch04/evaluation_<n>episodes.json``
    (shipped agents; written by ``navlab train ch04 --ship`` and ``navlab run ch04``) or
    ``results/pretrained/ch04/evaluation_<n>episodes.json`` (your own agents)."""
    folder = shipped_dir(CHAPTER) if source == "shipped" else user_dir(CHAPTER)
    return folder / f"evaluation_{int(n_episodes)}episodes.json"


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def evaluation_key(record: Any, env: USVParams, n_episodes: int) -> str:
    """What a cached evaluation is valid for: the agent's name and weights file (SHA-256), the env
    parameters it is evaluated with (hash), the number of episodes, the evaluation seeds and
    :data:`EVAL_VERSION`. Any change recomputes it."""
    env_hash = hashlib.sha256(json.dumps(env.as_dict(), sort_keys=True, default=str).encode()).hexdigest()[:16]
    return (f"{record.name}|model={_sha256(record.path)[:16]}|env={env_hash}|episodes={int(n_episodes)}"
            f"|seeds={EVAL_SEED}|v{EVAL_VERSION}")


def _frame_to_columns(ep: pd.DataFrame) -> dict[str, list]:
    out = {}
    for c in EPISODE_COLUMNS:
        v = ep[c].tolist()
        out[c] = [None if isinstance(x, float) and not np.isfinite(x) else x for x in v]
    return out


def _columns_to_frame(cols: dict[str, list]) -> pd.DataFrame:
    frame = pd.DataFrame({c: cols[c] for c in EPISODE_COLUMNS})
    for c in EPISODE_COLUMNS:
        if c != "outcome":
            frame[c] = pd.to_numeric(frame[c], errors="coerce")
    frame["variation"] = frame["variation"].astype(int)
    frame["steps"] = frame["steps"].astype(int)
    return frame


def _read_cache(path: Path) -> dict:
    try:
        return json.loads(path.read_text()) if path.exists() else {}
    except (OSError, ValueError):
        return {}  # an unreadable cache is recomputed, never trusted


def _write_cache_entries(path: Path, entries: dict[str, dict]) -> None:
    """Merge ``entries`` (key -> columns) into the cache file under a lock; entries of the same agent
    made with other weights (another model hash in the key) are dropped. Atomic: temporary file, then rename."""
    import contextlib
    import os

    from navlab.fileio import atomic_write_text, ensure_writable_dir

    ensure_writable_dir(path.parent)
    try:  # lock the folder itself (POSIX): no lock file is left behind
        fd: int | None = os.open(path.parent, os.O_RDONLY)
    except OSError:  # e.g. Windows: no folder locks, the atomic rename still keeps the file whole
        fd = None
    try:
        with contextlib.suppress(ImportError, OSError, TypeError):
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX)
        data = _read_cache(path)
        # an agent's entries made with other weights (another model hash) are stale: drop them
        models = {k.split("|")[0]: k.split("|")[1] for k in entries}
        data = {k: v for k, v in data.items() if models.get(k.split("|")[0], k.split("|")[1]) == k.split("|")[1]}
        data.update(entries)
        atomic_write_text(path, json.dumps(data, sort_keys=True, separators=(",", ":")) + "\n")
    finally:
        if fd is not None:
            os.close(fd)  # closing releases the lock


def cached_episodes(record: Any, env: USVParams, n_episodes: int, model: Any | None = None, write: bool = True,
                    read: bool = True) -> pd.DataFrame:
    """The per-episode evaluation (:func:`evaluate`) of a pretrained ``record`` on ``n_episodes``
    fixed variations of ``env`` (its scenario, reward weights and disturbance), from the evaluation
    cache beside the agent when its :func:`evaluation_key` matches, else computed (``model`` if
    given, else loaded) and, with ``write``, stored."""
    key = evaluation_key(record, env, n_episodes)
    path = cache_path(record.source, n_episodes)
    if read:
        hit = _read_cache(path).get(key)
        if hit is not None:
            return _columns_to_frame(hit)
    if model is None:
        from navlab.pretrained import load_record_model

        model = load_record_model(record, env.as_dict())
    ep = _eval_params(model, env, n_episodes)
    if write:
        _write_cache_entries(path, {key: _frame_to_columns(ep)})
    return ep


def _eval_params(model: Any, env: USVParams, n_episodes: int) -> pd.DataFrame:
    ep = evaluate(model, env.scenario, env.reward, n_episodes, disturbance=env.disturbance, allocation=env.allocation)
    ep.attrs = {}
    return ep[list(EPISODE_COLUMNS)]


def _store_evaluation(record: Any, env: USVParams, ep: pd.DataFrame, model: Any | None = None) -> None:
    """Cache ``ep`` (an evaluation of ``record`` on ``len(ep)`` variations) and, given the ``model``,
    its smoke-budget evaluation, so a smoke run reads it too. The smoke entry is evaluated on its
    own, not cut from ``ep``: the policy runs on a batch of all episodes at once, and a batch of
    another size can differ in the last bits of the actions, which over a few hundred steps can
    change a trajectory; the cache must hold exactly what :func:`evaluate` gives."""
    n = len(ep)
    n_smoke = CONFIG.eval_episodes("smoke")
    _write_cache_entries(cache_path(record.source, n), {evaluation_key(record, env, n): _frame_to_columns(ep)})
    if n_smoke < n and model is not None:
        _write_cache_entries(cache_path(record.source, n_smoke),
                             {evaluation_key(record, env, n_smoke): _frame_to_columns(_eval_params(model, env, n_smoke))})


def reward_episodes(reward: RewardConfig, scenario: str = "CA1", seed: int = 0, budget: str | None = None,
                    n_episodes: int | None = None) -> tuple[Any, pd.DataFrame]:
    """Exercise 3's pipeline: the agent of :func:`train_with_reward` (loaded when one is trained at this
    budget or larger, else trained) and its evaluation on ``n_episodes`` (default ``eval_episodes(budget)``)
    fixed variations, read from the evaluation cache when valid (a shipped agent's cache is only read,
    yours is also written). Returns ``(model, episodes)``."""
    budget = resolve_budget(budget)
    n = CONFIG.eval_episodes(budget) if n_episodes is None else int(n_episodes)
    model = train_with_reward(reward, scenario, seed, budget)
    rec = find_pretrained(CHAPTER, custom_agent_name(reward, scenario, seed))
    env = USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation())
    return model, cached_episodes(rec, env, n, model=model, write=rec.source == "user")


def _evaluate_row(scenario: str, name: str, agent: str, disturbed: bool, seed: int, n: int,
                  ppo: str = DEFAULT_PPO, budget: str = "quick") -> pd.DataFrame:
    """One row of a Table 2-4: load one pretrained agent and evaluate it (a joblib task)."""
    import torch

    torch.set_num_threads(1)
    model = load_agent(scenario, agent, seed, ppo, budget)
    ep = evaluate(model, scenario, reward_for(agent), n, disturbance=disturbed)
    ep.attrs = {}
    return ep[list(EPISODE_COLUMNS)]


def evaluate_grid(scenario: str, seeds: Sequence[int], budget: str, progress: bool = True, keep_paths: int = 0,
                  agents: Sequence[str] | None = None, n_jobs: int = 1, cache: str = "update",
                  ppo: str = DEFAULT_PPO, with_disturbance: bool = True) -> pd.DataFrame:
    """Evaluate the pretrained grid of ``scenario`` plus its D1 (trained agent, disturbed sea) and
    D2 rows on ``eval_episodes(budget)`` fixed variations. ``agents=None``: every grid agent that is
    trained for the seed (a partly trained grid gives a partial table; :func:`run` says which are missing).

    ``cache``: ``"update"`` reads the evaluation cache (:func:`cached_episodes`), computes what is
    missing and stores it (shipped agents' results into ``data/pretrained/ch04``: ``navlab run``);
    ``"read"`` stores only your own agents' results (``results/pretrained/ch04``, what a notebook
    does); ``"off"`` recomputes everything. Seeds without a D2 agent get no D rows
    (``with_disturbance=False``: none at all).

    Returns the per-episode frame (:func:`evaluate` columns plus ``name`` and ``seed``); with
    ``keep_paths=k`` the trajectories of the first k episodes of each agent of the first seed
    are recomputed into ``frame.attrs["paths"][name]``. ``n_jobs > 1`` evaluates missing agents
    in parallel local processes.
    """
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    if cache not in ("update", "read", "off"):
        raise ValueError(f"cache must be 'update', 'read' or 'off', got {cache!r}")
    budget = resolve_budget(budget)
    n = CONFIG.eval_episodes(budget)
    d = DISTURBED_AGENT[scenario]
    tasks = []
    for seed in seeds:
        have = list(agents) if agents is not None else [
            a for a in grid_names() if find_pretrained(CHAPTER, agent_file_name(scenario, a, seed, ppo, budget)) is not None]
        rows = [(a, a, False) for a in have]
        if with_disturbance and find_pretrained(CHAPTER, agent_file_name(scenario, f"{d}_D2", seed, ppo, budget)) is not None:
            rows += [(f"{d}_D1", d, True), (f"{d}_D2", f"{d}_D2", True)]
        tasks += [(name, agent, dist, seed) for name, agent, dist in rows]
    frames: dict[int, pd.DataFrame] = {}
    missing: list[int] = []
    records = {}
    for i, (name, agent, dist, seed) in enumerate(tasks):
        rec = find_pretrained(CHAPTER, agent_file_name(scenario, agent, seed, ppo, budget))
        if rec is None:
            load_agent(scenario, agent, seed, ppo, budget)  # raises FileNotFoundError naming the command
        records[i] = rec
        if cache != "off":
            env = env_params(scenario, agent, disturbance=dist)
            hit = _read_cache(cache_path(rec.source, n)).get(evaluation_key(rec, env, n))
            if hit is not None:
                frames[i] = _columns_to_frame(hit)
                continue
        missing.append(i)
    bar = tqdm(total=len(missing), desc=f"{scenario}: evaluate agents", disable=not progress or not missing, leave=False)
    jobs = [(scenario, tasks[i][0], tasks[i][1], tasks[i][2], tasks[i][3], n, ppo, budget) for i in missing]
    if n_jobs == 1 or len(jobs) <= 1:
        results = []
        for t in jobs:
            results.append(_evaluate_row(*t))
            bar.update(1)
    else:
        results = []
        for r in Parallel(n_jobs=n_jobs, return_as="generator")(delayed(_evaluate_row)(*t) for t in jobs):
            results.append(r)
            bar.update(1)
    bar.close()
    writes: dict[Path, dict] = {}
    for i, ep in zip(missing, results):
        frames[i] = ep
        rec = records[i]
        if cache == "off" or (rec.source == "shipped" and cache == "read"):
            continue
        env = env_params(scenario, tasks[i][1], disturbance=tasks[i][2])
        writes.setdefault(cache_path(rec.source, n), {})[evaluation_key(rec, env, n)] = _frame_to_columns(ep)
    for path, entries in writes.items():
        _write_cache_entries(path, entries)
    parts = []
    for i, (name, agent, dist, seed) in enumerate(tasks):
        ep = frames[i].copy()
        ep.insert(0, "seed", seed)
        ep.insert(0, "name", name)
        parts.append(ep)
    out = pd.concat(parts, ignore_index=True)
    out.attrs["paths"] = {}
    if keep_paths:
        for name, agent, dist, seed in tasks:
            if seed == seeds[0]:
                out.attrs["paths"][name] = trajectories(scenario, agent, seed, keep_paths, dist, ppo, budget)
    return out


def trajectories(scenario: str, agent: str, seed: int = 0, n_episodes: int = 4, disturbed: bool = False,
                 ppo: str = DEFAULT_PPO, budget: str = "quick") -> list[dict]:
    """The recorded first ``n_episodes`` evaluation episodes of a pretrained agent of the set of
    ``budget`` (:meth:`USVEnv.episode_record` each), for the trajectory figures."""
    model = load_agent(scenario, agent, seed, ppo, budget)
    return evaluate(model, scenario, reward_for(agent), n_episodes, disturbance=disturbed,
                    keep_paths=n_episodes).attrs["paths"]


# ------------------------------------------------------------------ training curves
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


PAPER_TABLE = {"CA1": "table2", "CA2": "table3", "CA3": "table4"}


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


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        n_jobs: int = 1, cache: str = "update") -> ExperimentResult:
    """Evaluate the pretrained agents of every scenario; Tables 2-4 beside the paper's, figures,
    and the paper's findings judged on our episodes (``result.claims``).

    Each scenario uses the seeds of ``seeds`` (default: every seed) for which agents of it are
    trained — with the reproduction set, CA1 over seeds 0-2 and CA2/CA3 over seed 0; a scenario
    without agents is skipped (``extra["skipped"]``), missing agents are listed in ``extra["missing"]``. Evaluations come from
    the evaluation cache where it is valid (``cache``, see :func:`evaluate_grid`); ``navlab run``
    updates it, a notebook passes ``cache="read"``.

    Tables: ``<scenario>_episodes`` (one row per episode), ``<tableN>_<scenario>_vs_paper`` and, when
    the tuned CA1 agents exist, ``CA1_ppo_sensitivity``; ``extra["<scenario>_paths"]``: trajectories
    of the first 4 episodes of the agent the paper draws; ``extra["seeds"]``: the seeds per scenario.
    """
    from navlab.plotting import ch04 as plots

    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else default_seeds(budget)
    result = ExperimentResult(CHAPTER, budget, list(seeds))
    episodes: dict[str, pd.DataFrame] = {}
    result.extra["seeds"] = {}
    shown = {"CA1": "C_1_3", "CA2": "C_1_3", "CA3": "C_1_1"}  # the agents of Figs. 7, 9, 12
    for scenario in SCENARIOS:
        sc_seeds = scenario_seeds(scenario, seeds, budget=budget)
        if not sc_seeds:
            result.extra.setdefault("skipped", []).append(scenario)
            continue
        result.extra["seeds"][scenario] = sc_seeds
        result.extra.setdefault("missing", {})[scenario] = missing_agents(scenario, sc_seeds, budget=budget)
        ep = evaluate_grid(scenario, sc_seeds, budget, progress=progress, n_jobs=n_jobs, cache=cache)
        episodes[scenario] = ep
        ep.attrs = {}
        who = shown[scenario] if shown[scenario] in set(ep["name"]) else str(ep["name"].iloc[0])
        paths = {who: trajectories(scenario, who, int(ep.loc[ep["name"] == who, "seed"].iloc[0]), 4, budget=budget)}
        result.tables[f"{scenario}_episodes"] = ep
        result.tables[f"{PAPER_TABLE[scenario]}_{scenario}_vs_paper"] = compact_comparison(scenario, ep, budget, sc_seeds)
        result.figures[f"{scenario}_boxplots"] = plots.boxplots(ep, title=f"{scenario} ({budget}, ours)")
        result.figures[f"{scenario}_speed_clearance"] = plots.speed_clearance(summarise(ep), title=f"{scenario} ({budget}, ours)")
        result.figures[f"{scenario}_trajectories"] = plots.trajectories(paths[who],
                                                                        title=f"{scenario}: reward along the path (ours)")
        if scenario != "CA1":
            result.figures[f"{scenario}_ttc_pet"] = plots.ttc_pet(ep, title=f"{scenario} ({budget}, ours)")
        result.extra[f"{scenario}_paths"] = paths
    if not episodes:
        raise FileNotFoundError(f"no pretrained ch04 agents for seeds {seeds}; train them with "
                                f"`navlab train ch04 --budget {budget}`")
    if "CA1" not in episodes:
        result.claims = claims(episodes)
        return result
    curves = training_curves("CA1", seeds=result.extra["seeds"]["CA1"], budget=budget)
    result.tables["CA1_training_curves"] = curves
    result.figures["CA1_training_curves"] = plots.training_curves(
        curves, title=f"CA1: PPO training curves on validation variations ({budget}, ours)")
    primary = result.extra["seeds"]["CA1"][0]
    tuned_names = [agent_file_name("CA1", a, primary, "tuned", budget) for a in grid_names()]
    if all(find_pretrained(CHAPTER, n) is not None for n in tuned_names):
        ep_t = evaluate_grid("CA1", [primary], budget, progress=progress, n_jobs=n_jobs, cache=cache, ppo="tuned",
                             with_disturbance=False)
        ep_t.attrs = {}
        result.tables["CA1_tuned_episodes"] = ep_t
        base = episodes["CA1"][episodes["CA1"]["seed"] == primary]
        result.tables["CA1_ppo_sensitivity"] = sensitivity_table(base, ep_t)
    result.claims = claims(episodes)
    return result


def default_seeds(budget: str) -> list[int]:
    """Every seed with trained CA1 agents in the set of ``budget`` (``[0]`` when none is trained yet)."""
    return scenario_seeds("CA1", budget=budget) or [0]


# ------------------------------------------------------------------ the widgets' computation
def reward_field(gamma_oa: float, gamma_tc: float, delta: float = 5.0, beta: float = 25.0,
                 scenario: str = "CA1", course_deg: float | None = None, layout_seed: int = 3,
                 resolution: int = 81) -> dict:
    """The reward R_TC + R_OA (Eqs. 10, 11) over the map of one scenario variation.

    Args:
        gamma_oa, gamma_tc, delta, beta: the weights (validated by :class:`~navlab.envs.usv.RewardConfig`).
        scenario: "CA1" | "CA2" | "CA3" (dynamic obstacles are frozen at their start positions).
        course_deg: the WAM-V's course over ground in degrees (world frame); ``None`` means the
            start->target direction.
        layout_seed: which scenario variation (buoy placement) to draw.
        resolution: grid points per axis.

    Returns:
        dict with ``x, y`` (1-D, m), ``reward, target_course, obstacle_avoidance`` (2-D, per step),
        ``obstacles`` (k, 2), ``target``, ``start``, ``title``.
    """
    cfg = RewardConfig(gamma_oa=gamma_oa, gamma_tc=gamma_tc, delta=delta, beta=beta)
    if resolution < 5:
        raise ValueError(f"resolution must be >= 5 grid points, got {resolution}")
    sc = scenario_config(scenario)
    lay = sample_layout(sc, np.random.default_rng(layout_seed))
    obstacles = np.vstack([lay.buoys, lay.vessel_pos]).reshape(-1, 2)
    half = min(sc.workspace_radius, 110.0)
    x = np.linspace(-half, half, resolution)
    y = np.linspace(-half, half, resolution)
    X, Y = np.meshgrid(x, y)
    course = np.arctan2(*(lay.target - lay.start)[::-1]) if course_deg is None else np.deg2rad(course_deg)
    bearing = np.arctan2(lay.target[1] - Y, lay.target[0] - X)
    chi = course - bearing
    d = np.hypot(X[..., None] - obstacles[:, 0], Y[..., None] - obstacles[:, 1])
    terms = reward_terms(chi, d, cfg)
    total = terms.target_course + terms.obstacle_avoidance
    outside = np.hypot(X, Y) > sc.workspace_radius
    total = np.where(outside, np.nan, total)
    return {"x": x, "y": y, "reward": total, "target_course": terms.target_course,
            "obstacle_avoidance": terms.obstacle_avoidance, "obstacles": obstacles, "target": lay.target,
            "start": lay.start,
            "title": f"{scenario}: γ_OA={gamma_oa:g}, γ_TC={gamma_tc:g}, δ={delta:g}, β={beta:g}"}


def evaluate_side_by_side(names: Sequence[str], scenario: str = "CA1", n_episodes: int = 4, seed: int = 0
                          ) -> tuple[dict[str, list[dict]], pd.DataFrame]:
    """Pretrained agents (user-trained first, else shipped) evaluated on the same ``n_episodes``
    evaluation variations of ``scenario``.

    Returns ``(paths, metrics)``: per agent the recorded episodes (``evaluate``'s
    ``keep_paths``), and :func:`navlab.experiments.summarise`'s table (outcome percentages,
    mean velocity and minimum distance per agent).
    """
    names = list(names)
    if not names:
        raise ValueError("pick at least one agent, e.g. ['C_1_1', 'C_3_1']")
    if n_episodes < 1:
        raise ValueError("n_episodes must be >= 1")
    frames, recs = [], {}
    for n in names:
        model = load_agent(scenario, n, seed)
        ep = evaluate(model, scenario, reward_for(n), n_episodes, keep_paths=n_episodes)
        recs[n] = ep.attrs["paths"]
        ep.attrs = {}
        ep.insert(0, "seed", seed)
        ep.insert(0, "name", n)
        frames.append(ep)
    return recs, summarise(pd.concat(frames, ignore_index=True))


# ------------------------------------------------------------------ the paper's findings
#: §3.2's claim on CA2, worded as the paper words it ("most"), and what Table 3 shows
CA2_MOST_98 = ("CA2: most grid agents reach the target in more than 98 % of episodes (§3.2: 'most achieving "
               "target-reaching rates above 98%'; Table 3: all nine ≥ 98 %)")


def _counts(ep: pd.DataFrame, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",)) -> tuple[int, int]:
    """(episodes of agents ``names`` whose outcome is one of ``outcomes``, all their episodes)."""
    g = ep[ep["name"].isin(list(names))]
    return int(g["outcome"].isin(list(outcomes)).sum()), len(g)


def _per_seed_rates(ep: pd.DataFrame, names: Sequence[str], outcomes: Sequence[str]) -> list[float]:
    g = ep[ep["name"].isin(list(names))]
    return [float(s["outcome"].isin(list(outcomes)).mean()) for _, s in g.groupby("seed")]


def _paper_counts(scenario: str, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",),
                  n: int = 200) -> tuple[int, int]:
    """The same counts from the paper's percentages (200 evaluation episodes per agent)."""
    from navlab.papers import table

    paper = table(STUDY, PAPER_TABLE[scenario]).set_index("name")
    k = sum(round(float(paper.loc[name, list(outcomes)].sum()) * n / 100) for name in names)
    return int(k), n * len(names)


def _paper_rate(scenario: str, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",)) -> float:
    """The paper's rate of ``outcomes`` over agents ``names`` (a fraction, from its table; :func:`_paper_counts`)."""
    k, n = _paper_counts(scenario, names, outcomes)
    return k / n


def _rate_claim(ep: pd.DataFrame, names_a: Sequence[str], names_b: Sequence[str], outcomes_a: Sequence[str],
                outcomes_b: Sequence[str] | None = None, labels: Sequence[str] = ("A", "B"),
                paper: tuple[float, float] | None = None) -> C.Decision:
    """``A``'s rate of ``outcomes_a`` above ``B``'s rate of ``outcomes_b`` (default the same outcomes).

    One seed: :func:`navlab.claims.rate_greater` on the pooled episodes (Wilson 95 % intervals). Two
    or more seeds: that rule AND :func:`navlab.claims.greater` on the per-seed rates must agree (a
    difference inside the spread over seeds is not a yes). ``paper``: the paper's own two rates (fractions,
    :func:`_paper_rate`), so that overlapping intervals say *underpowered* (fewer episodes than
    :func:`navlab.claims.required_n` at the paper's rates) or *inside the noise* (enough of them)."""
    outcomes_b = outcomes_a if outcomes_b is None else outcomes_b
    ka, na = _counts(ep, names_a, outcomes_a)
    kb, nb = _counts(ep, names_b, outcomes_b)
    pooled = C.rate_greater(ka, na, kb, nb, names=labels, paper=paper)
    if ep["seed"].nunique() < 2:
        return pooled
    per = C.greater(_per_seed_rates(ep, names_a, outcomes_a), _per_seed_rates(ep, names_b, outcomes_b), names=labels)
    return _both(pooled, per)


def _both(pooled: C.Decision, per_seed: C.Decision) -> C.Decision:
    return C.agree({"pooled": pooled, "over seeds": per_seed},
                   rule="pooled Wilson 95 % intervals and the spread over seeds must agree")


def _row_means(ep: pd.DataFrame, metric: str) -> dict[str, list[float]]:
    """Per γ_OA row (C_1_*, C_2_*, C_3_*) the means of ``metric`` over successful episodes, one
    value per (agent, seed): the replicates of the trend claims."""
    ok = ep[ep["outcome"] == "target_reached"]
    by = ok.groupby(["name", "seed"])[metric].mean()
    out: dict[str, list[float]] = {i: [] for i in "123"}
    for (name, _), v in by.items():
        if name in grid_names():
            out[name.split("_")[1]].append(float(v))
    return out


def speed_clearance_correlation(ep: pd.DataFrame) -> list[float]:
    """Per seed, the Spearman rank correlation across the grid agents between mean minimum distance and
    mean velocity (successful episodes; agents with at least 5 successes). Fig. 8b's trade-off is a
    negative value."""
    from scipy.stats import spearmanr

    ok = ep[(ep["outcome"] == "target_reached") & ep["name"].isin(grid_names())]
    values = []
    for _, g in ok.groupby("seed"):
        agg = g.groupby("name").agg(d=("min_distance", "mean"), v=("mean_velocity", "mean"), k=("outcome", "size"))
        agg = agg[agg["k"] >= 5].dropna()
        if len(agg) >= 4:
            values.append(float(spearmanr(agg["d"], agg["v"]).statistic))
    return values


def claims(episodes: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The paper's headline findings judged on our episodes (schema of :mod:`navlab.claims`).

    Each claim is worded as the paper states it (§3.1-3.3, Tables 2-4, Figs. 8, 10, 13); the paper's
    column gives the same quantity computed from its tables. Rates are compared with Wilson 95 %
    intervals, and with several seeds the per-seed rates must also differ beyond their spread
    (:func:`_rate_claim`), so 5 % against 9 % over 200 episodes is not a "yes"; each rate comparison gets the
    paper's own two rates (:func:`_paper_rate`), so an undetermined one says *underpowered* or *inside the
    noise* (:func:`navlab.claims.required_n`). Trends over γ_OA compare the rows of the grid, each (agent,
    seed) being a replicate (:func:`navlab.claims.greater`), and a monotone trend must hold at every step
    (:func:`navlab.claims.every`). "Most CA2 agents above 98 %" is §3.2's own "most", a claim on most cases
    (:func:`navlab.claims.combine`).

    Args:
        episodes: scenario -> per-episode frame (columns of :func:`evaluate` plus ``name`` and
            ``seed``), e.g. the ``<scenario>_episodes`` tables of :func:`run`.
    """
    grid = grid_names()
    rows = []
    high, low = ("C_3_1", "C_3_2"), ("C_1_1", "C_1_2", "C_1_3")
    fail = ("collision", "step_limit", "exited_workspace")
    episodes = {s: (e if "seed" in e else e.assign(seed=0)) for s, e in episodes.items()}
    # a scenario without evaluated agents still gets its rows, each "undetermined" (no episodes)
    empty = pd.DataFrame({"name": pd.Series(dtype=str), "seed": pd.Series(dtype=int), "outcome": pd.Series(dtype=str),
                          "min_distance": pd.Series(dtype=float), "mean_velocity": pd.Series(dtype=float)})
    episodes = {s: episodes.get(s, empty) for s in SCENARIOS}
    if "CA1" in episodes:
        ep = episodes["CA1"]
        kh, nh = _counts(ep, high, fail)
        kl, nl = _counts(ep, low, fail)
        pkh, pnh = _paper_counts("CA1", high, fail)
        pkl, pnl = _paper_counts("CA1", low, fail)
        rows.append(C.claim(
            "CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*) (§3.1)",
            f"failure {100 * pkh / pnh:.1f} % vs {100 * pkl / pnl:.1f} % (Table 2)",
            f"failure {C.fmt_rate(kh, nh)} vs {C.fmt_rate(kl, nl)}",
            _rate_claim(ep, high, low, fail, labels=("C_3_1/C_3_2 failure", "C_1_* failure"),
                        paper=(pkh / pnh, pkl / pnl))))
        k_te, n_f = _counts(ep, high, ("step_limit", "exited_workspace"))
        k_col, _ = _counts(ep, high, ("collision",))
        p_te, p_n = _paper_counts("CA1", high, ("step_limit", "exited_workspace"))
        p_col, _ = _paper_counts("CA1", high, ("collision",))
        rows.append(C.claim(
            "CA1: those failures are time-outs and workspace exits, not collisions (§3.1)",
            f"time-out + exit {p_te} episodes, collision {p_col} (of 400, Table 2)",
            f"time-out + exit {k_te}, collision {k_col} (of {n_f})",
            _rate_claim(ep, high, high, ("step_limit", "exited_workspace"), ("collision",),
                        labels=("time-out + exit", "collision"),
                        paper=(p_te / p_n, p_col / p_n)) if k_te + k_col else
            C.undetermined("rule: shares among failures; no failure to classify")))
        k_ex, n_ex = _counts(ep, ["C_3_2"], ("exited_workspace",))
        pk_ex, pn_ex = _paper_counts("CA1", ["C_3_2"], ("exited_workspace",))
        per = _per_seed_rates(ep, ["C_3_2"], ("exited_workspace",))
        d_ex = C.rate_at_least(k_ex, n_ex, 0.5, name="C_3_2 exit rate")
        if len(per) >= 2:
            d_ex = _both(d_ex, C.above(per, 0.5, name="C_3_2 exit rate over seeds"))
        rows.append(C.claim(
            "CA1: C_3_2 frequently exits the workspace (§3.1; Table 2: in most episodes)",
            f"{100 * pk_ex / pn_ex:.1f} % (Table 2)", C.fmt_rate(k_ex, n_ex), d_ex))
        for metric, label, higher, unit in (("min_distance", "keeps a larger minimum distance", True, "m"),
                                             ("mean_velocity", "makes the agent slower", False, "m/s")):
            rows_ = _row_means(ep, metric)
            pairs = {f"γ_OA {a}→{b}": C.greater(rows_[j], rows_[i], names=(f"γ_OA={b}", f"γ_OA={a}"),
                                                higher_is_better=higher)
                     for (i, a), (j, b) in zip((("1", 0.1), ("2", 1)), (("2", 1), ("3", 5)))
                     if rows_[i] and rows_[j]}
            ours = ", ".join(f"γ_OA={[0.1, 1, 5][int(i) - 1]}: {C.fmt_spread(v)} {unit}" for i, v in rows_.items() if v)
            rows.append(C.claim(
                f"CA1: a larger γ_OA {label} (successful episodes; §3.1, Fig. 8a)",
                "trend of Fig. 8a (box plots; no numbers given)", ours or "no successful episode",
                # a monotone trend needs every step of γ_OA: one step the wrong way refutes it
                C.every(pairs, what="steps of γ_OA") if pairs else
                C.undetermined("rule: per-(agent, seed) means; fewer than two rows with successful episodes")))
        rho = speed_clearance_correlation(ep)
        rows.append(C.claim(
            "CA1: higher velocities go with smaller minimum distances across the agents (§3.1, Fig. 8b)",
            "trend of Fig. 8b (scatter; no numbers given)",
            f"Spearman ρ(distance, velocity) per seed: {C.fmt_spread(rho)}" if rho else "too few successful agents",
            C.below(rho, 0.0, name="Spearman ρ per seed") if len(rho) >= 2 else
            C.undetermined(f"rule: Spearman ρ per seed below 0 beyond its spread, at least 2 seeds; "
                           f"{len(rho)} seed(s) with 4 or more successful agents")))
    if "CA1" in episodes and "CA2" in episodes:
        # the same agents on both sides (the whole grid when both are complete), seeds pooled
        both = [g for g in grid if g in set(episodes["CA1"]["name"]) and g in set(episodes["CA2"]["name"])]
        k1, n1 = _counts(episodes["CA1"], both)
        k2, n2 = _counts(episodes["CA2"], both)
        p1, pn1 = _paper_counts("CA1", grid)
        p2, pn2 = _paper_counts("CA2", grid)
        # the paper's rates over the same agents as ours, for the power of the comparison
        paper_same = (_paper_rate("CA2", both), _paper_rate("CA1", both)) if both else None
        which = "" if len(both) == len(grid) else f" (only {', '.join(both) or 'no agent'} trained in both)"
        rows.append(C.claim("CA2 is easier than CA1: dynamic obstacles are avoided more effectively than static "
                            "ones (success over the whole grid, §3.2)",
                            f"CA2 {100 * p2 / pn2:.1f} %, CA1 {100 * p1 / pn1:.1f} % (Tables 2-3)",
                            f"CA2 {C.fmt_rate(k2, n2)}, CA1 {C.fmt_rate(k1, n1)}{which}",
                            C.rate_greater(k2, n2, k1, n1, names=("CA2", "CA1"), paper=paper_same)))
    if "CA2" in episodes:
        from navlab.papers import table

        ep2 = episodes["CA2"]
        per = {n: _counts(ep2, [n]) for n in grid}
        paper2 = table(STUDY, "table3").set_index("name")
        # §3.2 claims "most" agents above 98 % ("Across all parameterizations, the agents demonstrate high
        # reliability, with most achieving target-reaching rates above 98% without disturbances"), not all
        # nine (although Table 3 has all nine at >= 98.5 %): a claim on most cases, so combine(), not every().
        # It is a claim about the nine agents: any agent without episodes leaves it undetermined (combine()
        # alone would call one evaluated agent at 100 % a "yes", or 1 yes + 8 missing a "partly")
        missing = [n for n, (_, n_) in per.items() if not n_]
        agents98 = C.combine({n: C.rate_at_least(k, n_, 0.98, name=n) for n, (k, n_) in per.items()}, what="agents")
        if missing:
            agents98 = C.undetermined(f"rule: most of the nine grid agents at least 98 % with its Wilson 95 % interval; "
                                      f"{len(missing)}/{len(grid)} agents without episodes ({', '.join(missing)}); "
                                      f"{agents98.evidence}")
        rows.append(C.claim(CA2_MOST_98,
                            f"lowest {paper2.loc[grid, 'target_reached'].min():.1f} % (Table 3)",
                            (f"lowest {min(100 * k / n for k, n in per.values() if n):.1f} %"
                             f"{f' ({len(grid) - len(missing)} of {len(grid)} agents)' if missing else ''}"
                             if len(missing) < len(grid) else "not evaluated"),
                            agents98))
    if "CA3" in episodes:
        ep3 = episodes["CA3"]
        k_col, n3 = _counts(ep3, grid, ("collision",))
        k_te, _ = _counts(ep3, grid, ("step_limit", "exited_workspace"))
        p_col, p_n = _paper_counts("CA3", grid, ("collision",))
        p_te, _ = _paper_counts("CA3", grid, ("step_limit", "exited_workspace"))
        rows.append(C.claim("CA3: the primary failure mode is collision, not time-outs or workspace exits (§3.3)",
                            f"collision {p_col}, time-out + exit {p_te} episodes (of 1800, Table 4)",
                            f"collision {k_col}, time-out + exit {k_te} (of {n3})",
                            _rate_claim(ep3, grid, grid, ("collision",), ("step_limit", "exited_workspace"),
                                        labels=("collision", "time-out + exit"),
                                        paper=(p_col / p_n, p_te / p_n))
                            if k_col + k_te else
                            C.undetermined("rule: shares among failures; no failure to classify")))
    for s, d in DISTURBED_AGENT.items():
        if s in episodes:
            k1, n1 = _counts(episodes[s], [f"{d}_D1"])
            k2, n2 = _counts(episodes[s], [f"{d}_D2"])
            p1, pn1 = _paper_counts(s, [f"{d}_D1"])
            p2, pn2 = _paper_counts(s, [f"{d}_D2"])
            note = {"CA1": "; the paper: 'the gains in success rate are rather small'", "CA2": "", "CA3": ""}[s]
            rows.append(C.claim(f"{s}: D2 retraining raises success under disturbance above D1 ({d})",
                                f"D1 {p1 / 2:.1f} %, D2 {p2 / 2:.1f} % (Table {PAPER_TABLE[s][-1]}{note})",
                                f"D1 {C.fmt_rate(k1, n1)}, D2 {C.fmt_rate(k2, n2)}",
                                C.rate_greater(k2, n2, k1, n1, names=("D2", "D1"), paper=(p2 / pn2, p1 / pn1))))
    return C.claims_table(rows)


# ------------------------------------------------------------------ the sweep
SWEEP_OPTIONS = {
    "replicates": "extra seeds that get the CA1 grid (default 1,2; empty: none)",
    "tuned": "1 (default): also the CA1 grid of the first seed with the kit's earlier PPO tuning; 0: not",
    "agents": "comma-separated C_i_j names (default: the 3x3 grid)",
    "scenarios": "comma-separated scenarios (default: CA1,CA2,CA3)",
    "ship": "1: save every agent as a shipped pretrained agent (data/pretrained/ch04); 0 (default): result files only",
}


def _flag(options: dict[str, str], key: str, default: bool) -> bool:
    value = options.get(key)
    if value is None or value == "":
        return default
    if value not in ("0", "1"):
        raise ValueError(f"sweep option {key} must be 0 or 1, got {value!r}")
    return value == "1"


def sweep_runs(budget: str, seeds: Sequence[int], options: dict[str, str]) -> list[SweepRun]:
    """The runs of ``navlab sweep ch04``: :func:`training_plan` (the first of ``seeds`` is the primary
    seed; ``replicates``, default ``1,2``, and the other seeds get the CA1 grid). With the defaults,
    ``navlab sweep ch04 --budget full --n-jobs 2`` is issue #12's full set: the whole grid plus D2 for
    seed 0, the CA1 grid for seeds 1-2 and the CA1 grid for seed 0 with the tuned PPO settings
    (54 runs, 57 agents). One run per job; its id is the agent's name plus the budget."""
    budget = resolve_budget(budget)
    scenarios = options.get("scenarios") or ",".join(SCENARIOS)
    agents = options["agents"].split(",") if options.get("agents") else None
    reps = options.get("replicates", "1,2")
    try:
        replicates = [int(x) for x in reps.split(",") if x.strip() != ""]
    except ValueError as err:
        raise ValueError(f"sweep option replicates must be comma-separated seeds, got {reps!r}") from err
    jobs = training_plan(list(seeds), scenarios.split(","), agents, tuned=_flag(options, "tuned", True),
                         replicates=replicates, budget=budget)
    ship = _flag(options, "ship", False)
    all_seeds = list(dict.fromkeys([int(seeds[0])] + [int(x) for x in list(seeds[1:]) + replicates]))
    # the records name the `navlab train` command that reproduces the same agents one by one, and the sweep that ran them
    train_cmd = f"navlab train ch04 --budget {budget} --seed {','.join(map(str, all_seeds))} --ship"
    run_by = "navlab sweep ch04 --budget {} --seeds {} {}".format(
        budget, ",".join(map(str, seeds)), " ".join(f"--set {k}={v}" for k, v in sorted(options.items()))).strip()
    return [SweepRun(f"{j.run_id}_{budget}", {"scenario": j.scenario, "agent": j.agent, "seed": j.seed, "ppo": j.ppo,
                                              "d2": j.d2, "budget": budget, "ship": ship, "command": train_cmd,
                                              "run_by": run_by}) for j in jobs]


def sweep_run_one(params: dict) -> dict:
    """One sweep run: train one PPO agent (and its D2 continuation), evaluate it on the scenario's
    fixed variations; with ``ship`` also save it (and its evaluation) as a shipped pretrained agent.
    The result holds per agent the training curve, the record's extra and the episodes."""
    budget = params["budget"]
    job = TrainJob(params["scenario"], params["agent"], int(params["seed"]), params.get("ppo", DEFAULT_PPO),
                   bool(params.get("d2", False)), agent_set(budget))
    t0 = time.perf_counter()
    command = params.get("command") or f"navlab train ch04 --budget {budget} --seed {job.seed} --ship"
    _, payload = train_job(job, budget, command, ship=bool(params.get("ship", False)), save=bool(params.get("ship")),
                           run_by=params.get("run_by"))
    first = payload[job.name]
    return {"train_seconds": first["extra"]["train_seconds"], "seconds": time.perf_counter() - t0,
            "episodes": first["episodes"], "agents": payload}


def sweep_episodes(results: list[dict]) -> pd.DataFrame:
    """Finished sweep runs as one per-episode frame (:func:`evaluate` columns plus ``name`` (the
    table row: ``C_2_1``, ``C_2_1_D1``, ``C_2_1_D2``), ``agent, scenario, seed, ppo, budget``)."""
    frames = []
    for r in results:
        p = r["params"]
        agents = r["result"].get("agents") or {agent_file_name(p["scenario"], p["agent"], p["seed"], p.get("ppo", DEFAULT_PPO),
                                                               p["budget"]):
                                               {"episodes": r["result"]["episodes"]}}
        for file_name, data in agents.items():
            frame = pd.DataFrame(data["episodes"])
            for k, v in p.items():
                frame[k] = v
            suffix = next((d for d in ("_D1", "_D2") if f"{d}_" in file_name), "")
            frame["name"] = p["agent"] + suffix
            frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


SWEEP = Sweep(runs=sweep_runs, run_one=sweep_run_one, options=SWEEP_OPTIONS, summarise=sweep_episodes)


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="PPO reward-weight trade-offs for USV collision avoidance (CA1-CA3, Tables 2-4)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=train,
    sweep=SWEEP,
    key_figures=("CA1_speed_clearance", "CA1_boxplots", "CA1_training_curves", "CA2_ttc_pet"),
    agent_quality=agent_success,
)


# --------------------------------------------------------------------------- PPO on a fixed batch
# (notebook section 2b, Exercises 4 and 5: the student's GAE and clipped surrogate against SB3's own)
@dataclass
class PPOBatch:
    """One rollout of the chapter's PPO on CA1 and SB3's numbers on it.

    ``advantages`` (N,) GAE advantages SB3 computed (γ = ``gamma``, λ = ``gae_lambda``);
    ``log_prob_old`` (N,) log π_old(a|s) recorded while collecting; ``log_prob_new`` (N,) the same
    actions under the policy after a (seeded) change of its weights, as after some epochs of
    updates; ``clip_range`` ε; ``sb3_policy_loss`` and ``sb3_clip_fraction``: what SB3's
    ``PPO.train`` logged (``train/policy_gradient_loss``, ``train/clip_fraction``) for this batch in
    one minibatch, without advantage normalisation."""

    advantages: np.ndarray
    log_prob_old: np.ndarray
    log_prob_new: np.ndarray
    clip_range: float
    gamma: float
    gae_lambda: float
    sb3_policy_loss: float
    sb3_clip_fraction: float


def ppo_fixed_batch(seed: int = 0, n_steps: int = 256, perturbation: float = 0.1) -> PPOBatch:
    """Collect ``n_steps`` steps of the chapter's PPO (SB3's defaults, :data:`PPO_SETTINGS`; one minibatch, one epoch, no
    advantage normalisation) in CA1 with agent C_1_1's weights, change the policy's action head by
    seeded noise of scale ``perturbation`` (so that π_new ≠ π_old and some ratios leave [1 − ε, 1 + ε]),
    and let SB3's ``PPO.train`` compute its clipped surrogate on that batch."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    kw = {**ppo_setting(None).kwargs(), "n_steps": n_steps, "batch_size": n_steps, "n_epochs": 1,
          "normalize_advantage": False}
    env = USVEnv(env_params("CA1", "C_1_1"))
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kw)
    buf = model.rollout_buffer
    _, callback = model._setup_learn(n_steps, callback=None)
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, buf, n_rollout_steps=n_steps)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.policy.action_net.parameters():
            p.add_(perturbation * torch.randn(p.shape, generator=gen))
        obs = torch.as_tensor(buf.observations.reshape(n_steps, -1))
        acts = torch.as_tensor(buf.actions.reshape(n_steps, -1))
        _, log_prob_new, _ = model.policy.evaluate_actions(obs, acts)
    batch = PPOBatch(buf.advantages.reshape(-1).copy(), buf.log_probs.reshape(-1).copy(),
                     log_prob_new.numpy().reshape(-1), float(model.clip_range(1.0)), float(model.gamma),
                     float(model.gae_lambda), float("nan"), float("nan"))
    model.train()
    batch.sb3_policy_loss = float(model.logger.name_to_value["train/policy_gradient_loss"])
    batch.sb3_clip_fraction = float(model.logger.name_to_value["train/clip_fraction"])
    return batch


def sb3_gae(rewards: np.ndarray, values: np.ndarray, episode_starts: np.ndarray, last_values: np.ndarray,
            last_dones: np.ndarray, gamma: float, gae_lambda: float) -> tuple[np.ndarray, np.ndarray]:
    """SB3's own ``RolloutBuffer.compute_returns_and_advantage`` on given arrays ((T, n_envs) each,
    ``last_values``/``last_dones`` (n_envs,)): returns ``(advantages, returns)`` (the reference the
    GAE exercise is checked against)."""
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.buffers import RolloutBuffer

    T, n_envs = np.shape(rewards)
    buf = RolloutBuffer(T, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), device="cpu",
                        gamma=gamma, gae_lambda=gae_lambda, n_envs=n_envs)
    buf.rewards[:] = rewards
    buf.values[:] = values
    buf.episode_starts[:] = episode_starts
    buf.pos, buf.full = T, True
    buf.compute_returns_and_advantage(torch.as_tensor(np.asarray(last_values, dtype=np.float32)),
                                      np.asarray(last_dones, dtype=np.float32))
    return buf.advantages.copy(), buf.returns.copy()


# --------------------------------------------------------------------------- reward panel: returns of scripted paths
#: Lateral offsets (m) of the scripted paths of :func:`scripted_returns` at the midpoint (0: straight).
SCRIPTED_OFFSETS = (0.0, 15.0, 30.0, 50.0)


def scripted_returns(gamma_oa: float, gamma_tc: float, delta: float = 5.0, beta: float = 25.0,
                     scenario: str = "CA1", layout_seed: int = 3, speed: float = 1.5,
                     collision_distance: float = 3.0) -> pd.DataFrame:
    """The per-episode return (Eqs. 9–12) of a few scripted paths from start to target under the
    given weights, on the layout :func:`reward_field` draws (obstacles frozen at their start).

    Paths: the straight line and detours through a point offset sideways from the midpoint by
    :data:`SCRIPTED_OFFSETS` m (to the side with more room), flown at ``speed`` m/s, one reward per
    1 s step. A path that passes within ``collision_distance`` m of an obstacle ends there with the
    collision penalty −γ_TF; otherwise it ends at the target with +γ_TE. Columns: ``path, steps,
    min_distance_m, sum_R_TC, sum_R_OA, terminal, return, outcome``. A scripted path is not a policy:
    the read-out shows which routes the weights pay for, not what PPO would learn."""
    cfg = RewardConfig(gamma_oa=gamma_oa, gamma_tc=gamma_tc, delta=delta, beta=beta)
    if speed <= 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    sc = scenario_config(scenario)
    lay = sample_layout(sc, np.random.default_rng(layout_seed))
    obstacles = np.vstack([lay.buoys, lay.vessel_pos]).reshape(-1, 2)
    start, target = np.asarray(lay.start, float), np.asarray(lay.target, float)
    axis = (target - start) / np.linalg.norm(target - start)
    normal = np.array([-axis[1], axis[0]])
    mid = (start + target) / 2
    side = 1.0
    if len(obstacles):  # detour on the side with fewer obstacles near the middle
        side = -1.0 if np.sum((obstacles - mid) @ normal > 0) > np.sum((obstacles - mid) @ normal < 0) else 1.0
    rows = []
    for off in SCRIPTED_OFFSETS:
        wps = np.array([start, mid + side * off * normal, target]) if off else np.array([start, target])
        seg = np.diff(wps, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        s = np.arange(speed, cum[-1] + speed, speed).clip(max=cum[-1])
        pts = np.column_stack([np.interp(s, cum, wps[:, 0]), np.interp(s, cum, wps[:, 1])])
        prev = np.vstack([start, pts[:-1]])
        vel = pts - prev
        course = np.arctan2(vel[:, 1], vel[:, 0])
        bearing = np.arctan2(target[1] - prev[:, 1], target[0] - prev[:, 0])
        d = (np.hypot(pts[:, None, 0] - obstacles[:, 0], pts[:, None, 1] - obstacles[:, 1])
             if len(obstacles) else np.full((len(pts), 1), np.inf))
        dmin = d.min(axis=1)
        hit = np.flatnonzero(dmin < collision_distance)
        n = int(hit[0]) + 1 if len(hit) else len(pts)
        outcome = "collision" if len(hit) else "target_reached"
        terms = reward_terms(course[:n] - bearing[:n], d[:n], cfg, speed=np.hypot(vel[:n, 0], vel[:n, 1]))  # 1 s steps
        terminal = reward_terms(0.0, [np.inf], cfg, outcome=outcome).terminal
        r_tc, r_oa = float(np.sum(terms.target_course)), float(np.sum(terms.obstacle_avoidance))
        rows.append({"path": "straight" if not off else f"detour {off:g} m", "steps": n,
                     "min_distance_m": float(dmin[:n].min()), "sum_R_TC": r_tc, "sum_R_OA": r_oa,
                     "terminal": float(terminal), "return": r_tc + r_oa + float(terminal), "outcome": outcome})
    return pd.DataFrame(rows)
