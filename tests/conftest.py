"""Shared test set-up: one torch thread (CI has 2 cores and runs 2 pytest workers), Agg backend."""

import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
# One OpenMP/BLAS thread in every process the tests start too (notebook kernels of nbmake and otter, the browser
# tests' Jupyter servers, joblib and Ray workers), unless the caller sets a count (the CI matrix runs
# OMP_NUM_THREADS=2 as the other float path). Two pytest workers with two threads each oversubscribe the 2 cores,
# and then torch's OpenMP barriers wait for a descheduled thread: on the loaded 2-core box a forward pass of
# a 40-64-64-3 MLP took 15-20 ms with two threads and 0.6-0.9 ms with one (tests/conftest.py's only reason to
# set it; the kit's own training entry points set one torch thread themselves).
os.environ.setdefault("OMP_NUM_THREADS", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

try:  # noqa: SIM105
    import torch  # noqa: E402

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(autouse=True)
def _isolated_user_agents(tmp_path_factory, monkeypatch):
    """Every test sees an empty user-trained agent folder: tests never read or write results/pretrained."""
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path_factory.mktemp("user_pretrained")))


# ------------------------------------------------------------------ artefacts built once per session
# The six assignments (otter assign) and the student release are read by tests/test_course.py, the release tests
# and the book: built once per session for all of them (tests/session_once.py), instead of once per reader.


def _built_or_fail(result: dict, what: str) -> dict:
    if not result["ok"]:
        pytest.fail(f"{what} failed:\n{result['error']}", pytrace=False)
    return result


def _assignment_built_once(tmp_path_factory, name: str) -> tuple[Path, float]:
    """``otter assign`` of one assignment, once per session, into the session's shared ``course_build/`` folder
    (:func:`navlab.course.build_assignment` builds beside ``course_build/<name>`` and renames, so two workers
    building two assignments never meet). One lock per assignment: a worker waits only for the build it needs."""
    from session_once import once, session_dir

    shared = session_dir(tmp_path_factory) / "course_build"

    def build(_folder):
        from navlab import course

        return {"folder": str(shared), "seconds": course.build_assignment(name, shared).seconds}

    result = _built_or_fail(once(tmp_path_factory, f"course_build_{name}", build), f"building {name}")
    return Path(result["folder"]), float(result["seconds"])


@pytest.fixture(scope="session")
def course_assignment(tmp_path_factory):
    """``name -> (folder, build seconds)``: the assignment ``name`` built once per session (otter assign, leak-
    checked), in the folder that holds every assignment built so far. Tests read it and write elsewhere."""
    return lambda name: _assignment_built_once(tmp_path_factory, name)


@pytest.fixture(scope="session")
def course_build(course_assignment):
    """Every assignment built (each once per session, :func:`course_assignment`). Returns ``(folder, {name: build
    seconds})``; tests read it and write elsewhere."""
    from navlab import course

    seconds = {}
    folder = None
    for name in course.list_assignments():
        folder, seconds[name] = course_assignment(name)
    return folder, seconds


@pytest.fixture(scope="session")
def course_release(tmp_path_factory, course_build):
    """The whole student release (``navlab course release``: every assignment's student copy), written once from
    :func:`course_build`. Returns the released tree; tests must not write into it."""
    from pathlib import Path

    from session_once import once

    def build(folder):
        from navlab.course.release import release

        report = release(folder / "navlab-student", build=course_build[0])
        return {"tree": str(report.out), "summary": report.summary()}

    return Path(_built_or_fail(once(tmp_path_factory, "course_release", build), "the student release")["tree"])
