"""Shared test set-up: one torch thread (CI has 2 cores and runs 2 pytest workers), Agg backend."""

import os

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


@pytest.fixture(scope="session")
def course_build(tmp_path_factory):
    """Every assignment built once with ``otter assign`` (:func:`navlab.course.build_assignments`, each build
    leak-checked). Returns ``(folder, {name: build seconds})``; tests read it and write elsewhere."""
    from pathlib import Path

    from session_once import once

    def build(folder):
        from navlab import course

        return {"folder": str(folder), "build_seconds": {b.name: b.seconds for b in course.build_assignments(folder, progress=False)}}

    result = _built_or_fail(once(tmp_path_factory, "course_build", build), "building the assignments")
    return Path(result["folder"]), result["build_seconds"]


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
