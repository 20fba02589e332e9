"""Chapter 02's training: one DQN per seed on a :class:`~navlab.experiments.ch02_config.Ch02Config`, resumable
in chunks at full, stored through :mod:`navlab.pretrained`.

The weights kept are those at ``cfg.keep_at`` (Table 4's 140 000 at full; training goes on to 200 000 so the
loss and Q curves show what comes after). A record keeps in ``extra``: ``train_seconds``, ``timesteps``,
``kept_at``, ``learning_rate``, the ``history`` rows ``[timestep, loss, max_q]``, the validation distance and
the ``quality_floor`` (plus ``resumed_at`` and ``checkpoint_every`` for a chunked run).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

from navlab.budget import agent_set_tag
from navlab.experiments.ch02_config import (CHAPTER, VALIDATION_START_OFFSET, Ch02Config, env_params_for, make_env,
                                            resolve_config)
from navlab.experiments.ch02_dqn import build_model, history_callback
from navlab.experiments.ch02_flights import evaluate, model_policy
from navlab.pretrained import agent_name, get_or_train, save_pretrained

__all__ = ["dqn_name", "quality_floor", "train_run_dir", "train_agent", "train", "get_agents"]


def dqn_name(seed: int, budget: str | None = "quick", observation: str = "depth") -> str:
    """``dqn_seed0`` for the quick set (smoke and quick), ``dqn_full_seed0`` for the full set
    (:func:`navlab.budget.agent_set`): the full agents ship beside the quick ones; ``dqn_rgb_seed0`` for an
    agent on the RGB state."""
    return agent_name("dqn", "rgb" if observation == "rgb" else "", agent_set_tag(budget), f"seed{seed}")


def quality_floor(budget: str, observation: str = "depth") -> dict:
    """What every shipped agent must reach on validation starts (a regression floor, well above
    straight flight's ~20 m but far below the reactive rule). RGB-state agents at quick barely learn
    (29-68 m on the validation starts: the finding of the state sensitivity, docs/ch02.md), so theirs is
    15 m: it still fails an agent that crashes within the first metres."""
    floor = 0.0 if budget == "smoke" else (30.0 if observation == "depth" else 15.0)
    return {"metric": "mean_distance_m", "min": floor, "episodes": 10, "starts_from": VALIDATION_START_OFFSET}


def train_run_dir(seed: int, budget: str | None = None) -> Path:
    """``results/ch02/train/<agent name>/`` (git-ignored; ``$NAVLAB_CH02_RUNS`` moves the root): the
    checkpoints of a chunked run (``Ch02Config.checkpoint_every``)."""
    import os

    from navlab.paths import REPO_ROOT

    root = os.environ.get("NAVLAB_CH02_RUNS")
    return (Path(root) if root else REPO_ROOT / "results" / "ch02" / "train") / dqn_name(seed, budget)


def _finish(model: Any, cfg: Ch02Config, seed: int, seconds: float, history: Sequence, extra: dict | None = None,
            observation: str = "depth") -> tuple[Any, dict]:
    floor = quality_floor(cfg.budget, observation)
    val = evaluate(model_policy(model), make_env(cfg, observation),
                   range(floor["starts_from"], floor["starts_from"] + floor["episodes"]))
    out = {"train_seconds": seconds, "timesteps": cfg.timesteps, "kept_at": cfg.keep_at,
           "learning_rate": cfg.learning_rate, "history": [list(h) for h in history],
           "validation_mean_distance_m": float(val["distance_m"].mean()),
           "quality_floor": floor}
    out.update(extra or {})
    return model, out


def _require_config(cfg: Any, where: str) -> Ch02Config:
    if not isinstance(cfg, Ch02Config):
        raise TypeError(f"{where} takes a Ch02Config (ch02.CONFIG(budget), or dataclasses.replace of one), "
                        f"got {cfg!r}")
    return cfg


def train_agent(cfg: Ch02Config, seed: int, progress: bool = False, run_dir: str | Path | None = None,
                chunk: int | None = None, observation: str = "depth"):
    """Train one DQN on ``cfg``; returns ``(model, extra)`` for the store.

    Where ``cfg.checkpoint_every`` sets a chunk (full; or ``chunk`` / ``run_dir`` given) the run trains in chunks
    inside :func:`train_run_dir` and resumes from its last chunk; ε decays over the whole run
    (:class:`~navlab.agents.sb3.checkpoint.RunProgressSchedule`), so a chunked run is the run one ``learn`` call
    would make. ``observation="rgb"`` trains on the colour state (one call).
    """
    cfg = _require_config(cfg, "train_agent")
    chunk = chunk if chunk is not None else cfg.checkpoint_every
    if (chunk is None and run_dir is None) or observation != "depth":
        from navlab.seeding import seed_everything

        seed_everything(seed)
        env = make_env(cfg, observation)
        env.reset(seed=seed)
        model = build_model(env, cfg, seed)
        cb = history_callback(cfg.log_every, cfg.keep_at, f"DQN seed {seed}", progress)
        t0 = time.perf_counter()
        model.learn(total_timesteps=cfg.timesteps, callback=cb)
        return _finish(model, cfg, seed, time.perf_counter() - t0, cb.history, observation=observation)
    from navlab.agents.sb3.checkpoint import run_lock

    folder = Path(run_dir) if run_dir is not None else train_run_dir(seed, cfg.budget)
    with run_lock(folder, "wait for it, or set $NAVLAB_CH02_RUNS to another folder"):
        return _train_chunked(cfg, seed, progress, folder, int(chunk or cfg.timesteps))


def _train_chunked(cfg: Ch02Config, seed: int, progress: bool, folder: Path, chunk: int) -> tuple[Any, dict]:
    import json

    import torch
    from stable_baselines3 import DQN

    from navlab.agents.sb3.checkpoint import RunProgressSchedule, end_chunk, load_checkpoint, read_run_state
    from navlab.fileio import atomic_save
    from navlab.seeding import seed_everything

    total, keep_at = int(cfg.timesteps), int(cfg.keep_at)
    kept_file = folder / "kept.pt"
    ident = {"seed": int(seed), "budget": cfg.budget, "env_params": env_params_for(cfg).to_dict(),
             "timesteps": total, "keep_at": keep_at, "learning_rate": cfg.learning_rate}
    state = read_run_state(folder, ident)
    env = make_env(cfg)
    if state is not None:
        done = int(state["steps_done"])
        model = load_checkpoint(DQN, folder, env, replay=done < total)
        seed_everything(seed + 7919 * (done // chunk + 1), env)
        state["resumed_at"].append(done)
    else:
        seed_everything(seed)
        env.reset(seed=seed)
        model = build_model(env, cfg, seed)
        state = {**json.loads(json.dumps(ident)), "steps_done": 0, "history": [], "wall_s": 0.0, "resumed_at": [],
                 "chunk_wall": []}
    base_schedule = model.exploration_schedule
    if isinstance(base_schedule, RunProgressSchedule):  # a resumed run saved the last chunk's wrapper
        base_schedule = base_schedule.schedule
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=int(state["steps_done"]), desc=f"DQN seed {seed}", leave=False)
    while state["steps_done"] < total:
        done = int(state["steps_done"])
        n = min(chunk, total - done)
        model.exploration_schedule = RunProgressSchedule(base_schedule, done, n, total)
        cb = history_callback(cfg.log_every, keep_at, f"DQN seed {seed}", False, restore=False)
        t0 = time.perf_counter()
        model.learn(total_timesteps=n, callback=cb, reset_num_timesteps=(done == 0))
        state["wall_s"] = round(state["wall_s"] + time.perf_counter() - t0, 1)
        state["steps_done"] = int(model.num_timesteps)
        state["history"] += [list(h) for h in cb.history]
        state["chunk_wall"].append([state["steps_done"], state["wall_s"]])
        if cb.kept is not None:
            atomic_save(lambda name: torch.save(cb.kept, name), kept_file, ".pt")
        end_chunk(model, folder, state, last=state["steps_done"] >= total)
        if bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    model.exploration_schedule = base_schedule
    if kept_file.exists():
        model.policy.load_state_dict(torch.load(kept_file))
    return _finish(model, cfg, seed, state["wall_s"], state["history"],
                   {"resumed_at": list(state["resumed_at"]), "checkpoint_every": chunk})


def train(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
          command: str | None = None, ship: bool = False, force: bool = False,
          observation: str = "depth", cfg: Ch02Config | None = None) -> list[Path]:
    """``navlab train ch02``: one DQN per seed, saved through the pretrained store (``observation="rgb"``: the
    RGB-state agents of the state sensitivity, ``dqn_rgb_seed<N>``). The config is ``CONFIG(budget)``
    unless ``cfg`` is given (a test's small config)."""
    from navlab.experiments.ch02_config import default_seeds

    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
    seeds = list(default_seeds(budget) if seeds is None else seeds)
    paths = []
    for seed in seeds:
        model, extra = train_agent(cfg, seed, progress, observation=observation)
        rgb = f" --set observation={observation}" if observation != "depth" else ""
        cmd = command or f"navlab train ch02 --budget {budget} --seed {seed}{rgb}{' --ship' if ship else ''}"
        paths.append(save_pretrained(model, CHAPTER, dqn_name(seed, budget, observation), command=cmd, seed=seed,
                                     budget=budget, env_params=env_params_for(cfg, observation).to_dict(),
                                     extra=extra, ship=ship, force=force))
    return paths


def get_agents(cfg: Ch02Config, seeds: Sequence[int], progress: bool = True,
               observation: str = "depth") -> dict[int, tuple[Any, Any]]:
    """seed → (model, record): the stored agent when one matches, else trained now on ``cfg`` (and saved in
    the user folder)."""
    cfg = _require_config(cfg, "get_agents")
    out = {}
    params = env_params_for(cfg, observation).to_dict()
    for seed in seeds:
        out[seed] = get_or_train(
            CHAPTER, dqn_name(seed, cfg.budget, observation), env_params=params,
            train_fn=lambda s=seed: train_agent(cfg, s, progress, observation=observation),
            budget=cfg.budget, seed=seed, command=f"navlab train ch02 --budget {cfg.budget} --seed {seed}",
            env=make_env(cfg, observation))
    return out
