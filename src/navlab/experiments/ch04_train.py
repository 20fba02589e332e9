"""Chapter 04's training: PPO agents of the reproduction set, D2, Exercise 3's agent, the sweep.

* :func:`train_agent` trains SB3 PPO (SB3's defaults) on one scenario with one reward configuration
  ``C_i_j`` after an obstacle-free curriculum, recording a training curve on validation variations;
  :func:`continue_with_disturbance` is D2;
* :func:`training_plan` is the reproduction set; :func:`train` (``navlab train ch04``) and :data:`SWEEP`
  (``navlab sweep ch04``) work through it one agent at a time, resumable, storing each evaluation in the cache.

Entry points (``train``, the sweep) resolve the config once and pass the :class:`Ch04Config` down; leaf
functions (``train_agent``, ``continue_with_disturbance``) take the object only. The two functions notebook 04
calls with its budget name (``train_with_reward``, ``reward_episodes``) resolve it where they start
(:func:`~navlab.experiments.ch04_config.as_config`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from navlab.agents.sb3.callbacks import BestCheckpointCallback
from navlab.budget import agent_set, resolve_budget
from navlab.envs.usv import RewardConfig, USVEnv, USVParams, grid_names, scenario_config
from navlab.experiments.ch04_config import (CHAPTER, CONFIG, DEFAULT_PPO, DISTURBED_AGENT, QUALITY_EPISODES, SCENARIOS,
                                            VALIDATION_SEED, Ch04Config, PPOConfig, agent_file_name, as_config,
                                            chapter_allocation, custom_agent_name, env_params, exercise_reward,
                                            ppo_setting, quality_floor, resolve_config, reward_for)
from navlab.experiments.ch04_eval import (EPISODE_COLUMNS, _eval_params, _frame_to_columns, _read_cache,
                                          _store_evaluation, _success, _success_params, _write_cache_entries,
                                          cache_path, cached_episodes, evaluate, evaluation_key)
from navlab.pretrained import find_pretrained, get_or_train, list_pretrained, read_record, save_pretrained
from navlab.sweep import Sweep, SweepRun

def _require_config(cfg: Any) -> None:
    """Leaf functions take the config object: a budget name here means a caller skipped resolving it once."""
    if not isinstance(cfg, Ch04Config):
        raise TypeError(f"expected a Ch04Config (CONFIG(budget) or a test's small one), got {cfg!r}")


def build_ppo(env: USVEnv, seed: int, ppo: str | PPOConfig | None = None) -> Any:
    """The chapter's SB3 PPO on ``env`` (hyperparameters of :data:`PPO_SETTINGS` ``[ppo]``)."""
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ppo_setting(ppo).kwargs())


def train_agent(scenario: str, agent: str, seed: int, cfg: Ch04Config, progress: bool = False,
                ppo: str | PPOConfig | None = None) -> Any:
    """Train PPO for ``cfg.train_steps`` steps on ``scenario`` with the weights of ``agent``.

    ``cfg``: the chapter's config object (``CONFIG(budget)``, or a test's small one), never a budget name. The
    first ``cfg.curriculum_episodes`` episodes have no obstacles (§2.2.4). Every
    ``cfg.eval_every`` steps the policy is scored on ``cfg.validation_episodes`` fixed
    validation variations (never the evaluation ones); ``model.navlab_eval_history`` holds
    ``[(timestep, success rate, mean return), ...]``. The final weights are kept (the paper
    describes no checkpoint selection).
    """
    from navlab.seeding import seed_everything

    _require_config(cfg)
    env = USVEnv(env_params(scenario, agent), curriculum_episodes=cfg.curriculum_episodes)
    seed_everything(seed, env)
    model = build_ppo(env, seed, ppo)
    curve = BestCheckpointCallback(lambda m: validation_score(m, scenario, agent, cfg), cfg.eval_every,
                                   restore_best=False)  # records the training curve; the final weights are kept
    model.learn(cfg.train_steps, progress_bar=False, callback=curve)
    model.navlab_eval_history = curve.history
    return model


def validation_score(model: Any, scenario: str, agent: str, cfg: Ch04Config, disturbance: bool = False
                     ) -> tuple[float, float]:
    """(success rate, mean return) on the scenario's fixed *validation* variations (not the evaluation ones)."""
    n = cfg.validation_episodes
    seeds = [VALIDATION_SEED + 1000 * SCENARIOS.index(scenario) + k for k in range(n)]
    ep = evaluate(model, scenario, reward_for(agent), n, seeds=seeds, disturbance=disturbance)
    return float((ep["outcome"] == "target_reached").mean()), float(ep["return"].mean())


