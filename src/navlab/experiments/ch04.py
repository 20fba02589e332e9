"""Chapter 04: PPO reward-weight trade-offs for USV collision avoidance (study 001, Tables 2-4).

Pipeline, top to bottom:

1. :func:`train_agent` trains SB3 PPO on one scenario with one reward configuration ``C_i_j``
   (Table 1), starting with ``curriculum_episodes`` obstacle-free episodes (§2.2.4).
2. :func:`continue_with_disturbance` is D2: the agent continues training with wind and waves.
3. :func:`evaluate` runs the scenario's fixed evaluation variations (the same seeds for every agent)
   and returns one row per episode: outcome, theoretical mean velocity, minimum obstacle distance,
   minimum TTC and PET against the dynamic obstacles.
4. :func:`train` (``navlab train ch04``) writes the 3x3 grid in CA1-CA3 plus the D2 agents to
   ``results/pretrained/ch04`` (``--ship``: ``data/pretrained/ch04``); :func:`run` evaluates them,
   puts Tables 2-4 beside the paper's and judges the paper's findings (:func:`claims`).
5. :data:`SWEEP` (``navlab sweep ch04``) trains and evaluates the grid x scenarios x seeds through
   the kit's resumable sweep engine (:mod:`navlab.sweep`), one result file per run.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from navlab import claims as C
from navlab.budget import PerBudget, resolve_budget
from navlab.envs.usv import RewardConfig, USVEnv, USVParams, grid_names, reward_terms, sample_layout, scenario_config
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.metrics import OUTCOME_LABELS, OUTCOMES, outcome_rates, pet, theoretical_mean_velocity, ttc
from navlab.agents.sb3.callbacks import BestCheckpointCallback
from navlab.pretrained import agent_name, find_pretrained, list_pretrained, load_pretrained, save_pretrained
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


@dataclass(frozen=True)
class PPOConfig:
    """SB3 PPO hyperparameters (SB3 defaults except n_steps, batch_size, n_epochs; the paper
    gives none)."""

    learning_rate: float = 3e-4
    n_steps: int = 1024
    batch_size: int = 128
    n_epochs: int = 5
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)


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
    allocation: str = "direct"  # training speed; the paper allows direct thruster commands
    ppo: PPOConfig = field(default_factory=PPOConfig)


CONFIG = Ch04Config()


def reward_for(agent: str) -> RewardConfig:
    """Table 1 weights of ``"C_i_j"`` (a ``_D1``/``_D2`` suffix is ignored)."""
    return RewardConfig.from_name("_".join(agent.split("_")[:3]))


def env_params(scenario: str, agent: str, disturbance: bool = False, allocation: str | None = None) -> USVParams:
    """The env parameters an agent is trained / evaluated with."""
    return USVParams(scenario=scenario, reward=reward_for(agent), allocation=allocation or CONFIG.allocation,
                     disturbance=disturbance)


def agent_file_name(scenario: str, agent: str, seed: int) -> str:
    return agent_name(scenario, agent, f"s{seed}")


def build_ppo(env: USVEnv, seed: int) -> Any:
    """The chapter's SB3 PPO on ``env`` (hyperparameters of :data:`CONFIG.ppo <PPOConfig>`)."""
    import torch
    from stable_baselines3 import PPO

    c = CONFIG.ppo
    return PPO("MlpPolicy", env, learning_rate=c.learning_rate, n_steps=c.n_steps, batch_size=c.batch_size,
               n_epochs=c.n_epochs, gamma=c.gamma, gae_lambda=c.gae_lambda, clip_range=c.clip_range,
               ent_coef=c.ent_coef, policy_kwargs={"net_arch": list(c.net_arch), "activation_fn": torch.nn.Tanh},
               seed=seed, device="cpu", verbose=0)


