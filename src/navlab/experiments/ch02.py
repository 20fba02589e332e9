"""Chapter 02: DQN from depth images with a 5 × 5 action grid, and the ultrasonic filter.

Study: Tu & Juang (2023), *UAV Path Planning and Obstacle Avoidance Based on Reinforcement
Learning in 3D Environments*, Actuators 12(2):57, §4.3–4.4, §5.2 (``shared/papers/002``).

What runs:

* **DQN** (Stable-Baselines3) on :class:`~navlab.envs.aero.AeroForestEnv` (depth image in, 25
  grid cells out). ``full`` = Table 4: 140 000 iterations (env steps), batch 32, γ = 0.95,
  learning rate 6·10⁻⁶, on the paper's 320 × 180 images; the run goes on to 200 000 steps so that
  the paper's "the loss diverges past 150 000 iterations" can be checked, and the agent kept is the
  one at 140 000 steps. ``quick`` = 36 × 64 images, 30 000 steps, learning rate 10⁻⁴ (at 6·10⁻⁶
  nothing is learnt in 30 000 steps; the trend needs the larger rate); ``smoke`` = a few hundred
  steps (numbers meaningless).
* **References** on the same fixed starts: random actions, straight flight (the centre cell),
  and a reactive rule (fly to the freest cell of the current image, ties to the smaller turn).
* **Scripted scenes** like Figs. 39–40: one tree straight ahead; two trees with a gap ahead.
* **Ultrasonic** (Table 1): the simulated HC-SR04 and the filter in both readings of "previous
  value", at the paper's distances 35–450 cm (the paper goes beyond the sensor's 400 cm spec).

The network: SB3's ``CnnPolicy`` with a small three-layer CNN (:class:`SmallDepthCNN`, 16-32-32
filters, 64 features) instead of NatureCNN, so that an agent file is ~0.5 MB rather than ~1.8 MB;
the paper's own network (Fig. 22, 227 × 227 × 3 input) is not specified further.

The chapter's code, by job (this module re-exports every public name, so ``ch02.X`` reads as before):

* :mod:`~navlab.experiments.ch02_config` — :class:`Ch02Config`, :data:`CONFIG` (one frozen config per budget),
  the env of a config;
* :mod:`~navlab.experiments.ch02_dqn` — the network, the SB3 model, the TD loss on a replay batch, the history;
* :mod:`~navlab.experiments.ch02_flights` — reference policies, flights, scripted scenes, the ultrasonic filter;
* :mod:`~navlab.experiments.ch02_train` — training (resumable at full), agent names, the store;
* :mod:`~navlab.experiments.ch02_claims` — the claims;
* here — the evaluation frames, :func:`run`, the state comparison and :data:`EXPERIMENT`.

:func:`run`, :func:`train` and :func:`state_comparison` resolve the config once (``CONFIG(budget)``, or a
``cfg`` a test builds with ``dataclasses.replace(CONFIG.smoke, ...)``) and pass it down.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import pandas as pd
import torch

from navlab import claims as C
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.experiments.ch02_claims import _per_seed, _scaled_loss, _window_means  # noqa: F401  (tests read them here)
from navlab.experiments.ch02_claims import loss_diverges, make_claims
from navlab.experiments.ch02_config import (CHAPTER, CONFIG, EVAL_START_OFFSET, PAPER_DISTANCES_CM, STATES,
                                            STUDY, VALIDATION_START_OFFSET, Ch02Config, as_config, default_seeds,
                                            env_params_for, make_env, resolve_config)
from navlab.experiments.ch02_dqn import (SmallDepthCNN, build_model, history_callback, replay_batch, sb3_loss_on_batch,
                                         td_loss)
from navlab.experiments.ch02_flights import (Flight, Policy, evaluate, fly, fly_scene, model_policy, q_reward_ranking,
                                             random_policy, reactive_policy, reading_time_bound, scene_env, scene_offsets,
                                             scene_success, scene_world, straight_policy, tracking_trace,
                                             ultrasonic_summary, ultrasonic_table)
from navlab.experiments.ch02_train import dqn_name, get_agents, quality_floor, train, train_agent, train_run_dir

__all__ = [
    "CHAPTER", "STUDY", "PAPER_DISTANCES_CM", "Ch02Config", "CONFIG", "STATES", "EVAL_START_OFFSET",
    "VALIDATION_START_OFFSET", "as_config", "resolve_config", "env_params_for", "make_env", "default_seeds",
    "SmallDepthCNN", "build_model", "replay_batch", "td_loss", "sb3_loss_on_batch", "history_callback",
    "Policy", "random_policy", "straight_policy", "reactive_policy", "model_policy", "Flight", "fly", "evaluate",
    "scene_world", "scene_env", "fly_scene", "scene_offsets", "scene_success", "ultrasonic_table",
    "ultrasonic_summary", "tracking_trace", "reading_time_bound", "dqn_name", "quality_floor", "train_run_dir",
    "train_agent", "train", "get_agents", "loss_diverges", "make_claims", "history_frame", "evaluation_frame",
    "scene_frame", "summary_frame", "state_comparison", "run", "agent_quality", "EXPERIMENT",
]


# ----------------------------------------------------------------------------------------------
# the experiment
def history_frame(agents: dict[int, tuple[Any, Any]]) -> pd.DataFrame:
    rows = []
    for seed, (_m, rec) in agents.items():
        for t, loss, maxq in rec.extra.get("history", []):
            rows.append({"seed": seed, "timestep": int(t), "loss": float(loss), "max_q": float(maxq)})
    return pd.DataFrame(rows, columns=["seed", "timestep", "loss", "max_q"])


def evaluation_frame(agents: dict[int, tuple[Any, Any]], cfg: Ch02Config, seeds: Sequence[int],
                     progress: bool = False) -> pd.DataFrame:
    """Every policy on the same fixed starts (``cfg.n_starts``); DQN and random once per seed, straight and
    reactive (deterministic) once, repeated for each seed so that every method has one value per seed."""
    env = make_env(cfg)
    starts = range(EVAL_START_OFFSET, EVAL_START_OFFSET + cfg.n_starts)
    frames = []
    det = {"straight": evaluate(straight_policy, env, starts, progress, "straight"),
           "reactive": evaluate(reactive_policy, env, starts, progress, "reactive")}
    for seed in seeds:
        for name, df in det.items():
            frames.append(df.assign(policy=name, seed=seed))
        frames.append(evaluate(random_policy(seed), env, starts, progress, f"random {seed}").assign(policy="random", seed=seed))
        model = agents[seed][0]
        frames.append(evaluate(model_policy(model), env, starts, progress, f"DQN {seed}").assign(policy="dqn", seed=seed))
    return pd.concat(frames, ignore_index=True)


#: states per seed for the Q-ranking claim: greedy flights from the first evaluation starts, at most 100 steps each
RANKING_STARTS, RANKING_STEPS = 10, 100


def ranking_frame(agents: dict[int, tuple[Any, Any]], cfg: Ch02Config, seeds: Sequence[int]) -> pd.DataFrame:
    """Per seed, :func:`q_reward_ranking` of its DQN on greedy flights from the first ``RANKING_STARTS`` evaluation
    starts (one row per state: ``seed, start, step, rho, rho_shuffled``)."""
    from navlab.agents.sb3.inference import q_function

    env = make_env(cfg)
    starts = range(EVAL_START_OFFSET, EVAL_START_OFFSET + min(cfg.n_starts, RANKING_STARTS))
    frames = []
    for seed in seeds:
        model = agents[seed][0]
        frames.append(q_reward_ranking(q_function(model), env, starts, seed=seed,
                                       max_steps=RANKING_STEPS).assign(seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["seed", "rho", "rho_shuffled"])


def scene_frame(agents: dict[int, tuple[Any, Any]], cfg: Ch02Config, seeds: Sequence[int]) -> pd.DataFrame:
    """Scripted scenes × ``cfg.scene_variants`` offsets: straight and reactive (deterministic) once, repeated
    per seed; the DQN of each seed."""
    rows = []
    offsets = scene_offsets(cfg.scene_variants)
    policies: dict[str, Policy] = {"straight": straight_policy, "reactive": reactive_policy}
    for scene in ("one_tree", "two_trees"):
        for off in offsets:
            for name, pol in policies.items():
                f = fly_scene(pol, scene, float(off), cfg)
                for seed in seeds:
                    rows.append({"scene": scene, "offset_m": float(off), "policy": name, "seed": seed,
                                 "success": scene_success(f), "collided": f.collided})
            for seed in seeds:
                f = fly_scene(model_policy(agents[seed][0]), scene, float(off), cfg)
                rows.append({"scene": scene, "offset_m": float(off), "policy": "dqn", "seed": seed,
                             "success": scene_success(f), "collided": f.collided})
    return pd.DataFrame(rows)


def summary_frame(ev: pd.DataFrame) -> pd.DataFrame:
    """Per policy: mean distance over seeds (± std of the per-seed means) and collision-free flights
    pooled over seeds with a Wilson 95 % interval."""
    rows = []
    for pol, g in ev.groupby("policy", sort=False):
        per_seed = g.groupby("seed")["distance_m"].mean()
        k, n = int(g["collision_free"].sum()), len(g)
        lo, hi = C.wilson_interval(k, n)
        rows.append({"policy": pol, "mean_distance_m": per_seed.mean(), "std_over_seeds": per_seed.std(ddof=0),
                     "mean_reach_m": g["reach_m"].mean(),
                     "collision_free": k, "flights": n, "collision_free_rate": k / n, "wilson_lo": lo, "wilson_hi": hi})
    return pd.DataFrame(rows)


def state_comparison(budget: str | None, seeds: Sequence[int], progress: bool = False,
                     cfg: Ch02Config | None = None) -> pd.DataFrame:
    """The state sensitivity (§4.3 vs §4.2/§6): DQN on the depth state and on the RGB state, each seed's agent
    flown from the same fixed evaluation starts; one row per state and seed: mean distance (m), collision-free
    flights / flights. Rewards come from the depth image in both (only the network's input differs).
    The config is ``CONFIG(budget)`` unless ``cfg`` is given."""
    cfg = resolve_config(budget, cfg)
    starts = range(EVAL_START_OFFSET, EVAL_START_OFFSET + cfg.n_starts)
    rows = []
    for observation in STATES:
        agents = get_agents(cfg, seeds, progress, observation=observation)
        env = make_env(cfg, observation)
        for seed in seeds:
            ev = evaluate(model_policy(agents[seed][0]), env, starts, progress, f"DQN {observation} {seed}")
            rows.append({"state": observation, "seed": seed, "mean_distance_m": float(ev["distance_m"].mean()),
                         "collision_free": int(ev["collision_free"].sum()), "flights": len(ev),
                         "source": agents[seed][1].source})
    return pd.DataFrame(rows)


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        cfg: Ch02Config | None = None) -> ExperimentResult:
    """Agents (stored or trained), evaluation on fixed starts, scenes, Table 1, claims, figures.

    The config is resolved here, once: ``CONFIG(budget)``, or ``cfg`` when given (a test's small config)."""
    from navlab.plotting import ch02 as P

    torch.set_num_threads(1)
    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
    seeds = list(default_seeds(budget) if seeds is None else seeds)
    agents = get_agents(cfg, seeds, progress)
    hist = history_frame(agents)
    ev = evaluation_frame(agents, cfg, seeds, progress)
    summary = summary_frame(ev)
    scenes = scene_frame(agents, cfg, seeds)
    ranking = ranking_frame(agents, cfg, seeds)
    us_raw = ultrasonic_table(cfg.ultrasonic_repeats, cfg.ultrasonic_readings, cfg.ultrasonic_warmup)
    us = ultrasonic_summary(us_raw)
    claims = make_claims(cfg, ev, hist, scenes, us_raw, ranking)
    env = make_env(cfg)
    flights = {name: fly(pol, env, 0) for name, pol in
               (("random", random_policy(seeds[0])), ("straight", straight_policy), ("reactive", reactive_policy),
                ("dqn", model_policy(agents[seeds[0]][0])))}
    env.reset(options={"start": 0})
    figures = {
        "training_curves": P.training_curves(hist),
        "depth_grid": P.depth_with_grid(env.depth, env.cell_rewards(), env.params),
        "trajectories": P.trajectories(env.world, flights),
        "table1": P.table1_side_by_side(us),
        "distance_by_policy": P.distance_by_policy(ev),
    }
    tables = {"evaluation": ev, "summary": summary, "scenes": scenes, "history": hist, "q_ranking": ranking,
              "ultrasonic_raw": us_raw, "ultrasonic": us}
    return ExperimentResult(CHAPTER, budget, seeds, tables=tables, figures=figures, claims=claims,
                            extra={"agents": agents, "flights": flights})


def agent_quality(record: Any, episodes: int) -> float:
    """The quality-floor metric of a stored agent: mean distance (m) over ``episodes`` validation
    starts (disjoint from the evaluation starts), on the env of the agent's budget."""
    from navlab.pretrained import load_record_model

    cfg = CONFIG(record.budget)
    observation = record.env_params.get("observation", "depth")
    model = load_record_model(record, env_params_for(cfg, observation).to_dict())
    start = int(record.extra.get("quality_floor", {}).get("starts_from", VALIDATION_START_OFFSET))
    ev = evaluate(model_policy(model), make_env(cfg, observation), range(start, start + int(episodes)))
    return float(ev["distance_m"].mean())


def _train_cli(budget: str, seeds: Sequence[int], progress: bool, command: str, ship: bool = False,
               force: bool = False, options: dict[str, str] | None = None) -> list[Path]:
    """``navlab train ch02 [--set observation=rgb]``: the chapter's depth agents, or the RGB-state ones."""
    opts = dict(options or {})
    observation = opts.pop("observation", "depth")
    if opts:
        raise ValueError(f"unknown ch02 training option(s) {sorted(opts)}; ch02 takes observation=depth|rgb")
    if observation not in STATES:
        raise ValueError(f"observation must be one of {', '.join(STATES)}, got {observation!r}")
    # the RGB agents' records get train()'s one-seed command each (navlab train ch02 ... --set observation=rgb)
    return train(budget, seeds, progress, command if observation == "depth" else None, ship=ship, force=force,
                 observation=observation)


EXPERIMENT = Experiment(
    name=CHAPTER,
    title="DQN from depth images (5 × 5 action grid) vs references; HC-SR04 median filter (Tu & Juang 2023 §4)",
    study=STUDY,
    run=run,
    default_seeds=default_seeds,
    train=_train_cli,
    key_figures=("training_curves", "trajectories", "table1"),
    agent_quality=agent_quality,
)