def _train_with_reward(reward: RewardConfig, scenario: str, seed: int, cfg: Ch04Config) -> Any:
    from navlab.seeding import seed_everything

    env = USVEnv(USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation()),
                 curriculum_episodes=cfg.curriculum_episodes)
    seed_everything(seed, env)
    model = build_ppo(env, seed)
    model.learn(cfg.train_steps, progress_bar=False)
    return model


def train_with_reward(reward: RewardConfig, scenario: str = "CA1", seed: int = 0, budget: Ch04Config | str | None = None,
                      retrain: bool = False) -> Any:
    """The chapter's PPO trained with any reward weights (not only the Table 1 grid), as
    :func:`train_agent` does: ``cfg.train_steps`` steps after the obstacle-free curriculum (``budget``: a
    budget name, resolved here, or a :class:`Ch04Config`; notebook 04 passes its ``BUDGET``).

    Through :func:`navlab.pretrained.get_or_train`: an agent already trained with these weights,
    scenario and seed at this budget or a larger one (yours, else a shipped one, e.g. the
    Exercise 3 pair that ``navlab train ch04`` ships) is loaded instead of trained again; a newly
    trained one is saved in your folder (``results/pretrained/ch04``). ``retrain=True`` trains anyway.
    """
    cfg = as_config(budget)
    budget = cfg.budget
    params = USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation(cfg))
    name = custom_agent_name(reward, scenario, seed)

    def fit() -> tuple[Any, dict]:
        t0 = time.perf_counter()
        model = _train_with_reward(reward, scenario, seed, cfg)
        return model, {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": cfg.train_steps,
                       "ppo": asdict(ppo_setting(None)), "quality_floor": quality_floor(
                           _success_params(model, scenario, reward, False))}

    model, _ = get_or_train(CHAPTER, name, env_params=params.as_dict(), train_fn=fit, budget=budget, seed=seed,
                            command=f"navlab train ch04 --budget {budget} --seed {seed}", retrain=retrain)
    return model


def continue_with_disturbance(model: Any, scenario: str, agent: str, seed: int, cfg: Ch04Config) -> Any:
    """D2 (§3.1): continue training ``model`` for ``cfg.d2_episodes`` episodes with wind and waves."""
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    _require_config(cfg)
    env = USVEnv(env_params(scenario, agent, disturbance=True))
    env.reset(seed=seed + 10_000)
    model.set_env(env)
    episodes = cfg.d2_episodes
    model.learn(episodes * scenario_config(scenario).max_steps, reset_num_timesteps=False,
                callback=StopTrainingOnMaxEpisodes(max_episodes=episodes))
    return model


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


def train_job(job: TrainJob, cfg: Ch04Config, command: str, ship: bool = False, force: bool = False,
              save: bool = True, run_by: str | None = None) -> tuple[list[Path], dict]:
    """Train one job (and its D2 continuation) with ``cfg``, evaluate each agent on ``cfg.eval_episodes``
    fixed variations, and save it through :func:`navlab.pretrained.save_pretrained` (``ship``: into
    ``data/pretrained/ch04``) with its PPO setting, training curve and quality floor (from the first
    :data:`QUALITY_EPISODES` evaluation episodes); the evaluation goes into the evaluation cache
    beside it (:func:`cached_episodes`; also the smoke budget's first episodes, so a smoke run reads
    it too). Returns ``(paths, payload)``; ``payload`` holds per agent its ``extra`` record and
    evaluation episodes (what a sweep result file keeps)."""
    ppo = ppo_setting(job.ppo)
    paths: list[Path] = []
    payload: dict[str, Any] = {}
    n_eval = cfg.eval_episodes
    t0 = time.perf_counter()
    model = train_agent(job.scenario, job.agent, job.seed, cfg, ppo=ppo)
    extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": int(model.num_timesteps),
             "curriculum_episodes": cfg.curriculum_episodes, "ppo": asdict(ppo),
             # (timestep, validation success rate, mean return): the PPO training curve
             "eval_history": [list(h) for h in model.__dict__.pop("navlab_eval_history", [])]}
    if run_by:
        extra["run_by"] = run_by
    if job.d2:
        # save the undisturbed agent first: D2 continues training the same model object
        saved = _save_job_agent(job, (job.name, job.agent, False, extra), cfg, command, ship, force, save, model)
        paths += saved[0]
        payload.update(saved[1])
        # the D1 row: the undisturbed agent evaluated with wind and waves (cached under its own record)
        d1_env = env_params(job.scenario, job.agent, disturbance=True)
        d1 = _eval_params(model, d1_env, n_eval)
        if save:
            _store_evaluation(read_record(saved[0][0], "shipped" if ship else "user"), d1_env, d1, model)
        payload[job.name.replace(f"_s{job.seed}", f"_D1_s{job.seed}")] = {"extra": {}, "episodes": _frame_to_columns(d1)}
        t1 = time.perf_counter()
        model = continue_with_disturbance(model, job.scenario, job.agent, job.seed, cfg)
        extra_d2 = {**extra, "d2_episodes": cfg.d2_episodes, "d2_seconds": round(time.perf_counter() - t1, 1)}
        row = (job.d2_name, job.agent + "_D2", True, extra_d2)
    else:
        row = (job.name, job.agent, False, extra)
    saved = _save_job_agent(job, row, cfg, command, ship, force, save, model)
    return paths + saved[0], {**payload, **saved[1]}


