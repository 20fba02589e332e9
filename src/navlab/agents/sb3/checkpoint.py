"""Checkpoints of an SB3 off-policy run that is trained in chunks: the model, its replay buffer, a lock.

A paper-scale run takes hours; it is trained in chunks and after each chunk the model (``.zip``, without the
buffer) and the replay buffer (``_replay.pkl``) are written atomically, so a session that ends loses at most
one chunk. :func:`run_lock` keeps two processes from training the same run folder. Chapter 05's DDPG runs and
chapter 06's SAC / TD3 / SaferSAC runs use both. :func:`rolled_back` is the in-memory counterpart: gradient
steps taken inside it leave no trace (chapter 02 reads SB3's own DQN loss on a given batch that way).
"""

from __future__ import annotations

import contextlib
import copy
from pathlib import Path
from typing import Any, Iterator

from navlab.fileio import atomic_save

__all__ = ["run_lock", "save_checkpoint", "replay_path", "RunProgressSchedule", "read_run_state", "load_checkpoint",
           "end_chunk", "rolled_back"]


@contextlib.contextmanager
def run_lock(folder: str | Path, hint: str = "wait for it") -> Iterator[Path]:
    """Hold an exclusive, non-blocking lock on ``folder`` (created); a second holder gets a ``RuntimeError``.

    ``hint`` ends the error message (what the user can do instead, e.g. "set $NAVLAB_CH05_RUNS ...").
    """
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise RuntimeError(f"run {folder} is being trained by another process; {hint}") from None
        try:
            yield folder
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def replay_path(model_path: str | Path) -> Path:
    """Where :func:`save_checkpoint` puts the replay buffer of ``model_path``: ``<stem>_replay.pkl`` beside it."""
    p = Path(model_path)
    return p.with_name(p.stem + "_replay.pkl")


def save_checkpoint(model: Any, path: str | Path, replay: bool = False) -> Path:
    """Write ``model`` to ``path`` (``.zip``, without replay/rollout buffers) atomically, and with ``replay``
    its replay buffer to :func:`replay_path` (``model.save_replay_buffer``). Returns ``path``."""
    path = Path(path)
    atomic_save(lambda name: model.save(name, exclude=["replay_buffer", "rollout_buffer"]), path, ".zip")
    if replay:
        atomic_save(model.save_replay_buffer, replay_path(path), ".pkl")
    return path


class RunProgressSchedule:
    """An SB3 schedule (a function of *progress remaining*) read over a whole run trained in chunks.

    SB3 computes progress remaining per ``learn()`` call, so a schedule such as DQN's ε decay would restart with
    every chunk. Wrapping it as ``RunProgressSchedule(schedule, start, length, total)`` for a call that trains
    timesteps ``start .. start + length`` of a run of ``total`` makes it see the run's progress instead:
    ``schedule(1 - (start + (1 - p) · length) / total)`` for the call's own progress remaining ``p``.
    """

    def __init__(self, schedule: Any, start: int, length: int, total: int):
        if length < 1 or total < 1 or not 0 <= start <= total:
            raise ValueError(f"RunProgressSchedule: need 0 <= start <= total, length >= 1; got {start}, {length}, {total}")
        self.schedule = schedule.schedule if isinstance(schedule, RunProgressSchedule) else schedule
        self.start, self.length, self.total = int(start), int(length), int(total)

    def __call__(self, progress_remaining: float) -> float:
        done = self.start + (1.0 - progress_remaining) * self.length
        return self.schedule(1.0 - done / self.total)


# ---------------------------------------------------------------------------------------------- chunked runs
LATEST, STATE = "latest.zip", "state.json"


def read_run_state(folder: str | Path, ident: dict[str, Any]) -> dict[str, Any] | None:
    """The ``state.json`` of a run folder that holds a checkpoint (``None`` for a new run).

    ``ident`` (JSON-able) names what the run is: a folder made with other values raises a ``ValueError``
    rather than being continued."""
    import json

    folder = Path(folder)
    if not ((folder / STATE).exists() and (folder / LATEST).exists()):
        return None
    state = json.loads((folder / STATE).read_text())
    ident = json.loads(json.dumps(ident))
    differ = [k for k in ident if state.get(k) != ident[k]]
    if differ:
        raise ValueError(f"run {folder} was made with another agent or other settings (differ: {', '.join(differ)}); "
                         "move it away to train again")
    return state


def load_checkpoint(model_cls: Any, folder: str | Path, env: Any, replay: bool = True) -> Any:
    """The model of a run folder's ``latest.zip`` on ``env`` (a new env), with its replay buffer when ``replay``.

    The env is new, so the next ``learn()`` must reset it: SB3 keeps the previous env's last observation in
    ``_last_obs`` (saved with the model), which this clears — the one private attribute the chunked runs touch."""
    path = Path(folder) / LATEST
    model = model_cls.load(path, env=env, device="cpu")
    if replay:
        model.load_replay_buffer(str(replay_path(path)))
    model._last_obs = None
    return model


def end_chunk(model: Any, folder: str | Path, state: dict[str, Any], last: bool) -> None:
    """After a chunk: the model (and, unless the run is complete, its replay buffer) and ``state`` written
    atomically; once complete, the replay buffer (hundreds of MB to GB) is deleted."""
    import json

    from navlab.fileio import atomic_write_text

    folder = Path(folder)
    save_checkpoint(model, folder / LATEST, replay=not last)
    atomic_write_text(folder / STATE, json.dumps(state) + "\n")
    if last and replay_path(folder / LATEST).exists():
        replay_path(folder / LATEST).unlink()


@contextlib.contextmanager
def rolled_back(model: Any) -> Iterator[Any]:
    """Train ``model`` inside the block and leave no trace: on exit its policy weights (online and target
    networks), optimizer state, update counter and logger are those it had on entry (also after an error).

    The update counter is SB3's private ``_n_updates`` (2.x ``OffPolicyAlgorithm`` / ``OnPolicyAlgorithm``:
    ``train()`` adds its gradient steps to it and logs it as ``train/n_updates``; TD3 also times its delayed
    actor updates by it); it has no public setter, so it is read and written here only. The logger is read as
    ``_logger`` (the public ``model.logger`` raises before ``learn`` or ``set_logger`` gave the model one) and
    put back with the public ``set_logger``. Yields ``model``.
    """
    policy_state = copy.deepcopy(model.policy.state_dict())
    opt_state = copy.deepcopy(model.policy.optimizer.state_dict())
    n_updates = model._n_updates
    old_logger = getattr(model, "_logger", None)
    try:
        yield model
    finally:
        model.policy.load_state_dict(policy_state)
        model.policy.optimizer.load_state_dict(opt_state)
        model._n_updates = n_updates
        if old_logger is not None:
            model.set_logger(old_logger)