def train_agent(scenario: str, agent: str, seed: int, budget: str | None = None, progress: bool = False) -> Any:
    """Train PPO for ``train_steps(budget)`` steps on ``scenario`` with the weights of ``agent``.

    The first ``curriculum_episodes(budget)`` episodes have no obstacles (§2.2.4).
    """
    from navlab.seeding import seed_everything

    budget = resolve_budget(budget)
    env = USVEnv(env_params(scenario, agent), curriculum_episodes=CONFIG.curriculum_episodes(budget))
    seed_everything(seed, env)
    model = build_ppo(env, seed)
    curve = BestCheckpointCallback(lambda m: validation_score(m, scenario, agent, budget), CONFIG.eval_every(budget),
                                   restore_best=False)  # records the training curve; the final weights are kept
    model.learn(CONFIG.train_steps(budget), progress_bar=False, callback=curve)
    model.navlab_eval_history = curve.history
    return model


def validation_score(model: Any, scenario: str, agent: str, budget: str) -> tuple[float, float]:
    """(success rate, mean return) on the scenario's fixed *validation* variations (not the evaluation ones)."""
    n = CONFIG.validation_episodes(budget)
    seeds = [VALIDATION_SEED + 1000 * SCENARIOS.index(scenario) + k for k in range(n)]
    ep = evaluate(model, scenario, reward_for(agent), n, seeds=seeds)
    return float((ep["outcome"] == "target_reached").mean()), float(ep["return"].mean())


