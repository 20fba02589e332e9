"""Chapter 04: PPO reward-weight trade-offs for USV collision avoidance (study 001, Tables 2-4).

Pipeline, top to bottom:

1. :func:`train_agent` trains SB3 PPO on one scenario with one reward configuration ``C_i_j``
   (Table 1), starting with ``curriculum_episodes`` obstacle-free episodes (§2.2.4).
2. :func:`continue_with_disturbance` is D2: the agent continues training with wind and waves.
3. :func:`evaluate` runs the scenario's fixed evaluation variations (the same seeds for every agent)
   and returns one row per episode: outcome, theoretical mean velocity, minimum obstacle distance,
   minimum TTC and PET against the dynamic obstacles.
4. :func:`train` (``navlab train ch04``) writes the 3x3 grid in CA1-CA3 plus the D2 agents to
   ``data/pretrained/ch04``; :func:`run` evaluates them and puts Tables 2-4 beside the paper's.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from navlab.budget import PerBudget, resolve_budget
from navlab.envs.usv import RewardConfig, USVEnv, USVParams, grid_names, scenario_config
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.metrics import OUTCOME_LABELS, OUTCOMES, outcome_rates, pet, theoretical_mean_velocity, ttc

STUDY = "maritime_reward_tradeoffs"
CHAPTER = "ch04"
SCENARIOS: tuple[str, ...] = ("CA1", "CA2", "CA3")
#: the agent each scenario's disturbance rows use (Tables 2-4)
DISTURBED_AGENT: dict[str, str] = {"CA1": "C_2_1", "CA2": "C_1_3", "CA3": "C_2_1"}
#: evaluation variation k of scenario s is ``reset(seed=EVAL_SEED + 1000 * index(s) + k)``
EVAL_SEED = 900_000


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
    return f"{scenario}_{agent}_s{seed}"


def _ppo(env: USVEnv, seed: int) -> Any:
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
    model = _ppo(env, seed)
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
             batch: int = 50) -> pd.DataFrame:
    """Run ``n_episodes`` fixed evaluation variations with the deterministic policy.

    Episodes run in batches of ``batch`` envs so the policy is queried once per step for all.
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
    seeds = eval_seeds(scenario, n_episodes)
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
def _pretrained_dir(out_dir: str | Path | None) -> Path:
    if out_dir is not None:
        return Path(out_dir)
    from navlab.paths import data_path

    return data_path("pretrained", CHAPTER)


def train(budget: str, seeds: Sequence[int], out_dir: str | Path | None = None, progress: bool = True,
          command: str = "navlab train ch04", scenarios: Sequence[str] = SCENARIOS,
          agents: Sequence[str] | None = None, with_d2: bool = True) -> list[Path]:
    """``navlab train ch04``: the 3x3 grid in each scenario, plus the D2 agent of each scenario.

    Every agent is saved with :func:`navlab.pretrained.save_pretrained`, recording the command,
    seed, budget and env parameters; an agent whose files exist is skipped (rerun = resume).
    """
    import torch
    from tqdm.auto import tqdm

    from navlab.pretrained import save_pretrained

    torch.set_num_threads(1)
    budget = resolve_budget(budget)
    out = _pretrained_dir(out_dir)
    agents = list(agents) if agents is not None else grid_names()
    jobs = [(s, a, seed) for seed in seeds for s in scenarios for a in agents]
    written: list[Path] = []
    for scenario, agent, seed in tqdm(jobs, desc="ch04 train", disable=not progress):
        path = out / f"{agent_file_name(scenario, agent, seed)}.zip"
        d2_path = out / f"{agent_file_name(scenario, agent + '_D2', seed)}.zip"
        want_d2 = with_d2 and agent == DISTURBED_AGENT[scenario]
        if path.exists() and path.with_suffix(".json").exists() and (not want_d2 or d2_path.exists()):
            written += [path] + ([d2_path] if want_d2 else [])
            continue
        t0 = time.perf_counter()
        model = train_agent(scenario, agent, seed, budget)
        extra = {"train_seconds": round(time.perf_counter() - t0, 1), "train_steps": CONFIG.train_steps(budget),
                 "curriculum_episodes": CONFIG.curriculum_episodes(budget), "ppo": asdict(CONFIG.ppo)}
        written.append(save_pretrained(model, path, command=command, seed=seed, budget=budget,
                                       env_params=env_params(scenario, agent).as_dict(), extra=extra))
        if want_d2:
            t0 = time.perf_counter()
            model = continue_with_disturbance(model, scenario, agent, seed, budget)
            extra_d2 = {**extra, "d2_episodes": CONFIG.d2_episodes(budget),
                        "d2_seconds": round(time.perf_counter() - t0, 1)}
            written.append(save_pretrained(model, d2_path, command=command, seed=seed, budget=budget,
                                           env_params=env_params(scenario, agent, disturbance=True).as_dict(),
                                           extra=extra_d2))
    return written


