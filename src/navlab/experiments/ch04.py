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

The chapter is split by job (each module under 800 lines); this module is its face: the config,
:func:`run` and :data:`EXPERIMENT`, and every public name of the parts, so that
``from navlab.experiments.ch04 import X`` keeps working for notebooks, widgets, the course and tests:

* :mod:`~navlab.experiments.ch04_config` — names, seeds, PPO settings, :class:`Ch04Config` / :data:`CONFIG`;
* :mod:`~navlab.experiments.ch04_eval` — :func:`evaluate`, the evaluation cache, :func:`evaluate_grid`;
* :mod:`~navlab.experiments.ch04_train` — training, the reproduction plan, ``navlab train``, the sweep;
* :mod:`~navlab.experiments.ch04_compare` — Tables 2-4 beside the paper, training curves, trained seeds;
* :mod:`~navlab.experiments.ch04_claims` — the paper's findings judged on our episodes.

Chapter-neutral pieces live below the studies: the evaluation cache's machinery in :mod:`navlab.evalcache`,
the reward-field maths in :mod:`navlab.envs.usv.reward_field`, the exercises' SB3 references in
:mod:`navlab.agents.sb3.reference`. A config is resolved once (``run``, ``train``, the sweep) and passed
down as a :class:`Ch04Config`; tests build small ones with ``dataclasses.replace(CONFIG.smoke, ...)``.
"""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from navlab.agents.sb3.reference import PPOBatch, sb3_gae
from navlab.agents.sb3.reference import ppo_fixed_batch as _reference_ppo_batch
from navlab.budget import agent_set
from navlab.envs.usv import USVEnv, USVParams, grid_names
from navlab.envs.usv.reward_field import SCRIPTED_OFFSETS, reward_field, scripted_returns
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.pretrained import find_pretrained
from navlab.experiments.ch04_claims import (CA2_MOST_98, _both, _counts, _paper_counts, _paper_rate, _per_seed_rates,
                                            _rate_claim, _row_means, claims, speed_clearance_correlation)
from navlab.experiments.ch04_compare import (compact_comparison, compare_with_paper, default_seeds, missing_agents,
                                             scenario_seeds, sensitivity_table, training_curves)
from navlab.experiments.ch04_config import (CHAPTER, CONFIG, DEFAULT_PPO, DISTURBED_AGENT, EVAL_SEED, EXERCISE_PAIR,
                                            PAPER_TABLE, PPO_FIELDS, PPO_SETTINGS, QUALITY_EPISODES, SCENARIOS, STUDY,
                                            VALIDATION_SEED, Ch04Config, PPOConfig, agent_file_name, as_config,
                                            chapter_allocation, custom_agent_name, env_params, exercise_reward,
                                            ppo_setting, quality_floor, resolve_config, reward_for, sb3_ppo_defaults)
from navlab.experiments.ch04_eval import (CACHE_TOLERANCE, EPISODE_COLUMNS, EVAL_VERSION, _columns_to_frame,
                                          _eval_params, _evaluate_row, _frame_to_columns, _read_cache, _record_task,
                                          _store_evaluation, _success, _success_params, _write_cache_entries,
                                          agent_success, cache_differences, cache_path, cached_episodes, eval_seeds,
                                          evaluate, evaluate_grid, evaluate_side_by_side, evaluation_key, load_agent,
                                          summarise, trajectories, within_cache_tolerance)
from navlab.experiments.ch04_train import (SWEEP, SWEEP_OPTIONS, TrainJob, _ensure_cached, _eval_for_record, _flag,
                                           _save_job_agent, _train_with_reward, build_ppo, continue_with_disturbance,
                                           pretrained_seeds, reward_episodes, sweep_episodes, sweep_run_one, sweep_runs,
                                           train, train_agent, train_job, train_with_reward, training_plan,
                                           validation_score)

__all__ = [
    # config
    "STUDY", "CHAPTER", "SCENARIOS", "DISTURBED_AGENT", "EVAL_SEED", "VALIDATION_SEED", "PPO_FIELDS", "PPO_SETTINGS",
    "DEFAULT_PPO", "PAPER_TABLE", "EXERCISE_PAIR", "QUALITY_EPISODES", "PPOConfig", "Ch04Config", "CONFIG",
    "sb3_ppo_defaults", "ppo_setting", "resolve_config", "as_config", "chapter_allocation", "reward_for", "env_params",
    "agent_file_name", "custom_agent_name", "exercise_reward", "quality_floor", "agent_set", "USVEnv", "USVParams",
    # evaluation and its cache
    "EVAL_VERSION", "EPISODE_COLUMNS", "CACHE_TOLERANCE", "eval_seeds", "evaluate", "summarise", "load_agent",
    "agent_success", "cache_differences", "within_cache_tolerance", "cache_path", "evaluation_key", "cached_episodes",
    "evaluate_grid", "trajectories", "evaluate_side_by_side",
    # training and the sweep
    "build_ppo", "train_agent", "validation_score", "train_with_reward", "continue_with_disturbance", "TrainJob",
    "training_plan", "train_job", "train", "pretrained_seeds", "reward_episodes", "SWEEP_OPTIONS", "sweep_runs",
    "sweep_run_one", "sweep_episodes", "SWEEP",
    # the paper beside ours, claims
    "training_curves", "compare_with_paper", "compact_comparison", "sensitivity_table", "scenario_seeds",
    "missing_agents", "default_seeds", "CA2_MOST_98", "speed_clearance_correlation", "claims",
    # widgets' and exercises' computations (chapter-neutral, re-exported for notebook 04)
    "reward_field", "scripted_returns", "SCRIPTED_OFFSETS", "PPOBatch", "ppo_fixed_batch", "sb3_gae",
    # this module
    "run", "EXPERIMENT",
]
#: private helpers of the parts that tests and tools reach through this module (not part of the API)
_REEXPORTED_PRIVATE = (_both, _counts, _paper_counts, _paper_rate, _per_seed_rates, _rate_claim, _row_means,
                       _columns_to_frame, _eval_params, _evaluate_row, _frame_to_columns, _read_cache, _record_task,
                       _store_evaluation, _success, _success_params, _write_cache_entries, _ensure_cached,
                       _eval_for_record, _flag, _save_job_agent, _train_with_reward)


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        n_jobs: int = 1, cache: str = "update", cfg: Ch04Config | None = None) -> ExperimentResult:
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
    The config is resolved here, once: ``CONFIG(budget)``, or ``cfg`` when given (a test's small config).
    """
    from navlab.plotting import ch04 as plots

    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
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
        ep = evaluate_grid(scenario, sc_seeds, cfg, progress=progress, n_jobs=n_jobs, cache=cache)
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
        ep_t = evaluate_grid("CA1", [primary], cfg, progress=progress, n_jobs=n_jobs, cache=cache, ppo="tuned",
                             with_disturbance=False)
        ep_t.attrs = {}
        result.tables["CA1_tuned_episodes"] = ep_t
        base = episodes["CA1"][episodes["CA1"]["seed"] == primary]
        result.tables["CA1_ppo_sensitivity"] = sensitivity_table(base, ep_t)
    result.claims = claims(episodes)
    return result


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
# (notebook section 2b, Exercises 4 and 5: the student's GAE and clipped surrogate against SB3's own;
# the reference computations are chapter-neutral, in navlab.agents.sb3.reference)
def ppo_fixed_batch(seed: int = 0, n_steps: int = 256, perturbation: float = 0.1) -> PPOBatch:
    """Exercise 5's batch: ``n_steps`` steps of the chapter's PPO (SB3's defaults, :data:`PPO_SETTINGS`; one
    minibatch, one epoch, no advantage normalisation) in CA1 with agent C_1_1's weights, the action head
    changed by seeded noise of scale ``perturbation``, and SB3's clipped surrogate on it
    (:func:`navlab.agents.sb3.reference.ppo_fixed_batch` on the chapter's env)."""
    return _reference_ppo_batch(USVEnv(env_params("CA1", "C_1_1")), ppo_setting(None).kwargs(), seed=seed,
                                n_steps=n_steps, perturbation=perturbation)