def train_with_reward(reward: RewardConfig, scenario: str = "CA1", seed: int = 0, budget: str | None = None) -> Any:
    """Train the chapter's PPO with any reward weights (not only the Table 1 grid), as
    :func:`train_agent` does: ``train_steps(budget)`` steps after the obstacle-free curriculum."""
    from navlab.seeding import seed_everything

    budget = resolve_budget(budget)
    env = USVEnv(USVParams(scenario=scenario, reward=reward, allocation=CONFIG.allocation),
                 curriculum_episodes=CONFIG.curriculum_episodes(budget))
    seed_everything(seed, env)
    model = build_ppo(env, seed)
    model.learn(CONFIG.train_steps(budget), progress_bar=False)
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
    with ``"direct"`` and a wrench with ``"slsqp"``); default: ``CONFIG.allocation``.

    Returns:
        One row per episode: ``variation, outcome, steps, mean_velocity`` (m/s, target reached
        only, else NaN), ``min_distance`` (m, centre to centre, NaN without obstacles),
        ``min_ttc`` (s, dynamic obstacles, approaching only), ``pet`` (s, Eq. 15, NaN when paths
        do not cross), ``return``. With ``keep_paths=k`` the first k episodes' records
        (:meth:`USVEnv.episode_record`) are in ``frame.attrs["paths"]``.
    """
    from tqdm.auto import tqdm

    params = USVParams(scenario=scenario, reward=reward, allocation=allocation or CONFIG.allocation,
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


# ------------------------------------------------------------------ pretrained agents
def train(budget: str, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch04",
          ship: bool = False, force: bool = False, scenarios: Sequence[str] = SCENARIOS,
          agents: Sequence[str] | None = None, with_d2: bool = True) -> list[Path]:
    """``navlab train ch04``: the 3x3 grid in each scenario, plus the D2 agent of each scenario.

    Every agent is saved through :func:`navlab.pretrained.save_pretrained` (``results/pretrained/ch04``,
    or ``data/pretrained/ch04`` with ``ship``), recording the command, seed, budget and env
    parameters; an agent already there at this budget is skipped (rerun = resume).
    """
    import torch
    from tqdm.auto import tqdm

    torch.set_num_threads(1)
    budget = resolve_budget(budget)
    source = "shipped" if ship else "user"
    agents = list(agents) if agents is not None else grid_names()
    jobs = [(s, a, seed) for seed in seeds for s in scenarios for a in agents]
    written: list[Path] = []

    def done(name: str) -> Path | None:
        rec = find_pretrained(CHAPTER, name, source)
        return rec.path if rec is not None and rec.budget == budget and not force else None

    for scenario, agent, seed in tqdm(jobs, desc="ch04 train", disable=not progress):
        name = agent_file_name(scenario, agent, seed)
        d2_name = agent_file_name(scenario, agent + "_D2", seed)
        want_d2 = with_d2 and agent == DISTURBED_AGENT[scenario]
        if done(name) and (not want_d2 or done(d2_name)):
            written += [done(name)] + ([done(d2_name)] if want_d2 else [])
            continue
        t0 = time.perf_counter()
        model = train_agent(scenario, agent, seed, budget)
        extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": CONFIG.train_steps(budget),
                 "curriculum_episodes": CONFIG.curriculum_episodes(budget), "ppo": asdict(CONFIG.ppo),
                 # (timestep, validation success rate, mean return): the PPO training curve
                 "eval_history": model.__dict__.pop("navlab_eval_history", [])}
        extra["quality_floor"] = quality_floor(_success(model, scenario, agent, False))
        written.append(save_pretrained(model, CHAPTER, name, command=command, seed=seed, budget=budget,
                                       env_params=env_params(scenario, agent).as_dict(), extra=extra,
                                       ship=ship, force=force))
        if want_d2:
            t0 = time.perf_counter()
            model = continue_with_disturbance(model, scenario, agent, seed, budget)
            extra_d2 = {**extra, "d2_episodes": CONFIG.d2_episodes(budget),
                        "d2_seconds": round(time.perf_counter() - t0, 1),
                        "quality_floor": quality_floor(_success(model, scenario, agent, True))}
            written.append(save_pretrained(model, CHAPTER, d2_name, command=command, seed=seed, budget=budget,
                                           env_params=env_params(scenario, agent, disturbance=True).as_dict(),
                                           extra=extra_d2, ship=ship, force=force))
    return written


def load_agent(scenario: str, agent: str, seed: int = 0) -> Any:
    """Load a pretrained agent (``agent`` may end in ``_D2``; user-trained first, else shipped),
    checking its env parameters."""
    disturbance = agent.endswith("_D2")
    return load_pretrained(CHAPTER, agent_file_name(scenario, agent, seed),
                           env_params(scenario, agent, disturbance=disturbance).as_dict())


def pretrained_seeds() -> list[int]:
    """Seeds for which the whole grid is available (user-trained or shipped)."""
    names = {r.name for r in list_pretrained(CHAPTER)}
    seeds = sorted({int(n.rsplit("_s", 1)[1]) for n in names if n.startswith("CA") and "_C_" in n})
    return [s for s in seeds if all(agent_file_name(sc, a, s) in names for sc in SCENARIOS for a in grid_names())]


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


def agent_success(record: Any, n_episodes: int) -> float:
    """Success rate of a pretrained agent on its own scenario's first ``n_episodes`` fixed
    evaluation variations (what a record's ``quality_floor`` is checked against)."""
    scenario, rest = record.name.split("_", 1)
    agent = rest.rsplit("_s", 1)[0]
    return _success(load_agent(scenario, agent, record.seed), scenario, agent, agent.endswith("_D2"), n_episodes)


def _success(model: Any, scenario: str, agent: str, disturbance: bool, n_episodes: int = QUALITY_EPISODES) -> float:
    ep = evaluate(model, scenario, reward_for(agent), n_episodes, disturbance=disturbance)
    return float((ep["outcome"] == "target_reached").mean())


def _evaluate_row(scenario: str, name: str, agent: str, disturbed: bool, seed: int, n: int,
                  keep_paths: int) -> tuple[pd.DataFrame, list]:
    """One row of a Table 2-4: load one pretrained agent and evaluate it (a joblib task)."""
    import torch

    torch.set_num_threads(1)
    model = load_agent(scenario, agent, seed)
    ep = evaluate(model, scenario, reward_for(agent), n, disturbance=disturbed, keep_paths=keep_paths)
    paths = ep.attrs.get("paths", [])
    ep.attrs = {}
    ep.insert(0, "seed", seed)
    ep.insert(0, "name", name)
    return ep, paths


def evaluate_grid(scenario: str, seeds: Sequence[int], budget: str, progress: bool = True, keep_paths: int = 0,
                  agents: Sequence[str] | None = None, n_jobs: int = 1) -> pd.DataFrame:
    """Evaluate the pretrained grid of ``scenario`` plus its D1 (trained agent, disturbed sea) and
    D2 rows on ``eval_episodes(budget)`` fixed variations.

    Returns the per-episode frame (:func:`evaluate` columns plus ``name`` and ``seed``);
    trajectories of the first ``keep_paths`` episodes per agent (seed ``seeds[-1]``) in
    ``frame.attrs["paths"][name]``. ``n_jobs > 1`` evaluates agents in parallel local processes.
    """
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    n = CONFIG.eval_episodes(budget)
    agents = list(agents) if agents is not None else grid_names()
    d = DISTURBED_AGENT[scenario]
    rows = [(a, a, False) for a in agents] + [(f"{d}_D1", d, True), (f"{d}_D2", f"{d}_D2", True)]
    tasks = [(scenario, name, agent, dist, seed, n, keep_paths) for seed in seeds for name, agent, dist in rows]
    bar = tqdm(total=len(tasks), desc=f"{scenario}: evaluate agents", disable=not progress, leave=False)
    if n_jobs == 1:
        results = []
        for t in tasks:
            results.append(_evaluate_row(*t))
            bar.update(1)
    else:
        results = []
        for r in Parallel(n_jobs=n_jobs, return_as="generator")(delayed(_evaluate_row)(*t) for t in tasks):
            results.append(r)
            bar.update(1)
    bar.close()
    out = pd.concat([r[0] for r in results], ignore_index=True)
    out.attrs["paths"] = {t[1]: r[1] for t, r in zip(tasks, results)}
    return out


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
    plus our mean velocity and minimum distance (successful episodes) and the episode count."""
    full = compare_with_paper(scenario, episodes, budget, seeds)
    label = f"paper: Table {PAPER_TABLE[scenario][-1]}"
    out = pd.DataFrame({"name": full["name"]})
    for m in OUTCOMES:
        short = OUTCOME_LABELS[m]
        out[f"{short} (ours)"] = full[f"{m} (ours, mean)"].round(1)
        out[f"{short} ({label})"] = full[f"{m} ({label})"]
    summ = summarise(episodes).groupby("name", sort=False)[["mean_velocity", "min_distance", "episodes"]].mean()
    out = out.join(summ, on="name")
    out = out.rename(columns={"mean_velocity": "mean velocity m/s (ours)", "min_distance": "min distance m (ours)",
                              "episodes": "episodes per seed (ours)"})
    out["budget"], out["seeds"] = budget, ",".join(str(x) for x in seeds)
    return out


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        n_jobs: int = 1) -> ExperimentResult:
    """Evaluate the pretrained agents of every scenario; Tables 2-4 beside the paper's, figures,
    and the paper's findings judged on our episodes (``result.claims``).

    Tables: ``<scenario>_episodes`` (one row per episode) and ``<tableN>_<scenario>_vs_paper``;
    ``extra["<scenario>_paths"]``: trajectories of the first 4 episodes of each agent.
    """
    from navlab.plotting import ch04 as plots

    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else default_seeds(budget)
    result = ExperimentResult(CHAPTER, budget, list(seeds))
    episodes: dict[str, pd.DataFrame] = {}
    for scenario in SCENARIOS:
        ep = evaluate_grid(scenario, seeds, budget, progress=progress, keep_paths=4, n_jobs=n_jobs)
        episodes[scenario] = ep
        paths = ep.attrs.pop("paths")
        result.tables[f"{scenario}_episodes"] = ep
        result.tables[f"{PAPER_TABLE[scenario]}_{scenario}_vs_paper"] = compact_comparison(scenario, ep, budget, seeds)
        result.figures[f"{scenario}_boxplots"] = plots.boxplots(ep, title=f"{scenario} ({budget}, ours)")
        result.figures[f"{scenario}_speed_clearance"] = plots.speed_clearance(summarise(ep), title=f"{scenario} ({budget}, ours)")
        result.figures[f"{scenario}_trajectories"] = plots.trajectories(paths.get("C_1_3" if scenario != "CA3" else "C_1_1", []),
                                                                        title=f"{scenario}: reward along the path (ours)")
        if scenario != "CA1":
            result.figures[f"{scenario}_ttc_pet"] = plots.ttc_pet(ep, title=f"{scenario} ({budget}, ours)")
        result.extra[f"{scenario}_paths"] = paths
    result.claims = claims(episodes)
    return result


def default_seeds(budget: str) -> list[int]:
    return [0]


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
def _counts(ep: pd.DataFrame, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",)) -> tuple[int, int]:
    """(episodes of agents ``names`` whose outcome is one of ``outcomes``, all their episodes)."""
    g = ep[ep["name"].isin(list(names))]
    return int(g["outcome"].isin(list(outcomes)).sum()), len(g)


def _paper_counts(scenario: str, names: Sequence[str], outcomes: Sequence[str] = ("target_reached",),
                  n: int = 200) -> tuple[int, int]:
    """The same counts from the paper's percentages (200 evaluation episodes per agent)."""
    from navlab.papers import table

    paper = table(STUDY, PAPER_TABLE[scenario]).set_index("name")
    k = sum(round(float(paper.loc[name, list(outcomes)].sum()) * n / 100) for name in names)
    return int(k), n * len(names)


def _row_means(ep: pd.DataFrame, metric: str) -> dict[str, list[float]]:
    """Per γ_OA row (C_1_*, C_2_*, C_3_*) the per-agent means of ``metric`` over successful episodes."""
    ok = ep[ep["outcome"] == "target_reached"]
    by = ok.groupby("name")[metric].mean()
    return {i: [float(by[n]) for n in grid_names() if n.split("_")[1] == i and n in by.index] for i in "123"}


def claims(episodes: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The paper's headline findings judged on our episodes (schema of :mod:`navlab.claims`).

    Success and failure rates are compared with Wilson 95 % intervals (:func:`navlab.claims.rate_greater`,
    :func:`~navlab.claims.rate_at_least`), so 5 % against 9 % over 200 episodes is not a "yes".
    Trends over γ_OA compare the rows of the grid, each row's three agents (its γ_TC settings) being
    the replicates (:func:`~navlab.claims.greater`). The paper's column gives the same quantity
    computed from its Tables 2-4.

    Args:
        episodes: scenario -> per-episode frame (columns of :func:`evaluate` plus ``name``), e.g. the
            ``<scenario>_episodes`` tables of :func:`run`.
    """
    grid = grid_names()
    rows = []
    high, low = ("C_3_1", "C_3_2"), ("C_1_1", "C_1_2", "C_1_3")
    fail = ("collision", "step_limit", "exited_workspace")
    if "CA1" in episodes:
        ep = episodes["CA1"]
        kh, nh = _counts(ep, high, fail)
        kl, nl = _counts(ep, low, fail)
        pkh, pnh = _paper_counts("CA1", high, fail)
        pkl, pnl = _paper_counts("CA1", low, fail)
        rows.append(C.claim(
            "CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*)",
            f"failure {100 * pkh / pnh:.1f} % vs {100 * pkl / pnl:.1f} % (Table 2)",
            f"failure {C.fmt_rate(kh, nh)} vs {C.fmt_rate(kl, nl)}",
            C.rate_greater(kh, nh, kl, nl, names=("C_3_1/C_3_2", "C_1_*"))))
        k_te, n_f = _counts(ep, high, ("step_limit", "exited_workspace"))
        k_col, _ = _counts(ep, high, ("collision",))
        p_te, _ = _paper_counts("CA1", high, ("step_limit", "exited_workspace"))
        p_col, _ = _paper_counts("CA1", high, ("collision",))
        n_fail = k_te + k_col
        rows.append(C.claim(
            "CA1: those failures are time-outs and workspace exits, not collisions",
            f"time-out + exit {p_te} episodes, collision {p_col} (of 400, Table 2)",
            f"time-out + exit {k_te}, collision {k_col} (of {n_f})",
            C.rate_greater(k_te, n_fail, k_col, n_fail, names=("time-out + exit", "collision"))
            if n_fail else C.undetermined("rule: shares among failures; no failure to classify")))
        k_ex, n_ex = _counts(ep, ["C_3_2"], ("exited_workspace",))
        pk_ex, pn_ex = _paper_counts("CA1", ["C_3_2"], ("exited_workspace",))
        rows.append(C.claim(
            "CA1: C_3_2 exits the workspace in most episodes",
            f"{100 * pk_ex / pn_ex:.1f} % (Table 2)", C.fmt_rate(k_ex, n_ex),
            C.rate_at_least(k_ex, n_ex, 0.5, name="C_3_2 exit rate")))
        for metric, label, higher, unit in (("min_distance", "keeps a larger minimum distance", True, "m"),
                                             ("mean_velocity", "makes the agent slower", False, "m/s")):
            rows_ = _row_means(ep, metric)
            pairs = {f"γ_OA {a}→{b}": C.greater(rows_[j], rows_[i], names=(f"γ_OA={b}", f"γ_OA={a}"),
                                                higher_is_better=higher)
                     for (i, a), (j, b) in zip((("1", 0.1), ("2", 1)), (("2", 1), ("3", 5)))
                     if rows_[i] and rows_[j]}
            ours = ", ".join(f"γ_OA={[0.1, 1, 5][int(i) - 1]}: {C.fmt_spread(v)} {unit}" for i, v in rows_.items() if v)
            rows.append(C.claim(
                f"CA1: a larger γ_OA {label} (successful episodes)",
                "trend of Fig. 6-8 (box plots; no numbers given)", ours or "no successful episode",
                C.combine(pairs, what="steps of γ_OA") if pairs else
                C.undetermined("rule: per-row agent means; fewer than two rows with successful episodes")))
    if "CA1" in episodes and "CA2" in episodes:
        k1, n1 = _counts(episodes["CA1"], grid)
        k2, n2 = _counts(episodes["CA2"], grid)
        p1, pn1 = _paper_counts("CA1", grid)
        p2, pn2 = _paper_counts("CA2", grid)
        rows.append(C.claim("CA2 is easier than CA1 (success over the whole grid)",
                            f"CA2 {100 * p2 / pn2:.1f} %, CA1 {100 * p1 / pn1:.1f} % (Tables 2-3)",
                            f"CA2 {C.fmt_rate(k2, n2)}, CA1 {C.fmt_rate(k1, n1)}",
                            C.rate_greater(k2, n2, k1, n1, names=("CA2", "CA1"))))
        ep2 = episodes["CA2"]
        per = {n: _counts(ep2, [n]) for n in grid}
        from navlab.papers import table

        paper2 = table(STUDY, "table3").set_index("name")
        rows.append(C.claim("CA2: every grid agent reaches the target in at least 98 % of episodes",
                            f"lowest {paper2.loc[grid, 'target_reached'].min():.1f} % (Table 3)",
                            f"lowest {min(100 * k / n for k, n in per.values()):.1f} %",
                            C.combine({n: C.rate_at_least(k, n_, 0.98, name=n) for n, (k, n_) in per.items()},
                                      what="agents")))
    for s, d in DISTURBED_AGENT.items():
        if s in episodes:
            k1, n1 = _counts(episodes[s], [f"{d}_D1"])
            k2, n2 = _counts(episodes[s], [f"{d}_D2"])
            p1, _ = _paper_counts(s, [f"{d}_D1"])
            p2, _ = _paper_counts(s, [f"{d}_D2"])
            rows.append(C.claim(f"{s}: D2 retraining raises success under disturbance above D1 ({d})",
                                f"D1 {p1 / 2:.1f} %, D2 {p2 / 2:.1f} % (Table {PAPER_TABLE[s][-1]})",
                                f"D1 {C.fmt_rate(k1, n1)}, D2 {C.fmt_rate(k2, n2)}",
                                C.rate_greater(k2, n2, k1, n1, names=("D2", "D1"))))
    return C.claims_table(rows)


# ------------------------------------------------------------------ the sweep
def sweep_runs(budget: str, seeds: Sequence[int], options: dict[str, str]) -> list[SweepRun]:
    """The grid (Table 1 agents, or ``agents=C_1_1,C_2_2``) x scenarios (``scenarios=CA1,CA2``) x seeds."""
    budget = resolve_budget(budget)
    scenarios = options.get("scenarios", ",".join(SCENARIOS)).split(",")
    for sc in scenarios:
        scenario_config(sc)  # a clear error for an unknown scenario
    agents = options["agents"].split(",") if options.get("agents") else grid_names()
    for a in agents:
        reward_for(a)  # a clear error for an unknown agent name
    return [SweepRun(f"{sc}_{a}_s{seed}_{budget}", {"scenario": sc, "agent": a, "seed": int(seed), "budget": budget})
            for sc in scenarios for a in agents for seed in seeds]


def sweep_run_one(params: dict) -> dict:
    """One sweep run: train one PPO agent, evaluate it on the scenario's fixed variations."""
    t0 = time.perf_counter()
    model = train_agent(params["scenario"], params["agent"], params["seed"], params["budget"])
    train_s = time.perf_counter() - t0
    ep = evaluate(model, params["scenario"], reward_for(params["agent"]),
                  n_episodes=CONFIG.eval_episodes(params["budget"]))
    return {"train_seconds": train_s, "episodes": ep.to_dict(orient="list")}


def sweep_episodes(results: list[dict]) -> pd.DataFrame:
    """Finished sweep runs as one per-episode frame (:func:`evaluate` columns plus
    ``name`` (= agent), ``agent, scenario, seed, budget``)."""
    frames = []
    for r in results:
        frame = pd.DataFrame(r["result"]["episodes"])
        for k, v in r["params"].items():
            frame[k] = v
        frame["name"] = r["params"]["agent"]
        frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


SWEEP = Sweep(runs=sweep_runs, run_one=sweep_run_one,
              options={"agents": "comma-separated C_i_j names (default: the 3x3 grid)",
                       "scenarios": "comma-separated scenarios (default: CA1,CA2,CA3)"},
              summarise=sweep_episodes)


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="PPO reward-weight trade-offs for USV collision avoidance (CA1-CA3, Tables 2-4)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=train,
    sweep=SWEEP,
    key_figures=("CA1_speed_clearance", "CA1_boxplots", "CA2_ttc_pet"),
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
    """Collect ``n_steps`` steps of the chapter's PPO (CONFIG.ppo, one minibatch, one epoch, no
    advantage normalisation) in CA1 with agent C_1_1's weights, change the policy's action head by
    seeded noise of scale ``perturbation`` (so that π_new ≠ π_old and some ratios leave [1 − ε, 1 + ε]),
    and let SB3's ``PPO.train`` compute its clipped surrogate on that batch."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    c = CONFIG.ppo
    env = USVEnv(env_params("CA1", "C_1_1"))
    model = PPO("MlpPolicy", env, learning_rate=c.learning_rate, n_steps=n_steps, batch_size=n_steps, n_epochs=1,
                gamma=c.gamma, gae_lambda=c.gae_lambda, clip_range=c.clip_range, ent_coef=c.ent_coef,
                normalize_advantage=False,
                policy_kwargs={"net_arch": list(c.net_arch), "activation_fn": torch.nn.Tanh},
                seed=seed, device="cpu", verbose=0)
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
        terms = reward_terms(course[:n] - bearing[:n], d[:n], cfg)
        terminal = reward_terms(0.0, [np.inf], cfg, outcome=outcome).terminal
        r_tc, r_oa = float(np.sum(terms.target_course)), float(np.sum(terms.obstacle_avoidance))
        rows.append({"path": "straight" if not off else f"detour {off:g} m", "steps": n,
                     "min_distance_m": float(dmin[:n].min()), "sum_R_TC": r_tc, "sum_R_OA": r_oa,
                     "terminal": float(terminal), "return": r_tc + r_oa + float(terminal), "outcome": outcome})
    return pd.DataFrame(rows)