def load_agent(scenario: str, agent: str, seed: int = 0, folder: str | Path | None = None) -> Any:
    """Load a pretrained agent (``agent`` may end in ``_D2``), checking its env parameters."""
    from navlab.pretrained import load_pretrained

    path = _pretrained_dir(folder) / f"{agent_file_name(scenario, agent, seed)}.zip"
    if not path.exists():
        raise FileNotFoundError(f"no pretrained agent {path.name} in {path.parent}; "
                                f"train it with: navlab train ch04 --budget quick --seed {seed}")
    disturbance = agent.endswith("_D2")
    return load_pretrained(path, env_params(scenario, agent, disturbance=disturbance).as_dict())


def pretrained_seeds(folder: str | Path | None = None) -> list[int]:
    """Seeds for which the whole grid is available in the pretrained folder."""
    out = _pretrained_dir(folder)
    seeds = sorted({int(p.stem.rsplit("_s", 1)[1]) for p in out.glob("CA*_C_*_s*.zip")})
    return [s for s in seeds if all((out / f"{agent_file_name(sc, a, s)}.zip").exists()
                                    for sc in SCENARIOS for a in grid_names())]


def _evaluate_row(scenario: str, name: str, agent: str, disturbed: bool, seed: int, n: int,
                  folder: str | Path | None, keep_paths: int) -> tuple[pd.DataFrame, list]:
    """One row of a Table 2-4: load one pretrained agent and evaluate it (a joblib task)."""
    import torch

    torch.set_num_threads(1)
    model = load_agent(scenario, agent, seed, folder)
    ep = evaluate(model, scenario, reward_for(agent), n, disturbance=disturbed, keep_paths=keep_paths)
    paths = ep.attrs.get("paths", [])
    ep.attrs = {}
    ep.insert(0, "seed", seed)
    ep.insert(0, "name", name)
    return ep, paths


def evaluate_grid(scenario: str, seeds: Sequence[int], budget: str, progress: bool = True,
                  folder: str | Path | None = None, keep_paths: int = 0,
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
    tasks = [(scenario, name, agent, dist, seed, n, folder, keep_paths) for seed in seeds for name, agent, dist in rows]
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
        folder: str | Path | None = None, n_jobs: int = 1) -> ExperimentResult:
    """Evaluate the pretrained agents of every scenario; Tables 2-4 beside the paper's, figures."""
    from navlab.plotting import ch04 as plots

    budget = resolve_budget(budget)
    seeds = list(seeds) if seeds is not None else default_seeds(budget)
    result = ExperimentResult(CHAPTER, budget, list(seeds))
    for scenario in SCENARIOS:
        ep = evaluate_grid(scenario, seeds, budget, progress=progress, folder=folder, keep_paths=4, n_jobs=n_jobs)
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
    return result


def default_seeds(budget: str) -> list[int]:
    return [0]


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="PPO reward-weight trade-offs for USV collision avoidance (CA1-CA3, Tables 2-4)",
    run=run,
    default_seeds=default_seeds,
    train=train,
)


