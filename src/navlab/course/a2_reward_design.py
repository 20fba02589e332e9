"""What assignment A2 (reward design on CA1, builds on chapter 04) calls: the target a reward
configuration must meet (:class:`RewardTarget`, :data:`CA1_TARGET`), the kit's evaluation of the
pretrained grid agents (:func:`evaluate_pretrained`, :func:`pretrained_grid_table`), a check that
a student's term is written (:func:`term_is_implemented`), and fine-tuning a pretrained agent with
that term added to its reward (:func:`shaped_env`, :func:`finetune_with_term`; the wrapper is
:class:`navlab.envs.wrappers.ShapedReward`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import pandas as pd

from navlab.envs.wrappers import ShapedReward, TermFn

__all__ = ["CA1_TARGET", "RewardTarget", "ShapedReward", "TermFn", "evaluate_pretrained", "fill_evaluation_cache",
           "finetune_with_term", "finetune_control", "grid_name", "kit_metrics", "pretrained_grid_table", "shaped_env", "term_is_implemented"]


@dataclass(frozen=True)
class RewardTarget:
    """What A2 asks of a reward configuration on a scenario.

    Measured with the kit's own evaluation (``navlab.experiments.ch04.evaluate``) on the first
    ``episodes`` fixed evaluation variations of ``scenario`` — the same variations for every agent
    and at every budget, so a grade does not depend on the budget it is computed at.

    Attributes:
        scenario: ``"CA1"``.
        episodes: evaluation variations used.
        success_rate: at least this fraction of episodes reach the target (0-1).
        clearance: the mean, over successful episodes, of each episode's minimum distance to an
            obstacle (centre to centre, metres; ``ch04.summarise``'s ``min_distance``) is at least this.
    """

    scenario: str = "CA1"
    episodes: int = 20
    success_rate: float = 0.75
    clearance: float = 20.0

    def met(self, metrics: Mapping[str, float]) -> bool:
        """Whether ``{"success_rate": ..., "clearance": ...}`` meets the target."""
        sr, cl = float(metrics["success_rate"]), float(metrics["clearance"])
        return bool(sr >= self.success_rate and np.isfinite(cl) and cl >= self.clearance)

    def describe(self) -> str:
        return (f"on the first {self.episodes} {self.scenario} evaluation variations: success rate >= "
                f"{self.success_rate:.0%} and mean minimum obstacle distance of successful episodes "
                f">= {self.clearance:g} m")


#: A2's target (see :class:`RewardTarget`; values chosen from the pretrained quick grid, see A2)
CA1_TARGET = RewardTarget()


def kit_metrics(episodes: pd.DataFrame) -> dict[str, float]:
    """Success rate (0-1) and clearance (m) of an evaluation frame, by the kit's ``ch04.summarise``."""
    from navlab.experiments import ch04

    row = ch04.summarise(episodes.assign(name="agent", seed=0)).iloc[0]
    return {"success_rate": float(row["target_reached"]) / 100.0, "clearance": float(row["min_distance"])}


def grid_name(config) -> str | None:
    """The Table 1 name ``"C_i_j"`` of a ``RewardConfig`` whose weights are on the study's grid
    (and whose other constants are the study's), else ``None``."""
    from navlab.envs.usv import GAMMA_OA_GRID, GAMMA_TC_GRID, RewardConfig

    for i, g_oa in enumerate(GAMMA_OA_GRID, start=1):
        for j, g_tc in enumerate(GAMMA_TC_GRID, start=1):
            if config == RewardConfig(gamma_oa=g_oa, gamma_tc=g_tc):
                return f"C_{i}_{j}"
    return None


def evaluate_pretrained(config, target: RewardTarget = CA1_TARGET, seed: int = 0) -> tuple[pd.DataFrame, dict[str, float]]:
    """Evaluate the pretrained agent trained with the weights ``config`` (a Table 1 grid point).

    Returns ``(episodes, metrics)``: the kit's per-episode frame and :func:`kit_metrics`.
    Raises ``ValueError`` when ``config`` is not on the grid (no pretrained agent exists for it).
    """
    from navlab.experiments import ch04

    name = grid_name(config)
    if name is None:
        raise ValueError(f"{config} is not a weight pair of the study's grid (Table 1): there is no "
                         "pretrained agent for it; pick gamma_oa from GAMMA_OA_GRID and gamma_tc from GAMMA_TC_GRID")
    episodes = _cached_evaluation(name, target, seed, write=None)
    return episodes, kit_metrics(episodes)


def _cached_evaluation(name: str, target: RewardTarget, seed: int, write: bool | None) -> pd.DataFrame:
    """``ch04.evaluate`` of the pretrained grid agent ``name`` on ``target``'s variations, through chapter 04's
    evaluation cache (:func:`navlab.experiments.ch04.cached_episodes`): what a student sees equals a fresh
    evaluation within ``ch04.CACHE_TOLERANCE`` (docs/ch04.md, "The evaluation cache across CPUs"), and the notebook
    and its autograder do not fly the same 9 agents again on every run. ``write=None``: store only the evaluations
    of a student's own agents (``results/``); the shipped cache is written by ``navlab course cache``."""
    from navlab.experiments import ch04
    from navlab.pretrained import find_pretrained

    record = find_pretrained(ch04.CHAPTER, ch04.agent_file_name(target.scenario, name, seed))
    if record is None:
        ch04.load_agent(target.scenario, name, seed)  # raises FileNotFoundError naming the command that trains it
    env = ch04.env_params(target.scenario, name)
    write = record.source != "shipped" if write is None else write
    return ch04.cached_episodes(record, env, target.episodes, write=write)


#: the evaluations A2 reads, by number of variations: Q1's overview at each budget and the target's own
A2_CACHED_EPISODES = (5, 20, 200)


def fill_evaluation_cache(seed: int = 0, progress: bool = True) -> list[str]:
    """Evaluate every pretrained grid agent of A2's scenario on the variations A2 reads
    (:data:`A2_CACHED_EPISODES`) into chapter 04's evaluation cache beside the agents (``navlab course cache``;
    entries already there are kept). Returns one line per evaluation cached or found there, e.g.
    ``"CA1 C_1_2 s0: 20 variations"``."""
    from dataclasses import replace

    from tqdm.auto import tqdm

    from navlab.envs.usv import grid_names

    done = []
    for n in tqdm(A2_CACHED_EPISODES, desc="A2 evaluations", disable=not progress):
        for name in grid_names():
            _cached_evaluation(name, replace(CA1_TARGET, episodes=n), seed, write=True)
            done.append(f"{CA1_TARGET.scenario} {name} s{seed}: {n} variations")
    return done


def pretrained_grid_table(target: RewardTarget = CA1_TARGET, seed: int = 0, episodes: int | None = None,
                          progress: bool = True, verdict: bool = False) -> pd.DataFrame:
    """Every pretrained grid agent of ``target.scenario`` evaluated by the kit on ``episodes``
    variations (default ``target.episodes``): weights, success rate, clearance, other outcomes
    (fractions). With ``verdict=True`` (for instructors; the student copy must not print Q2's
    answer) also whether the target's thresholds are met — in a column ``meets_target`` when
    ``episodes`` is the target's own number, else ``meets_thresholds_on_<n>`` (not the target)."""
    from dataclasses import replace

    from tqdm.auto import tqdm

    from navlab.envs.usv import grid_names
    from navlab.experiments import ch04
    from navlab.metrics import outcome_rates

    n = target.episodes if episodes is None else int(episodes)
    met_column = "meets_target" if n == target.episodes else f"meets_thresholds_on_{n}"
    rows = []
    for name in tqdm(grid_names(), desc=f"{target.scenario} grid", disable=not progress, leave=False):
        config = ch04.reward_for(name)
        ep, metrics = evaluate_pretrained(config, replace(target, episodes=n), seed)
        rates = outcome_rates(ep["outcome"], labels=False)
        row = {"agent": name, "gamma_oa": config.gamma_oa, "gamma_tc": config.gamma_tc, **metrics,
               **{k: v / 100.0 for k, v in rates.items() if k != "target_reached"}}
        if verdict:
            row[met_column] = target.met(metrics)
        rows.append({**row, "episodes": n})
    return pd.DataFrame(rows)


def term_is_implemented(term: TermFn) -> bool:
    """Whether ``term`` returns finite numbers of the right shape on a small batch of states
    (an unfinished student function returns ``...`` or ``None``)."""
    from navlab.envs.usv import RewardConfig

    try:
        value = np.asarray(term(np.array([0.0, 1.0, -2.0]), np.full((3, 2), 30.0), RewardConfig()), dtype=float)
    except Exception:  # an unfinished body may raise anything; the notebook shows the error later
        return False
    return value.shape == (3,) and bool(np.isfinite(value).all())


def shaped_env(config, term: TermFn, weight: float, scenario: str = "CA1") -> ShapedReward:
    """A ``USVEnv`` of ``scenario`` with reward weights ``config`` plus ``weight * term``, wrapped in
    :class:`~navlab.envs.wrappers.ShapedReward`. On a grid point the env is built with the
    chapter's parameters for that agent (so a pretrained agent's parameter check passes)."""
    from navlab.envs.usv import USVEnv, USVParams
    from navlab.experiments import ch04

    name = grid_name(config)
    if name is not None:
        params = ch04.env_params(scenario, name)
    else:
        params = USVParams(scenario=scenario, reward=config, allocation=ch04.chapter_allocation())
    return ShapedReward(USVEnv(params), term, weight)


def finetune_with_term(config, term: TermFn, weight: float, steps: int, seed: int = 0,
                       target: RewardTarget = CA1_TARGET):
    """Continue training the pretrained agent of ``config`` with ``weight * term`` added to its reward.

    PPO (Stable-Baselines3, the chapter's hyperparameters) continues from the pretrained weights
    for ``steps`` environment steps (at least one rollout of ``n_steps``) on ``target.scenario``.
    Returns the fine-tuned model; evaluate it with ``ch04.evaluate`` like any other agent.
    """
    import torch

    from navlab.experiments import ch04
    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    name = grid_name(config)
    if name is None:
        raise ValueError(f"{config} is not on the study's grid: there is no pretrained agent to fine-tune")
    env = shaped_env(config, term, weight, target.scenario)
    seed_everything(seed, env)
    model = ch04.load_agent(target.scenario, name, 0)
    model.set_random_seed(seed)
    model.set_env(env)
    model.learn(int(steps), reset_num_timesteps=False, progress_bar=False)
    return model


def _no_term(chi_t, obstacle_distances, config):
    """A term that adds nothing (the control run of :func:`finetune_control`)."""
    return np.zeros(np.shape(chi_t), dtype=float)


def finetune_control(config, steps: int, seed: int = 0, target: RewardTarget = CA1_TARGET):
    """The control run of Q4: the same fine-tuning as :func:`finetune_with_term` — same pretrained
    agent, steps and seed — with no term added (weight 0). A change of the metrics can be credited
    to the student's term only where it differs from this run's, not from the pretrained agent's
    (more training alone changes an agent)."""
    return finetune_with_term(config, _no_term, 0.0, steps, seed=seed, target=target)
