"""Chapter 06's training: each agent through the curriculum elementary → intermediate → advanced, resumable in
chunks at full, its histories bounded, stored through :mod:`navlab.pretrained`.

:func:`train_agent` runs the curriculum of a :class:`~navlab.experiments.ch06_config.Ch06Config` (at full 120k +
50k + 50k steps), each stage opening with ``random_steps`` uniform actions and no updates (the paper's 10k), Adam,
lr 3e-4, γ 0.99; it records the actor loss after every update and stores its smoothness statistic plus a binned
curve (:func:`compact_history`, at most 400 rows per history). :func:`train` (``navlab train ch06``) writes every
agent through :mod:`navlab.pretrained`; with ``--ship`` it ships a matching user-trained agent instead of training
again (:func:`ship_user_agent`).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from navlab.agents.safersac.fper import FPERReplayBuffer
from navlab.agents.sb3.callbacks import EpisodeRecorder, LossRecorder
from navlab.envs.aero.ch06 import CURRICULUM
from navlab.experiments.ch06_config import (AGENTS, CHAPTER, Ch06Config, agent_key, agents_for_seed, build_model,
                                            file_name, make_env, model_class, recorded_env_params, resolve_config)
from navlab.experiments.ch06_eval import quality_floor
from navlab.pretrained import find_pretrained, get_or_train, save_pretrained

__all__ = ["train_run_dir", "train_agent", "HISTORY_POINTS", "roughness", "compact_history", "record_roughness",
           "compact_records", "get_agent", "available_agent", "ship_user_agent", "train"]


def train_run_dir(name: str, seed: int, budget: str | None = None) -> Path:
    """``results/ch06/train/<agent file name>/`` (git-ignored; ``$NAVLAB_CH06_RUNS`` moves the root): the
    checkpoints of a chunked training run (``Ch06Config.checkpoint_every``)."""
    import os

    from navlab.paths import REPO_ROOT

    root = os.environ.get("NAVLAB_CH06_RUNS")
    return (Path(root) if root else REPO_ROOT / "results" / "ch06" / "train") / file_name(name, seed, budget)


def _stage_of(step: int, stage_steps: Sequence[int]) -> int:
    """Index of the curriculum stage that timestep ``step`` (steps done so far) falls in."""
    edges = np.cumsum(stage_steps)
    return int(min(np.searchsorted(edges, step, side="right"), len(stage_steps) - 1))


def train_agent(name: str, seed: int, cfg: Ch06Config, progress: bool = False,
                run_dir: str | Path | None = None, chunk: int | None = None) -> tuple[Any, dict]:
    """Train agent ``name`` through the curriculum of ``cfg``; returns ``(model, extra)`` (histories, timing).

    Each stage opens with ``random_steps`` uniform actions and no updates. Where ``cfg.checkpoint_every`` sets
    a chunk (full; or ``chunk`` / ``run_dir`` are given) the run is resumable: it trains in chunks inside
    :func:`train_run_dir` (or ``run_dir``) and after each writes ``latest.zip``, ``latest_replay.pkl`` and
    ``state.json`` (steps done, stage starts, the full loss and episode histories); a call that finds them
    continues from the last chunk. A resumed run is not bit-identical to an uninterrupted one (the episode in
    progress is cut, the perception tracker and the random generators restart from a seed derived from the
    steps done); ``extra["resumed_at"]`` lists where. SaferSAC's β annealing follows the stage
    (``SaferSAC.beta_span``), not the chunk.
    """
    import torch

    torch.set_num_threads(1)
    if not isinstance(cfg, Ch06Config):
        raise TypeError(f"train_agent takes a Ch06Config (ch06.CONFIG(budget)), got {cfg!r}")
    chunk = chunk if chunk is not None else cfg.checkpoint_every
    if chunk is None and run_dir is None:
        return _train_in_one_go(name, seed, cfg, progress)
    from navlab.agents.sb3.checkpoint import run_lock

    folder = Path(run_dir) if run_dir is not None else train_run_dir(name, seed, cfg.budget)
    with run_lock(folder, "wait for it, or set $NAVLAB_CH06_RUNS to another folder"):
        return _train_chunked(name, seed, cfg, progress, folder, int(chunk or max(cfg.stage_steps)))


def _train_in_one_go(name: str, seed: int, cfg: Ch06Config, progress: bool) -> tuple[Any, dict]:
    from navlab.seeding import seed_everything

    spec = AGENTS[name]
    seed_everything(seed)
    env = make_env(spec, cfg, CURRICULUM[0])
    model = build_model(spec, env, cfg, seed)
    losses, episodes = LossRecorder(), EpisodeRecorder()
    stage_start: list[int] = []
    t0 = time.perf_counter()
    for i, level in enumerate(CURRICULUM):
        if i > 0:
            model.set_env(make_env(spec, cfg, level))
            model.learning_starts = model.num_timesteps + cfg.random_steps  # random actions, no updates
        stage_start.append(int(model.num_timesteps))
        model.learn(cfg.stage_steps[i], callback=[losses, episodes], reset_num_timesteps=(i == 0),
                    progress_bar=progress)
    seconds = time.perf_counter() - t0
    extra = _train_extra(name, cfg, seconds, stage_start, losses.history, episodes.episodes)
    if isinstance(model.replay_buffer, FPERReplayBuffer):
        extra["buffer_sizes"] = model.replay_buffer.buffer_sizes()
    return model, compact_history(extra)


def _train_extra(name: str, cfg: Ch06Config, seconds: float, stage_start: Sequence[int], losses: Sequence,
                 episodes: Sequence) -> dict[str, Any]:
    return {
        "agent": name, "label": AGENTS[name].label, "train_seconds": round(seconds, 1),
        "steps_per_second": round(sum(cfg.stage_steps) / max(seconds, 1e-9), 2),
        "stage_start": [int(x) for x in stage_start], "curriculum": list(CURRICULUM), "config": cfg.as_dict(),
        "actor_loss": [[int(t), float(a)] for t, a, *_ in losses],
        "train_episodes": [[int(t), float(r), str(o)] for t, r, o in episodes],
    }


def _train_chunked(name: str, seed: int, cfg: Ch06Config, progress: bool, folder: Path, chunk: int
                   ) -> tuple[Any, dict]:
    import json

    from navlab.agents.sb3.checkpoint import end_chunk, load_checkpoint, read_run_state
    from navlab.seeding import seed_everything

    spec = AGENTS[name]
    total = int(sum(cfg.stage_steps))
    starts = [int(x) for x in np.concatenate([[0], np.cumsum(cfg.stage_steps)[:-1]])]
    training = {k: v for k, v in cfg.as_dict().items() if k != "eval_episodes"}  # evaluation may change later
    ident = {"agent": name, "seed": int(seed), "budget": cfg.budget, "config": training,
             "env_params": recorded_env_params(spec, cfg)}
    state = read_run_state(folder, ident)
    if state is not None:
        done = int(state["steps_done"])
        env = make_env(spec, cfg, CURRICULUM[_stage_of(done, cfg.stage_steps)])
        model = load_checkpoint(model_class(spec), folder, env, replay=done < total)
        if done < total and isinstance(model.replay_buffer, FPERReplayBuffer):
            model.replay_buffer.clear_staged()  # the cut episode never ends
        seed_everything(seed + 7919 * (done // chunk + 1), env)
        state["resumed_at"].append(done)
    else:
        seed_everything(seed)
        env = make_env(spec, cfg, CURRICULUM[0])
        model = build_model(spec, env, cfg, seed)
        state = {**json.loads(json.dumps(ident)), "steps_done": 0, "stage_start": [], "actor_loss": [], "train_episodes": [],
                 "wall_s": 0.0, "resumed_at": [], "chunk_wall": []}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=int(state["steps_done"]), desc=f"{spec.label} seed {seed}", leave=False)
    while state["steps_done"] < total:
        done = int(state["steps_done"])
        stage = _stage_of(done, cfg.stage_steps)
        stage_end = starts[stage] + cfg.stage_steps[stage]
        if done == starts[stage]:  # a stage opens: its level, random actions without updates
            if stage > 0:
                model.set_env(make_env(spec, cfg, CURRICULUM[stage]))
            model.learning_starts = starts[stage] + cfg.random_steps
            state["stage_start"].append(starts[stage])
        if spec.algorithm == "safersac":
            model.beta_span = (starts[stage], stage_end)  # β annealed over the stage, as one learn() call would
        n = min(chunk, stage_end - done)
        losses, episodes = LossRecorder(), EpisodeRecorder()
        t0 = time.perf_counter()
        model.learn(n, callback=[losses, episodes], reset_num_timesteps=(done == 0), progress_bar=False)
        state["wall_s"] = round(state["wall_s"] + time.perf_counter() - t0, 1)
        state["steps_done"] = int(model.num_timesteps)
        state["actor_loss"] += [[int(t), float(a)] for t, a, _ in losses.history]
        state["train_episodes"] += [[int(t), float(r), str(o)] for t, r, o in episodes.episodes]
        state["chunk_wall"].append([state["steps_done"], state["wall_s"]])
        if isinstance(model.replay_buffer, FPERReplayBuffer):
            state["buffer_sizes"] = model.replay_buffer.buffer_sizes()
        end_chunk(model, folder, state, last=state["steps_done"] >= total)
        if bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    extra = _train_extra(name, cfg, state["wall_s"], state["stage_start"], state["actor_loss"],
                         state["train_episodes"])
    extra["resumed_at"] = list(state["resumed_at"])
    extra["checkpoint_every"] = chunk
    if "buffer_sizes" in state:
        extra["buffer_sizes"] = state["buffer_sizes"]
    return model, compact_history(extra)


# ---------------------------------------------------------------------------------------------- histories
HISTORY_POINTS = 400
"""At most this many rows of each training history go into an agent's record (``compact_history``)."""


