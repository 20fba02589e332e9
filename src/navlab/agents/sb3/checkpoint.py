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

__all__ = ["run_lock", "save_checkpoint", "replay_path"]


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
