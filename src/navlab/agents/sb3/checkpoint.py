"""Checkpoints of an SB3 off-policy run that is trained in chunks: the model, its replay buffer, a lock.

A paper-scale run takes hours; it is trained in chunks and after each chunk the model (``.zip``, without the
buffer) and the replay buffer (``_replay.pkl``) are written atomically, so a session that ends loses at most
one chunk. :func:`run_lock` keeps two processes from training the same run folder. Chapter 05's DDPG runs and
chapter 06's SAC / TD3 / SaferSAC runs use both.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any, Iterator

from navlab.fileio import atomic_save

__all__ = ["run_lock", "save_checkpoint", "replay_path", "RunProgressSchedule"]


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