def roughness(actor_loss: Sequence[Sequence[float]], start: int = 0, stop: float = math.inf) -> float:
    """Std of the step-to-step change of the actor loss for timesteps in ``[start, stop)`` (Fig. 6's "smoothness").

    ``actor_loss``: the *full* per-update history, rows ``(timestep, loss)``; a record keeps only a binned
    curve, so the statistic is computed at training time (:func:`compact_history`) and read back with
    :func:`record_roughness`.
    """
    arr = np.asarray([row[1] for row in actor_loss if start <= row[0] < stop], float)
    return float(np.std(np.diff(arr))) if arr.size > 2 else float("nan")


def _bins(n: int, n_bins: int) -> list[np.ndarray]:
    return [b for b in np.array_split(np.arange(n), min(n, n_bins)) if len(b)]


def _sig(x: float, digits: int = 5) -> float | None:
    return float(f"{x:.{digits}g}") if np.isfinite(x) else None


def compact_history(extra: Mapping[str, Any], max_points: int = HISTORY_POINTS) -> dict[str, Any]:
    """A record's ``extra`` with its training histories bounded to ``max_points`` rows each.

    * ``actor_loss_roughness``: :func:`roughness` of the **full** per-update history, per curriculum stage
      (``{"elementary": ..., "intermediate": ..., "advanced": ...}``; the smoothness claim uses "advanced");
      ``actor_loss_updates``: how many updates the full history had.
    * ``actor_loss``: rows ``[timestep, mean, std]`` of consecutive updates binned within each stage (bins per
      stage in proportion to its updates; ``timestep`` = the bin's last update; mean to 5 significant digits,
      std to 3) — at most ``max_points`` rows.
    * ``train_episodes``: kept as ``[timestep, return, outcome]`` per episode up to ``max_points`` episodes;
      beyond, binned into ``[last timestep, mean return, fraction of goals reached]`` rows (5 significant digits).
    * ``history_format`` says which of these forms each key holds.

    Idempotent: an ``extra`` already compacted (it has ``actor_loss_roughness``) is returned unchanged (a copy).
    """
    out = dict(extra)
    if "actor_loss_roughness" in out:
        return out
    full = [(int(t), float(a)) for t, a, *_ in out.get("actor_loss", [])]
    starts = [int(s) for s in out.get("stage_start", [0])] or [0]
    names = list(out.get("curriculum", [])) or [f"stage{i}" for i in range(len(starts))]
    edges = starts[1:] + [math.inf]
    rough = {n: roughness(full, a, b) for n, a, b in zip(names, starts, edges)}
    out["actor_loss_roughness"] = {n: (v if np.isfinite(v) else None) for n, v in rough.items()}
    out["actor_loss_updates"] = len(full)
    rows: list[list[Any]] = []
    t = np.asarray([r[0] for r in full], float)
    a = np.asarray([r[1] for r in full], float)
    for lo, hi in zip(starts, edges):
        idx = np.flatnonzero((t >= lo) & (t < hi))
        if not len(idx):
            continue
        n_bins = max(1, int(max_points * len(idx) / max(len(full), 1)))
        for b in _bins(len(idx), n_bins):
            sel = idx[b]
            rows.append([int(t[sel[-1]]), _sig(a[sel].mean()), _sig(a[sel].std(), 3)])
    out["actor_loss"] = rows[:max_points]
    eps = list(out.get("train_episodes", []))
    fmt = {"actor_loss": f"[timestep, mean, std] of consecutive updates binned within each stage, <= {max_points} rows; "
                         "full history summarised in actor_loss_roughness"}
    if len(eps) > max_points:
        out["train_episodes"] = [[int(eps[b[-1]][0]), _sig(float(np.mean([eps[i][1] for i in b]))),
                                  _sig(float(np.mean([eps[i][2] == "target_reached" for i in b])), 3)]
                                 for b in _bins(len(eps), max_points)]
        fmt["train_episodes"] = f"[last timestep, mean return, fraction reaching the goal] per bin of {len(eps)} episodes"
    else:
        out["train_episodes"] = [list(e) for e in eps]
        fmt["train_episodes"] = "[timestep, return, outcome] per episode"
    out["history_format"] = fmt
    return out


