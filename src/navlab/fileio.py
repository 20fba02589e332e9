"""The kit's one way of writing files so that nothing half-written is ever left behind.

Every writer writes to a temporary name in the destination's own folder and renames it into place
(``os.replace`` is atomic on one file system), so a crash or an exception leaves the destination as
it was.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator


class OutputPathError(ValueError):
    """An output path that cannot be written (a file in the way, no permission)."""


def ensure_writable_dir(path: str | Path) -> Path:
    """Create ``path`` (and parents) or raise :class:`OutputPathError` with one clear sentence."""
    path = Path(path)
    for parent in [path, *path.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"cannot write to {path}: {parent} exists and is not a folder")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputPathError(f"cannot create output folder {path}: {err.strerror or err}") from None
    if not os.access(path, os.W_OK):
        raise OutputPathError(f"cannot write to {path}: permission denied")
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def to_jsonable(value: Any) -> Any:
    """``value`` after a JSON round trip: tuples become lists, numpy scalars and arrays plain numbers."""
    return json.loads(json.dumps(value, default=_json_default))


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``, on error removed."""
    path = Path(path)
    ensure_writable_dir(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; the file gets the mode an ordinary open() would give
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def atomic_save(save: Callable[[str], None], path: str | Path, suffix: str) -> Path:
    """Write ``path`` atomically with a saver that insists on a file name ending in ``suffix``.

    SB3's ``model.save`` appends ``.zip`` (and ``save_replay_buffer`` ``.pkl``) to a name without
    that suffix, so the saver writes to a temporary name with it, which then takes ``path``'s place.
    """
    with atomic_path(path) as tmp:
        named = tmp.with_suffix(suffix)
        try:
            save(str(named))
            os.replace(named, tmp)
        finally:
            if named.exists():
                named.unlink()
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path``."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def atomic_write_json(path: str | Path, payload: Any, indent: int = 1) -> Path:
    """Write ``payload`` as JSON (numpy values converted) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(payload, indent=indent, sort_keys=True, default=_json_default) + "\n")


@contextlib.contextmanager
def atomic_dir(out: str | Path) -> Iterator[Path]:
    """Yield a temporary folder; on success its files are moved into ``out`` (created if missing).

    On error ``out`` is left exactly as it was. Files already in ``out`` with other names are kept;
    files with the same names are replaced.
    """
    out = Path(out)
    ensure_writable_dir(out.parent if out.parent != Path("") else Path("."))
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"cannot write to {out}: it exists and is not a folder")
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.tmp") as tmp:
        tmp_path = Path(tmp)
        yield tmp_path
        ensure_writable_dir(out)
        for item in sorted(tmp_path.iterdir()):
            target = out / item.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            shutil.move(str(item), target)
