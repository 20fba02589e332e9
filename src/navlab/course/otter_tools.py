"""otter-grader tooling: build an assignment (``otter assign``), find a build, grade a submission
offline (``otter run``), and the ``grader`` a notebook uses when otter is not installed.

Each assignment is one *master* notebook in otter-grader's format,
``course/assignments/<name>/<name>.ipynb``: questions, solutions, public tests and hidden tests in
one place. From it ``otter assign`` makes, in a build folder that git ignores::

    course/_build/<name>/student/<name>.ipynb          the copy students get (no solutions, no hidden tests)
    course/_build/<name>/autograder/<name>.ipynb       the solution
    course/_build/<name>/autograder/<name>-autograder_<time>.zip   the autograder (all tests)

and ``otter run`` grades a submission offline with that zip — no Docker and no PDF export.
otter is an instructor's tool (the ``course`` extra); students do not need it
(:func:`notebook_grader`).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from navlab.course.leaks import check_student_copy
from navlab.paths import REPO_ROOT

COURSE_DIR = REPO_ROOT / "course"
ASSIGNMENTS_DIR = COURSE_DIR / "assignments"
BUILD_DIR = COURSE_DIR / "_build"


class CourseError(RuntimeError):
    """Building, checking or grading an assignment failed; the message says which and why."""


# ================================================================================================
# Building
# ================================================================================================


@dataclass(frozen=True)
class BuiltAssignment:
    """Paths of one built assignment (what ``otter assign`` wrote).

    Attributes:
        name: the assignment, e.g. ``"a1_tabular_control"``.
        master: the master notebook it was built from.
        root: ``<build>/<name>``.
        student: the student copy (hand this out).
        solution: the solution notebook (``autograder/<name>.ipynb``).
        autograder: the autograder zip that ``otter run`` takes.
        seconds: wall time of the build.
    """

    name: str
    master: Path
    root: Path
    student: Path
    solution: Path
    autograder: Path
    seconds: float = float("nan")


def list_assignments() -> list[str]:
    """Names of the assignments: the folders of ``course/assignments`` holding ``<name>.ipynb``."""
    if not ASSIGNMENTS_DIR.is_dir():
        return []
    return sorted(p.name for p in ASSIGNMENTS_DIR.iterdir() if (p / f"{p.name}.ipynb").is_file())


def master_notebook(name: str) -> Path:
    """The master notebook of assignment ``name``; an unknown name lists the known ones."""
    path = ASSIGNMENTS_DIR / name / f"{name}.ipynb"
    if not path.is_file():
        known = ", ".join(list_assignments()) or "none"
        raise CourseError(f"unknown assignment {name!r}: no {path}; known assignments: {known}")
    return path


def _otter_cmd(*args: str) -> list[str]:
    try:
        import otter  # noqa: F401
    except ImportError as err:  # pragma: no cover - depends on the install
        raise CourseError(
            "otter-grader is not installed; it is an instructor tool: pip install -e '.[course]'"
        ) from err
    return [sys.executable, "-m", "otter", *args]


def _tail(text: str, n: int = 3000) -> str:
    return text if len(text) <= n else "...\n" + text[-n:]


def locate_build(name: str, build: str | Path = BUILD_DIR) -> BuiltAssignment:
    """The paths of an assignment already built into ``build``; a missing piece is an error."""
    root = Path(build) / name
    student = root / "student" / f"{name}.ipynb"
    solution = root / "autograder" / f"{name}.ipynb"
    zips = sorted((root / "autograder").glob(f"{name}-autograder_*.zip"))
    missing = [str(p) for p in (student, solution) if not p.is_file()]
    if not zips:
        missing.append(str(root / "autograder" / f"{name}-autograder_*.zip"))
    if missing:
        raise CourseError(
            f"assignment {name!r} is not built in {build} (missing {', '.join(missing)}); "
            "run `make assignments` or `python -m navlab.course build`"
        )
    return BuiltAssignment(name, master_notebook(name), root, student, solution, zips[-1])


def build_assignment(name: str, out: str | Path = BUILD_DIR, *, run_tests: bool = False,
                     timeout: float = 900) -> BuiltAssignment:
    """Run ``otter assign`` on one master notebook into ``out/<name>``.

    The build goes into a temporary folder beside ``out/<name>`` and replaces it only when
    ``otter assign`` succeeded, so a failed build leaves the previous one as it was. After the
    build, :func:`navlab.course.leaks.check_student_copy` must find no leak, or the build is refused.

    Args:
        name: the assignment (see :func:`list_assignments`).
        out: the build folder (``course/_build`` by default, ignored by git).
        run_tests: let ``otter assign`` also run every test against the solution (one more
            execution of the notebook; ``grade(solution)`` does the same check and more).
        timeout: seconds before ``otter assign`` is stopped.
    Returns:
        The :class:`BuiltAssignment`.
    Raises:
        CourseError: ``otter assign`` failed (its output is in the message) or the student copy
            leaks a hidden test or a solution.
    """
    master = master_notebook(name)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out, prefix=f".{name}.tmp"))
    t0 = time.perf_counter()
    try:
        cmd = _otter_cmd("assign", "--no-pdfs")
        if not run_tests:
            cmd.append("--no-run-tests")
        cmd += [str(master), str(tmp / "dist")]
        proc = subprocess.run(cmd, cwd=master.parent, capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            raise CourseError(
                f"otter assign failed for {name!r} (exit {proc.returncode}):\n"
                + _tail(proc.stdout + "\n" + proc.stderr)
            )
        final = out / name
        if final.exists():
            shutil.rmtree(final)
        (tmp / "dist").rename(final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    built = locate_build(name, out)
    built = BuiltAssignment(**{**built.__dict__, "seconds": time.perf_counter() - t0})
    leaks = check_student_copy(built)
    if leaks:
        raise CourseError(f"the student copy of {name!r} leaks:\n  " + "\n  ".join(leaks))
    return built


def build_assignments(out: str | Path = BUILD_DIR, names: Sequence[str] | None = None, *,
                      run_tests: bool = False, progress: bool = True) -> list[BuiltAssignment]:
    """Build every assignment (or ``names``) with :func:`build_assignment`."""
    names = list(names) if names else list_assignments()
    if not names:
        raise CourseError(f"no assignments found in {ASSIGNMENTS_DIR}")
    built = []
    for name in names:
        b = build_assignment(name, out, run_tests=run_tests)
        if progress:
            print(f"built {name} in {b.seconds:.1f} s: student copy {b.student}, autograder {b.autograder}")
        built.append(b)
    return built


# ================================================================================================
# Grading
# ================================================================================================


@dataclass
class GradeReport:
    """What ``otter run`` gave a submission.

    Attributes:
        score: points obtained (autograded questions only; manual ones are graded by hand).
        max_score: points possible.
        questions: question name → ``(score, max_score)``.
        failures: question name → otter's output, for questions below full marks.
        results: the parsed ``results.json``.
        seconds: wall time of grading.
    """

    score: float
    max_score: float
    questions: dict[str, tuple[float, float]]
    failures: dict[str, str]
    results: dict[str, Any] = field(repr=False)
    seconds: float = float("nan")

    @property
    def full_marks(self) -> bool:
        return self.max_score > 0 and bool(np.isclose(self.score, self.max_score))

    def summary(self) -> str:
        lines = [f"{self.score:g} / {self.max_score:g} points"]
        for q, (s, m) in self.questions.items():
            lines.append(f"  {q}: {s:g} / {m:g}")
        return "\n".join(lines)


def parse_results(results: Mapping[str, Any]) -> GradeReport:
    """A :class:`GradeReport` from an otter ``results.json`` (Gradescope format)."""
    questions: dict[str, tuple[float, float]] = {}
    failures: dict[str, str] = {}
    for test in results.get("tests", []):
        if "max_score" not in test or test.get("max_score") is None:
            continue  # the "Public Tests" summary entry
        s, m = float(test.get("score") or 0.0), float(test["max_score"])
        questions[test["name"]] = (s, m)
        if not np.isclose(s, m):
            failures[test["name"]] = str(test.get("output", ""))
    score = sum(s for s, _ in questions.values())
    max_score = sum(m for _, m in questions.values())
    return GradeReport(score, max_score, questions, failures, dict(results))


def grade(submission: str | Path, autograder: str | Path, *, out_dir: str | Path | None = None,
          timeout: float = 900, budget: str | None = None) -> GradeReport:
    """Grade one submission offline with ``otter run`` (no Docker, no PDF).

    The submission notebook is executed top to bottom in a fresh kernel (in a temporary copy of
    the grading folder), then every test, public and hidden, runs against its variables.

    Args:
        submission: a notebook (``.ipynb``) or otter's submission zip.
        autograder: the autograder zip of the assignment.
        out_dir: where to keep ``results.json`` (a temporary folder when ``None``).
        timeout: seconds before grading is stopped.
        budget: ``NAVLAB_BUDGET`` for the graded run (default: the current environment's).
    Raises:
        CourseError: ``otter run`` itself crashed or wrote no results.
    """
    submission, autograder = Path(submission).resolve(), Path(autograder).resolve()
    for path, what in ((submission, "submission"), (autograder, "autograder zip")):
        if not path.is_file():
            raise CourseError(f"{what} not found: {path}")
    env = dict(os.environ)
    if budget is not None:
        from navlab.budget import resolve_budget

        env["NAVLAB_BUDGET"] = resolve_budget(budget)
    env.setdefault("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="navlab-grade-") as tmp:
        dest = Path(out_dir).resolve() if out_dir is not None else Path(tmp)
        dest.mkdir(parents=True, exist_ok=True)
        cmd = _otter_cmd("run", "-a", str(autograder), "-o", str(dest), "--no-logo", str(submission))
        proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=timeout, env=env)
        results_path = dest / "results.json"
        if proc.returncode != 0 or not results_path.is_file():
            raise CourseError(
                f"otter run crashed on {submission.name} (exit {proc.returncode}):\n"
                + _tail(proc.stdout + "\n" + proc.stderr)
            )
        report = parse_results(json.loads(results_path.read_text()))
    report.seconds = time.perf_counter() - t0
    return report


class _NoGrader:
    """Stands in for ``otter.Notebook`` where otter-grader is not installed (a student's ``make lab``)."""

    def __init__(self, notebook: str):
        self.notebook = notebook

    def check(self, question: str, *args: Any, **kwargs: Any) -> None:
        print(f"{question}: public tests skipped (otter-grader is not installed here; an instructor "
              "installs it with pip install -e '.[course]'). The autograder runs them when it grades.")

    def __repr__(self) -> str:
        return f"_NoGrader({self.notebook!r})"


def notebook_grader(notebook: str):
    """The ``grader`` of an assignment notebook: ``otter.Notebook(notebook)`` when otter-grader is
    installed, else a stand-in whose ``check(question)`` says that the public tests were skipped —
    so a student copy runs top to bottom with only the kit installed. (While grading, ``otter
    run`` puts otter's Notebook in grading mode, and this returns it.)"""
    try:
        import otter
    except ImportError:
        return _NoGrader(notebook)
    return otter.Notebook(notebook)