def record_roughness(extra: Mapping[str, Any], stage: str = "advanced") -> float:
    """The actor-loss roughness of ``stage`` from a record's ``extra`` (stored statistic, else the full history)."""
    stored = extra.get("actor_loss_roughness")
    if stored is not None:
        v = stored.get(stage)
        return float(v) if v is not None else float("nan")
    names = list(extra.get("curriculum", CURRICULUM))
    starts = list(extra.get("stage_start", [0]))
    i = names.index(stage) if stage in names else len(starts) - 1
    stop = starts[i + 1] if i + 1 < len(starts) else math.inf
    return roughness(extra.get("actor_loss", []), starts[i], stop)


def compact_records(source: str = "shipped", max_points: int = HISTORY_POINTS) -> list[Path]:
    """Rewrite the ch06 records (``.json``) of ``source`` ("shipped"/"user") with bounded histories.

    The agents' ``.zip`` files are not touched; every other key of a record stays as it is. Command:
    ``python -m navlab.experiments.ch06 compact-records [--source user]``. Returns the rewritten paths.
    """
    import json

    from navlab.fileio import atomic_write_text
    from navlab.pretrained import list_pretrained

    written = []
    for rec in list_pretrained(CHAPTER, source=source):
        path = rec.path.with_suffix(".json")
        meta = json.loads(path.read_text())
        if "actor_loss_roughness" in meta.get("extra", {}):
            continue
        meta["extra"] = compact_history(meta["extra"], max_points)
        atomic_write_text(path, json.dumps(meta, indent=2, sort_keys=True) + "\n")
        written.append(path)
    return written