def check_findings(summaries: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Test the paper's headline findings on our numbers.

    Args:
        summaries: scenario -> :func:`summarise` frame (rows per agent name, outcome percentages,
            mean velocity and minimum distance over successful episodes).

    Returns:
        One row per finding: ``finding``, ``verdict`` ("holds", "does not hold" or "not testable")
        and ``evidence`` (the numbers behind the verdict).
    """
    def rate(s: str, name: str, col: str = "target_reached") -> float:
        sm = summaries[s]
        return float(sm.loc[sm["name"] == name, col].mean())

    def verdict(ok: bool | None) -> str:
        return "not testable" if ok is None else ("holds" if ok else "does not hold")

    grid = grid_names()
    rows = []
    if "CA1" in summaries:
        hi = np.mean([100 - rate("CA1", n) for n in ("C_3_1", "C_3_2")])
        lo = np.mean([100 - rate("CA1", n) for n in ("C_1_1", "C_1_2", "C_1_3")])
        rows.append(("CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1",
                     verdict(hi > lo), f"failure {hi:.1f} % vs {lo:.1f} %"))
        to_ex = np.mean([rate("CA1", n, "step_limit") + rate("CA1", n, "exited_workspace") for n in ("C_3_1", "C_3_2")])
        col = np.mean([rate("CA1", n, "collision") for n in ("C_3_1", "C_3_2")])
        rows.append(("CA1: those failures are time-outs and workspace exits, not collisions",
                     verdict(to_ex > col if to_ex + col > 0 else None), f"time-out + exit {to_ex:.1f} %, collision {col:.1f} %"))
        sm = summaries["CA1"].set_index("name")
        by = {i: float(sm.loc[[n for n in grid if n.split("_")[1] == i], "min_distance"].mean()) for i in "123"}
        finite = [i for i in "123" if np.isfinite(by[i])]
        ok = None if len(finite) < 2 else all(by[a] < by[b] for a, b in zip(finite, finite[1:]))
        rows.append(("CA1: a larger γ_OA keeps a larger minimum distance (successful episodes)", verdict(ok),
                     ", ".join(f"γ_OA={[0.1, 1, 5][int(i) - 1]}: {by[i]:.1f} m" for i in "123")))
        vel = {i: float(sm.loc[[n for n in grid if n.split("_")[1] == i], "mean_velocity"].mean()) for i in "123"}
        finite = [i for i in "123" if np.isfinite(vel[i])]
        ok = None if len(finite) < 2 else all(vel[a] > vel[b] for a, b in zip(finite, finite[1:]))
        rows.append(("CA1: a larger γ_OA makes the agent slower (successful episodes)", verdict(ok),
                     ", ".join(f"γ_OA={[0.1, 1, 5][int(i) - 1]}: {vel[i]:.2f} m/s" for i in "123")))
    if "CA1" in summaries and "CA2" in summaries:
        m1 = np.mean([rate("CA1", n) for n in grid])
        m2 = np.mean([rate("CA2", n) for n in grid])
        rows.append(("CA2 is easier than CA1 (mean success over the grid)", verdict(m2 > m1), f"CA2 {m2:.1f} %, CA1 {m1:.1f} %"))
        allhigh = min(rate("CA2", n) for n in grid)
        rows.append(("CA2: every grid agent reaches the target in >= 98 % of episodes", verdict(allhigh >= 98),
                     f"lowest CA2 success {allhigh:.1f} %"))
    for s, d in DISTURBED_AGENT.items():
        if s in summaries:
            d1, d2 = rate(s, f"{d}_D1"), rate(s, f"{d}_D2")
            rows.append((f"{s}: D2 retraining raises success under disturbance above D1", verdict(d2 > d1),
                         f"D1 {d1:.1f} %, D2 {d2:.1f} %"))
    return pd.DataFrame(rows, columns=["finding", "verdict", "evidence"])
