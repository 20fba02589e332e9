"""Work done once per pytest session and shared by every test (and every xdist worker) that needs it.

The expensive artefacts several test files read — the six built assignments, the student release, the book —
are each built once: the first worker to ask builds under a file lock into a folder that all workers of this
session share (and no other session does); the others wait for that lock and then reuse the result, which the
builder records as JSON beside it. A failed build is recorded too, so every test that needs it fails with the
same message instead of building again.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from pathlib import Path
from typing import Any, Callable


def session_dir(tmp_path_factory) -> Path:
    """A folder every worker of this pytest session shares (xdist's workers each have their own basetemp, in one
    session folder), and no other session does."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def once(tmp_path_factory, key: str, build: Callable[[Path], dict[str, Any]]) -> dict[str, Any]:
    """Run ``build(folder)`` once per session and return what it returned (a JSON-able dict), plus ``"ok"``,
    ``"seconds"`` (the build's own wall time) and ``"waited_s"`` (how long this caller waited for it).

    ``folder`` is ``<session dir>/<key>`` (new and empty for the build). An exception in ``build`` is recorded
    as ``{"ok": False, "error": ...}`` and returned to every caller; the caller decides how to fail.
    """
    from filelock import FileLock

    shared = session_dir(tmp_path_factory)
    record = shared / f"{key}.json"
    t_wait = time.monotonic()
    with FileLock(str(shared / f"{key}.lock")):
        waited = time.monotonic() - t_wait
        if not record.is_file():
            folder = shared / key
            folder.mkdir(parents=True, exist_ok=True)
            t0 = time.monotonic()
            try:
                result = {"ok": True, **build(folder)}
            except Exception as err:  # noqa: BLE001 - recorded for every test that needs the artefact
                result = {"ok": False, "error": f"{type(err).__name__}: {err}\n{traceback.format_exc(limit=6)}"}
            result["seconds"] = time.monotonic() - t0
            record.write_text(json.dumps(result))
            waited = 0.0
        result = json.loads(record.read_text())
    result["waited_s"] = waited
    return result