def get_agent(name: str, seed: int, cfg: Ch06Config, progress: bool = False, command: str | None = None,
              ship: bool = False) -> tuple[Any, Any]:
    """The pretrained agent (user-trained first, then shipped) or one trained now on ``cfg``; ``(model, record)``."""
    spec, budget = AGENTS[name], cfg.budget

    def fn():
        model, extra = train_agent(name, seed, cfg, progress)
        extra["quality_floor"] = quality_floor(model, name, cfg)
        return model, extra
    return get_or_train(CHAPTER, file_name(name, seed, budget), env_params=recorded_env_params(spec, cfg), train_fn=fn,
                        budget=budget, seed=seed, command=command or f"navlab train ch06 --budget {budget} --seed {seed}",
                        ship=ship)


def available_agent(name: str, seed: int, cfg: Ch06Config) -> Any | None:
    """The stored record of ``name``/``seed`` usable with ``cfg`` (trained at its budget or larger, same env), else
    None."""
    from navlab.budget import BUDGETS
    from navlab.pretrained import diff_params

    rec = find_pretrained(CHAPTER, file_name(name, seed, cfg.budget))
    if rec is None or BUDGETS.index(rec.budget) < BUDGETS.index(cfg.budget):
        return None
    if diff_params(rec.env_params, recorded_env_params(AGENTS[name], cfg)):
        return None
    return rec


