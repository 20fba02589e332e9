"""Pretrained agents shipped in ``data/pretrained/<chapter>/``.

Each agent is two files: ``<name>.zip`` (a Stable-Baselines3 model, saved without its replay
buffer) and ``<name>.json``, its record:

``command``      the project command that produced it (``navlab train ch03 --seed 0 ...``);
``seed``, ``budget``;
``algorithm``    the SB3 class name;
``env_params``   the env parameters it was trained on (JSON);
``extra``        anything else the chapter records (training time, scores).

:func:`load_pretrained` compares the record's ``env_params`` with the parameters the current code
would build the env with, and refuses a mismatch with a message listing each difference, so a
change to an env can never silently run old agents on a new problem.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from navlab.paths import data_path


class PretrainedMismatchError(ValueError):
    """A pretrained agent was trained on env parameters that differ from the current ones."""


@dataclass(frozen=True)
class PretrainedRecord:
    name: str
    path: Path
    command: str
    seed: int
    budget: str
    algorithm: str
    env_params: dict[str, Any]
    extra: dict[str, Any]


def _normalise(value: Any) -> Any:
    """JSON round trip: tuples become lists, numpy scalars plain numbers."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(obj: Any) -> Any:
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"cannot record {type(obj).__name__} in a pretrained record")


def diff_params(recorded: Mapping[str, Any], current: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Human-readable differences between two parameter trees (empty when equal)."""
    out: list[str] = []
    for key in sorted(set(recorded) | set(current)):
        where = f"{prefix}{key}"
        if key not in current:
            out.append(f"{where}: recorded {recorded[key]!r}, absent in current code")
        elif key not in recorded:
            out.append(f"{where}: absent in the record, current {current[key]!r}")
        elif isinstance(recorded[key], dict) and isinstance(current[key], dict):
            out += diff_params(recorded[key], current[key], prefix=f"{where}.")
        elif recorded[key] != current[key]:
            out.append(f"{where}: recorded {recorded[key]!r}, current {current[key]!r}")
    return out


def pretrained_dir(chapter: str) -> Path:
    return data_path("pretrained", chapter)


def save_pretrained(
    model: Any,
    path: str | Path,
    *,
    command: str,
    seed: int,
    budget: str,
    env_params: Mapping[str, Any],
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Save an SB3 ``model`` to ``path`` (``.zip``) with its record beside it (``.json``).

    Both files are written under temporary names and renamed at the end.
    """
    path = Path(path).with_suffix(".zip")
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "command": command,
        "seed": int(seed),
        "budget": budget,
        "algorithm": type(model).__name__,
        "env_params": _normalise(dict(env_params)),
        "extra": _normalise(dict(extra or {})),
    }
    fd, tmp_zip = tempfile.mkstemp(dir=path.parent, suffix=".zip")
    os.close(fd)
    try:
        model.save(tmp_zip, exclude=["replay_buffer", "rollout_buffer"])
        tmp_json = path.with_suffix(".json.tmp")
        tmp_json.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        os.replace(tmp_zip, path)
        os.replace(tmp_json, path.with_suffix(".json"))
    finally:
        if os.path.exists(tmp_zip):
            os.remove(tmp_zip)
    return path


def read_record(path: str | Path) -> PretrainedRecord:
    """The record of the agent at ``path`` (``.zip`` or ``.json``)."""
    path = Path(path)
    meta = json.loads(path.with_suffix(".json").read_text())
    return PretrainedRecord(
        name=path.stem,
        path=path.with_suffix(".zip"),
        command=meta["command"],
        seed=int(meta["seed"]),
        budget=meta["budget"],
        algorithm=meta["algorithm"],
        env_params=meta["env_params"],
        extra=meta.get("extra", {}),
    )


def list_pretrained(chapter: str) -> list[PretrainedRecord]:
    """All agents shipped for ``chapter``, sorted by name."""
    folder = pretrained_dir(chapter)
    if not folder.is_dir():
        return []
    return [read_record(p) for p in sorted(folder.glob("*.json"))]


def load_pretrained(path: str | Path, current_env_params: Mapping[str, Any], env: Any | None = None) -> Any:
    """Load the SB3 agent at ``path`` after checking its env parameters.

    Args:
        path: the agent's ``.zip`` (or ``.json``).
        current_env_params: the parameters the current code builds the env with.
        env: optional env to attach to the model.

    Raises:
        PretrainedMismatchError: listing each parameter that differs.
    """
    import stable_baselines3

    record = read_record(path)
    diffs = diff_params(record.env_params, _normalise(dict(current_env_params)))
    if diffs:
        raise PretrainedMismatchError(
            f"pretrained agent {record.name!r} was trained on other env parameters than the "
            "current code uses:\n  " + "\n  ".join(diffs) + f"\nretrain it with: {record.command}"
        )
    cls = getattr(stable_baselines3, record.algorithm)
    return cls.load(record.path, env=env, device="cpu")
