"""A generic evaluation cache: results of evaluating stored agents, kept in JSON files beside them.

Chapter-neutral (core layer; it knows no chapter, no env and no algorithm). A chapter decides what an
entry is valid for and builds its key; this module gives the pieces:

* keys: :func:`file_sha256` (an agent's weights file), :func:`json_sha256` (any JSON-able parameters);
  a key is ``|``-joined fields whose **first names the item** (the agent) and whose **second is its
  version** (e.g. ``model=<hash of the weights>``); the rest is up to the chapter;
* files: :func:`read_cache` (an unreadable file is an empty cache, never trusted) and
  :func:`write_cache_entries` (merge under a folder lock, atomic rename; writing an item's entry drops
  that item's entries of another version, so retrained weights never meet stale results);
* tables: :func:`frame_to_columns` / :func:`columns_to_frame`, a per-episode frame as JSON columns
  (non-finite numbers as ``null``) and back;
* comparing a cached table with a fresh one across CPUs: :func:`relative_differences` and
  :func:`tolerance_violations` (the bound itself is the chapter's, measured and justified there).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab.fileio import atomic_write_text, ensure_writable_dir


# --------------------------------------------------------------------------- keys
def file_sha256(path: str | Path) -> str:
    """The SHA-256 hex digest (64 characters) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def json_sha256(obj: Any) -> str:
    """The SHA-256 hex digest of ``obj`` as canonical JSON (sorted keys; non-JSON values by ``str``)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def _item_and_version(key: str) -> tuple[str, str]:
    parts = key.split("|")
    return parts[0], parts[1] if len(parts) > 1 else ""


# --------------------------------------------------------------------------- files
def read_cache(path: str | Path) -> dict:
    """The cache file's entries (key -> columns); ``{}`` when it is missing or unreadable (then recomputed)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text()) if path.exists() else {}
    except (OSError, ValueError):
        return {}  # an unreadable cache is recomputed, never trusted
    return data if isinstance(data, dict) else {}


def write_cache_entries(path: str | Path, entries: Mapping[str, Any]) -> None:
    """Merge ``entries`` (key -> JSON-able value) into the cache file ``path``.

    Under an exclusive lock on the folder (POSIX ``flock``; parallel writers of one file wait for each
    other and none loses the other's entries), entries of an item in ``entries`` with another version
    (second key field) are dropped first. The file is written atomically (temporary file, then rename),
    so a reader never sees half of it; where folders cannot be locked (Windows) the rename still keeps it whole.
    """
    path = Path(path)
    ensure_writable_dir(path.parent)
    try:  # lock the folder itself (POSIX): no lock file is left behind
        fd: int | None = os.open(path.parent, os.O_RDONLY)
    except OSError:  # e.g. Windows: no folder locks
        fd = None
    try:
        with contextlib.suppress(ImportError, OSError, TypeError):
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX)
        data = read_cache(path)
        # an item's entries made with another version (e.g. other weights) are stale: drop them
        versions = dict(_item_and_version(k) for k in entries)
        data = {k: v for k, v in data.items()
                if versions.get(_item_and_version(k)[0], _item_and_version(k)[1]) == _item_and_version(k)[1]}
        data.update(entries)
        atomic_write_text(path, json.dumps(data, sort_keys=True, separators=(",", ":")) + "\n")
    finally:
        if fd is not None:
            os.close(fd)  # closing releases the lock


# --------------------------------------------------------------------------- tables
def frame_to_columns(frame: pd.DataFrame, columns: Sequence[str]) -> dict[str, list]:
    """``columns`` of ``frame`` as JSON-able lists; NaN and ±inf floats become ``None`` (JSON has no NaN)."""
    out = {}
    for c in columns:
        out[c] = [None if isinstance(x, float) and not np.isfinite(x) else x for x in frame[c].tolist()]
    return out


def columns_to_frame(cols: Mapping[str, list], columns: Sequence[str], text: Sequence[str] = (),
                     integer: Sequence[str] = ()) -> pd.DataFrame:
    """The inverse of :func:`frame_to_columns`: a frame of ``columns`` (in that order); ``text`` columns are
    kept as they are, ``integer`` ones cast to int, the others numeric (``None`` -> NaN)."""
    frame = pd.DataFrame({c: cols[c] for c in columns})
    for c in columns:
        if c not in text:
            frame[c] = pd.to_numeric(frame[c], errors="coerce")
    for c in integer:
        frame[c] = frame[c].astype(int)
    return frame


# --------------------------------------------------------------------------- cached vs fresh
def relative_differences(cached: pd.DataFrame, fresh: pd.DataFrame, columns: Sequence[str],
                         exact: str = "outcome") -> dict[str, Any]:
    """How ``fresh`` differs from ``cached`` (rows in the same order).

    Returns ``{f"{exact}_flips": rows whose ``exact`` column differs, "episodes": rows, c: largest relative
    difference |a − b| / max(|a|, 1e-9) of column c over rows}`` for each of ``columns``; rows where both are
    NaN (or equal, infinities included) count 0, a value present in one and missing in the other (or infinities
    of opposite sign) ``inf``. ``ValueError`` when the lengths differ.
    """
    if len(cached) != len(fresh):
        raise ValueError(f"cached and fresh evaluations differ in length: {len(cached)} vs {len(fresh)}")
    out: dict[str, Any] = {f"{exact}_flips": int((cached[exact].to_numpy() != fresh[exact].to_numpy()).sum()),
                           "episodes": len(cached)}
    for c in columns:
        a, b = cached[c].to_numpy(float), fresh[c].to_numpy(float)
        both = np.isnan(a) & np.isnan(b)
        one = np.isnan(a) ^ np.isnan(b)
        with np.errstate(invalid="ignore"):  # inf - inf: equal infinities are no difference (below)
            rel = np.abs(a - b) / np.maximum(np.abs(a), 1e-9)
        rel = np.where(both | (a == b), 0.0, np.where(one | np.isnan(rel), np.inf, rel))
        out[c] = float(rel.max()) if len(rel) else 0.0
    return out


def tolerance_violations(diff: Mapping[str, Any], tolerance: Mapping[str, float], exact: str = "outcome") -> list[str]:
    """The breaches of ``tolerance`` (column -> largest allowed relative difference) in a
    :func:`relative_differences` result, as sentences; any flip of ``exact`` is one. Empty: they agree."""
    flips = diff[f"{exact}_flips"]
    bad = [f"{flips} {exact}(s) differ"] if flips else []
    bad += [f"{c} differs by {diff[c]:.3g} (relative) > {tol}" for c, tol in tolerance.items() if diff[c] > tol]
    return bad