def _usable(rec: Any, name: str, cfg: Ch06Config) -> bool:
    from navlab.pretrained import diff_params

    return (rec is not None and rec.budget == cfg.budget
            and not diff_params(rec.env_params, recorded_env_params(AGENTS[name], cfg)))


def ship_user_agent(rec: Any, command: str, cfg: Ch06Config) -> Path:
    """Copy a user-trained agent into the shipped set through the store (``save_pretrained(..., ship=True)``).

    The model is loaded (after the env-parameter check) and saved again; its record keeps the command, seed,
    budget and env parameters that produced it, its histories are compacted (:func:`compact_history`), and
    ``extra["shipped"]`` notes the shipping command and where the agent came from. ``cfg``: the config the
    record was trained with (its env parameters are checked against it).
    """
    from navlab.pretrained import load_record_model

    name = agent_key(rec.name)
    model = load_record_model(rec, recorded_env_params(AGENTS[name], cfg))
    extra = compact_history(rec.extra)
    extra["shipped"] = {"command": command, "from": f"results/pretrained/{CHAPTER}/{rec.path.name}"}
    return save_pretrained(model, CHAPTER, rec.name, command=rec.command, seed=rec.seed, budget=rec.budget,
                           env_params=rec.env_params, extra=extra, ship=True)


def train(budget: str | None, seeds: Sequence[int], progress: bool = True, command: str = "navlab train ch06",
          ship: bool = False, force: bool = False, agents: Sequence[str] | None = None,
          cfg: Ch06Config | None = None) -> list[Path]:
    """Train (and record) the agents of Tables 1-3 for each seed; returns the ``.zip`` paths.

    ``agents`` defaults to :func:`agents_for_seed` (at quick, seeds other than 0 train Table 1's three methods).
    Resumable: an agent already recorded in the target folder at this budget with these env parameters is
    kept (``force=True`` retrains it). With ``ship=True`` a matching user-trained agent (same budget, same
    env parameters) is shipped as it is (:func:`ship_user_agent`) instead of being trained again. The config is
    ``CONFIG(budget)``, resolved once, unless ``cfg`` is given (a test's small config).
    """
    cfg = resolve_config(budget, cfg)
    budget = cfg.budget
    written = []
    for seed in seeds:
        for name in (agents or agents_for_seed(budget, seed)):
            spec = AGENTS[name]
            rec = find_pretrained(CHAPTER, file_name(name, seed, budget), "shipped" if ship else "user")
            if not force and _usable(rec, name, cfg):
                written.append(rec.path)
                continue
            user = find_pretrained(CHAPTER, file_name(name, seed, budget), "user") if ship else None
            if not force and _usable(user, name, cfg):
                written.append(ship_user_agent(user, command, cfg))
                continue
            model, extra = train_agent(name, seed, cfg, progress)
            extra["quality_floor"] = quality_floor(model, name, cfg)
            written.append(save_pretrained(model, CHAPTER, file_name(name, seed, budget),
                                           command=command, seed=seed,
                                           budget=budget, env_params=recorded_env_params(spec, cfg), extra=extra,
                                           ship=ship, force=force))
    return written