def _eval_for_record(model: Any, scenario: str, agent: str, disturbed: bool, n_eval: int) -> pd.DataFrame:
    ep = evaluate(model, scenario, reward_for(agent), n_eval, disturbance=disturbed)
    ep.attrs = {}
    return ep[list(EPISODE_COLUMNS)]


def _save_job_agent(job: TrainJob, row: tuple, cfg: Ch04Config, command: str, ship: bool, force: bool, save: bool,
                    model: Any) -> tuple[list[Path], dict]:
    name, agent, disturbed, extra = row
    extra = dict(extra)
    n_eval = cfg.eval_episodes
    ep = _eval_for_record(model, job.scenario, agent, disturbed, n_eval)
    if n_eval >= QUALITY_EPISODES:  # the check episodes are the first evaluation variations
        success = float((ep["outcome"].iloc[:QUALITY_EPISODES] == "target_reached").mean())
    else:
        success = _success(model, job.scenario, agent, disturbed)
    extra["quality_floor"] = quality_floor(success)
    paths: list[Path] = []
    if save:
        params = env_params(job.scenario, agent, disturbance=disturbed)
        path = save_pretrained(model, CHAPTER, name, command=command, seed=job.seed, budget=cfg.budget,
                               env_params=params.as_dict(), extra=extra, ship=ship, force=force)
        paths.append(path)
        _store_evaluation(read_record(path, "shipped" if ship else "user"), params, ep, model)
    return paths, {name: {"extra": extra, "episodes": _frame_to_columns(ep)}}


def train(budget: str, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch04",
          ship: bool = False, force: bool = False, scenarios: Sequence[str] = SCENARIOS,
          agents: Sequence[str] | None = None, with_d2: bool = True, tuned: bool = True,
          exercise: bool = True, cfg: Ch04Config | None = None) -> list[Path]:
    """``navlab train ch04``: the reproduction set of :func:`training_plan` (the first of ``seeds``
    is the primary seed, the others get the CA1 grid), plus Exercise 3's agent (``exercise``).

    Every agent is saved through :func:`navlab.pretrained.save_pretrained` (``results/pretrained/ch04``,
    or ``data/pretrained/ch04`` with ``ship``), recording the command, seed, budget, env parameters,
    PPO setting, training curve and quality floor, and its evaluation is stored in the evaluation
    cache beside it (:func:`cached_episodes`). An agent already there at this budget is skipped
    (rerun = resume). The config is resolved here, once: ``CONFIG(budget)``, or ``cfg`` when given (a test's
    small config).
    """
    import torch
    from tqdm.auto import tqdm

    torch.set_num_threads(1)
    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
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
                               env_params(job.scenario, agent, disturbance=agent.endswith("_D2")), cfg)
            continue
        paths, _ = train_job(job, cfg, command, ship=ship, force=force)
        written += paths
    # Exercise 3's agent is a quick one (the notebook's classroom run loads it); a full run does not
    # retrain it, which would replace the shipped quick agent of the same name
    if exercise and "CA1" in scenarios and agent_set(budget) == "quick":
        reward = exercise_reward()
        name = custom_agent_name(reward, "CA1", int(seeds[0]))
        if not done(name):
            t0 = time.perf_counter()
            model = _train_with_reward(reward, "CA1", int(seeds[0]), cfg)
            params = USVParams(scenario="CA1", reward=reward, allocation=chapter_allocation())
            ep = _eval_params(model, params, cfg.eval_episodes)
            success = (float((ep["outcome"].iloc[:QUALITY_EPISODES] == "target_reached").mean())
                       if len(ep) >= QUALITY_EPISODES else _success_params(model, "CA1", reward, False))
            extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": int(model.num_timesteps),
                     "curriculum_episodes": cfg.curriculum_episodes, "ppo": asdict(ppo_setting(None)),
                     "purpose": "Exercise 3's untested pair (notebook 04)", "quality_floor": quality_floor(success)}
            path = save_pretrained(model, CHAPTER, name, command=command, seed=int(seeds[0]), budget=budget,
                                   env_params=params.as_dict(), extra=extra, ship=ship, force=force)
            _store_evaluation(read_record(path, source), params, ep, model)
            written.append(path)
        else:
            written.append(done(name))
            _ensure_cached(find_pretrained(CHAPTER, name, source),
                           USVParams(scenario="CA1", reward=reward, allocation=chapter_allocation()), cfg)
    return written


