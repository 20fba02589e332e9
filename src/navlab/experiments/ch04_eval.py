"""Chapter 04's evaluation: the fixed variations, per-episode metrics, the evaluation cache, the grid.

* :func:`evaluate` runs fixed evaluation variations with the deterministic policy (one row per episode);
* the evaluation cache (:func:`cached_episodes`, :func:`evaluation_key`) keeps those rows beside the agents,
  through the chapter-neutral :mod:`navlab.evalcache`; :data:`CACHE_TOLERANCE` is the measured cross-CPU bound;
* :func:`evaluate_grid` evaluates a scenario's Table 1 grid and its D1/D2 rows (cache first).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab import evalcache
from navlab.envs.usv import RewardConfig, USVEnv, USVParams, grid_names
from navlab.experiments.ch04_config import (CHAPTER, CONFIG, DEFAULT_PPO, DISTURBED_AGENT, EVAL_SEED, QUALITY_EPISODES,
                                            SCENARIOS, Ch04Config, agent_file_name, as_config, chapter_allocation,
                                            env_params, reward_for)
from navlab.metrics import outcome_rates, pet, theoretical_mean_velocity, ttc
from navlab.pretrained import find_pretrained, load_pretrained, shipped_dir, user_dir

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


def load_agent(scenario: str, agent: str, seed: int = 0, ppo: str = DEFAULT_PPO, budget: str = "quick") -> Any:
    """Load a pretrained agent of the set of ``budget`` (:func:`agent_set`; ``agent`` may end in
    ``_D2``; user-trained first, else shipped), checking its env parameters."""
    disturbance = agent.endswith("_D2")
    return load_pretrained(CHAPTER, agent_file_name(scenario, agent, seed, ppo, budget),
                           env_params(scenario, agent, disturbance=disturbance).as_dict())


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
    present in one and missing in the other counts as ``inf``; :func:`navlab.evalcache.relative_differences`).
    :func:`within_cache_tolerance` judges it."""
    return evalcache.relative_differences(cached, fresh, list(CACHE_TOLERANCE), exact="outcome")


def within_cache_tolerance(diff: Mapping[str, Any]) -> list[str]:
    """The violations of :data:`CACHE_TOLERANCE` in a :func:`cache_differences` result (empty: agrees)."""
    return evalcache.tolerance_violations(diff, CACHE_TOLERANCE, exact="outcome")


def cache_path(source: str, n_episodes: int) -> Path:
    """Where the evaluations of ``n_episodes`` episodes are cached: ``data/pretrained/ch04/evaluation_<n>episodes.json``
    (shipped agents; written by ``navlab train ch04 --ship`` and ``navlab run ch04``) or
    ``results/pretrained/ch04/evaluation_<n>episodes.json`` (your own agents)."""
    folder = shipped_dir(CHAPTER) if source == "shipped" else user_dir(CHAPTER)
    return folder / f"evaluation_{int(n_episodes)}episodes.json"


def evaluation_key(record: Any, env: USVParams, n_episodes: int) -> str:
    """What a cached evaluation is valid for: the agent's name and weights file (SHA-256), the env
    parameters it is evaluated with (hash), the number of episodes, the evaluation seeds and
    :data:`EVAL_VERSION`. Any change recomputes it. (The item|version|... layout of
    :mod:`navlab.evalcache`: a retrained agent's old entries are dropped when its new ones are written.)"""
    env_hash = evalcache.json_sha256(env.as_dict())[:16]
    return (f"{record.name}|model={evalcache.file_sha256(record.path)[:16]}|env={env_hash}|episodes={int(n_episodes)}"
            f"|seeds={EVAL_SEED}|v{EVAL_VERSION}")


def _frame_to_columns(ep: pd.DataFrame) -> dict[str, list]:
    return evalcache.frame_to_columns(ep, EPISODE_COLUMNS)


def _columns_to_frame(cols: dict[str, list]) -> pd.DataFrame:
    return evalcache.columns_to_frame(cols, EPISODE_COLUMNS, text=("outcome",), integer=("variation", "steps"))


#: the cache's file access (kept under the old names: tests and tools call them)
_read_cache = evalcache.read_cache
_write_cache_entries = evalcache.write_cache_entries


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
    n_smoke = CONFIG.smoke.eval_episodes
    _write_cache_entries(cache_path(record.source, n), {evaluation_key(record, env, n): _frame_to_columns(ep)})
    if n_smoke < n and model is not None:
        _write_cache_entries(cache_path(record.source, n_smoke),
                             {evaluation_key(record, env, n_smoke): _frame_to_columns(_eval_params(model, env, n_smoke))})


def _evaluate_row(scenario: str, name: str, agent: str, disturbed: bool, seed: int, n: int,
                  ppo: str = DEFAULT_PPO, budget: str = "quick") -> pd.DataFrame:
    """One row of a Table 2-4: load one pretrained agent and evaluate it (a joblib task)."""
    import torch

    torch.set_num_threads(1)
    model = load_agent(scenario, agent, seed, ppo, budget)
    ep = evaluate(model, scenario, reward_for(agent), n, disturbance=disturbed)
    ep.attrs = {}
    return ep[list(EPISODE_COLUMNS)]


def evaluate_grid(scenario: str, seeds: Sequence[int], cfg: Ch04Config | str, progress: bool = True, keep_paths: int = 0,
                  agents: Sequence[str] | None = None, n_jobs: int = 1, cache: str = "update",
                  ppo: str = DEFAULT_PPO, with_disturbance: bool = True) -> pd.DataFrame:
    """Evaluate the pretrained grid of ``scenario`` plus its D1 (trained agent, disturbed sea) and
    D2 rows on ``cfg.eval_episodes`` fixed variations (``cfg``: the config, or a budget name resolved here,
    :func:`as_config`; the agents are those of the set of ``cfg.budget``). ``agents=None``: every grid agent that is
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
    cfg = as_config(cfg)
    budget, n = cfg.budget, cfg.eval_episodes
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


# ------------------------------------------------------------------ the widgets' computation
# (the reward-field maths is the simulator's: navlab.envs.usv.reward_field; re-exported above)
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