def _ensure_cached(record: Any, env: USVParams, cfg: Ch04Config) -> None:
    """Store the evaluations of a finished agent (``cfg.eval_episodes`` and smoke's) that the cache
    lacks (a ``navlab train`` rerun fills the cache)."""
    from navlab.pretrained import load_record_model

    model = None
    for n in dict.fromkeys([cfg.eval_episodes, CONFIG.smoke.eval_episodes]):
        if evaluation_key(record, env, n) not in _read_cache(cache_path(record.source, n)):
            model = model or load_record_model(record, env.as_dict())
            _write_cache_entries(cache_path(record.source, n),
                                 {evaluation_key(record, env, n): _frame_to_columns(_eval_params(model, env, n))})


def pretrained_seeds(scenarios: Sequence[str] = SCENARIOS, budget: str = "quick") -> list[int]:
    """Seeds for which the whole grid of every scenario in ``scenarios`` is available (user-trained or
    shipped) in the agent set of ``budget``, SB3-default agents only."""
    names = {r.name for r in list_pretrained(CHAPTER)}
    seeds = sorted({int(n.rsplit("_s", 1)[1]) for n in names if n.startswith("CA") and "_C_" in n
                    and n.rsplit("_s", 1)[1].isdigit()})
    return [s for s in seeds if all(agent_file_name(sc, a, s, budget=budget) in names
                                    for sc in scenarios for a in grid_names())]


def reward_episodes(reward: RewardConfig, scenario: str = "CA1", seed: int = 0, budget: Ch04Config | str | None = None,
                    n_episodes: int | None = None) -> tuple[Any, pd.DataFrame]:
    """Exercise 3's pipeline: the agent of :func:`train_with_reward` (loaded when one is trained at this
    budget or larger, else trained) and its evaluation on ``n_episodes`` (default ``cfg.eval_episodes``)
    fixed variations, read from the evaluation cache when valid (a shipped agent's cache is only read,
    yours is also written). Returns ``(model, episodes)``. Notebook 04 calls it with its ``BUDGET`` name, resolved
    here, once (:func:`as_config`); a :class:`Ch04Config` is taken as it is."""
    cfg = as_config(budget)
    n = cfg.eval_episodes if n_episodes is None else int(n_episodes)
    model = train_with_reward(reward, scenario, seed, cfg)
    rec = find_pretrained(CHAPTER, custom_agent_name(reward, scenario, seed))
    env = USVParams(scenario=scenario, reward=reward, allocation=chapter_allocation())
    return model, cached_episodes(rec, env, n, model=model, write=rec.source == "user")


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
    cfg = CONFIG(params["budget"])  # the run's config, resolved once
    budget = cfg.budget
    job = TrainJob(params["scenario"], params["agent"], int(params["seed"]), params.get("ppo", DEFAULT_PPO),
                   bool(params.get("d2", False)), agent_set(budget))
    t0 = time.perf_counter()
    command = params.get("command") or f"navlab train ch04 --budget {budget} --seed {job.seed} --ship"
    _, payload = train_job(job, cfg, command, ship=bool(params.get("ship", False)), save=bool(params.get("ship")),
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
