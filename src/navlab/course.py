"""The course: build and grade the autograded assignments, and the helpers they call.

Each assignment is one *master* notebook in otter-grader's format,
``course/assignments/<name>/<name>.ipynb``: questions, solutions, public tests and hidden tests in
one place. From it ``otter assign`` makes, in a build folder that git ignores::

    course/_build/<name>/student/<name>.ipynb          the copy students get (no solutions, no hidden tests)
    course/_build/<name>/autograder/<name>.ipynb       the solution
    course/_build/<name>/autograder/<name>-autograder_<time>.zip   the autograder (all tests)

and ``otter run`` grades a submission offline with that zip — no Docker and no PDF export. From the
command line (``make assignments`` calls the first)::

    python -m navlab.course build [--out course/_build] [--run-tests] [NAME ...]
    python -m navlab.course grade SUBMISSION.ipynb --assignment NAME [--build course/_build]
    python -m navlab.course check NAME [--build course/_build]     # no hidden test / solution leaked

otter is an instructor's tool: it comes with the ``course`` extra (``pip install -e '.[course]'``).
Students do not need it: a student copy's ``grader`` comes from :func:`notebook_grader`, which
falls back to a stand-in whose ``grader.check`` cells say that the public tests were skipped.

The second half of the module holds what the assignments call, so that they use only the kit's
public API plus this module: :func:`train_with_update` (tabular TD control driven by an update
function a student writes) and :func:`compare_on_map` for A1; :data:`CA1_TARGET`,
:func:`evaluate_pretrained`, :func:`pretrained_grid_table`, :func:`shaped_env` and
:func:`finetune_with_term` for A2 (chapter 04's pretrained agents and evaluation).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab.experiments.ch01 import cliff_side_cells  # noqa: F401  (re-exported for A1)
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
    build, :func:`check_student_copy` must find no leak, or the build is refused.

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
        return self.max_score > 0 and np.isclose(self.score, self.max_score)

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


# ================================================================================================
# Leak check: no hidden test and no solution in the student copy
# ================================================================================================

_MIN_LINE = 8  # shorter lines ("q = q", ")") carry no solution


def _source(cell: Mapping[str, Any]) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else str(src)


def _norm(line: str) -> str:
    return " ".join(line.split())


@dataclass(frozen=True)
class MasterCell:
    """A non-delimiter cell of an otter master notebook, with the blocks it sits in."""

    cell: Any
    lines: list[str]
    question: str | None  # the enclosing ``BEGIN QUESTION`` block's name
    in_solution: bool  # inside a raw ``# BEGIN SOLUTION`` … ``# END SOLUTION`` block
    in_tests: bool  # inside a raw ``# BEGIN TESTS`` … ``# END TESTS`` block

    @property
    def is_hidden_test(self) -> bool:
        """otter's rule: a test is hidden when its first line is a comment saying "hidden"."""
        first = self.lines[0] if self.lines else ""
        return self.in_tests and first.lstrip().startswith("#") and bool(re.search(r"\bhidden\b", first, re.I))


def _walk_master(master: str | Path):
    """Yield a :class:`MasterCell` for every non-empty content cell of an otter master notebook,
    tracking its raw-cell delimiters (``BEGIN/END QUESTION``, ``SOLUTION`` and ``TESTS``)."""
    import nbformat
    import yaml

    nb = nbformat.read(str(master), as_version=4)
    question, in_solution, in_tests = None, False, False
    for cell in nb.cells:
        src = _source(cell)
        head = src.strip().splitlines()[0].strip().upper() if src.strip() else ""
        if cell.cell_type == "raw":
            if re.match(r"#\s*BEGIN\s+QUESTION", head):
                question = yaml.safe_load("\n".join(src.strip().splitlines()[1:]))["name"]
            elif re.match(r"#\s*END\s+QUESTION", head):
                question = None
            elif re.match(r"#\s*BEGIN\s+SOLUTION", head):
                in_solution = True
            elif re.match(r"#\s*END\s+SOLUTION", head):
                in_solution = False
            elif re.match(r"#\s*BEGIN\s+TESTS", head):
                in_tests = True
            elif re.match(r"#\s*END\s+TESTS", head):
                in_tests = False
            continue
        lines = src.splitlines()
        if lines:
            yield MasterCell(cell, lines, question, in_solution, in_tests)


def master_secrets(master: str | Path) -> tuple[set[str], set[str], set[str]]:
    """Split a master notebook's lines into ``(solution, hidden_test, public)`` sets.

    * solution: lines inside ``# BEGIN SOLUTION`` … ``# END SOLUTION`` (inline or as raw-cell
      blocks around whole cells), lines ending in ``# SOLUTION``, and the text of Markdown answer
      cells inside a solution block;
    * hidden_test: the lines of test cells whose first line says ``# HIDDEN``;
    * public: every other line (prompts, scaffold code, public tests).

    Lines are whitespace-normalised. A line counts as secret only if it is not also public and
    has at least 8 characters. :func:`check_student_copy` looks for each secret line as a whole
    line of the student copy.
    """
    solution, hidden, public = set(), set(), set()
    for mc in _walk_master(master):
        cell, lines = mc.cell, mc.lines
        if mc.in_tests and cell.cell_type == "code":
            target = hidden if mc.is_hidden_test else public
            target.update(_norm(x) for x in lines[1 if target is hidden else 0:])
            continue
        if mc.in_solution and cell.cell_type == "markdown":
            solution.update(_norm(x) for x in lines)
            continue
        inside = False
        for line in lines:
            stripped = line.strip()
            if re.match(r"#\s*BEGIN\s+SOLUTION", stripped):
                inside = True
            elif re.match(r"#\s*END\s+SOLUTION", stripped):
                inside = False
            elif inside:
                solution.add(_norm(line))
            elif re.search(r"#\s*SOLUTION(\s+NO\s+PROMPT)?\s*$", line):
                code = re.sub(r"#\s*SOLUTION.*$", "", line)
                # `x = value  # SOLUTION` keeps `x = ...`: the line and its value are secrets
                solution.add(_norm(code))
                m = re.match(r"\s*([\w.\[\]'\", ]+?)\s*=(?!=)\s*(.+)$", code)
                if m:
                    solution.add(_norm(m.group(2)))
            else:
                public.add(_norm(line))
    keep = lambda s: {x for x in s if len(x) >= _MIN_LINE and x not in public}  # noqa: E731
    return keep(solution), keep(hidden), public


def master_tests(master: str | Path) -> dict[str, list[tuple[bool, str]]]:
    """The tests of a master notebook: question name → ``[(hidden, source), ...]``, in order.

    Each source is one exception-based otter test (a ``def test_...(...)`` whose arguments are
    names from the notebook), without its ``# HIDDEN`` line. Tests use this to check that the
    hidden tests fail on wrong answers.
    """
    tests: dict[str, list[tuple[bool, str]]] = {}
    for mc in _walk_master(master):
        if mc.in_tests and mc.question and mc.cell.cell_type == "code":
            lines = "\n".join(mc.lines).strip().splitlines()
            hidden = mc.is_hidden_test
            tests.setdefault(mc.question, []).append((hidden, "\n".join(lines[1:] if hidden else lines)))
    return tests


def run_master_test(source: str, namespace: Mapping[str, Any]) -> None:
    """Run one test from :func:`master_tests` against ``namespace`` (the notebook's variables), as
    otter does: each argument of the test function is looked up by name. Raises on failure."""
    import inspect

    scope: dict[str, Any] = {}
    exec(compile(source, "<master test>", "exec"), scope)  # noqa: S102 - the course's own tests
    fn = next(v for k, v in scope.items() if k.startswith("test_") and callable(v))
    fn(**{p: (dict(namespace) if p == "env" else namespace.get(p)) for p in inspect.signature(fn).parameters})


def check_student_copy(built: BuiltAssignment | tuple[str | Path, str | Path]) -> list[str]:
    """Problems with a student copy: hidden tests or solution lines that appear in it.

    Looks at every cell of the student notebook *and* at the tests otter stores in its metadata
    (the public ones belong there; hidden ones must not), and at the other files of the student
    folder. Returns a list of messages, empty when the copy is clean.

    Args:
        built: a :class:`BuiltAssignment`, or ``(master, student_notebook)`` paths.
    """
    import nbformat

    if isinstance(built, BuiltAssignment):
        master, student = built.master, built.student
    else:
        master, student = (Path(p) for p in built)
    solution, hidden, _ = master_secrets(master)
    nb = nbformat.read(str(student), as_version=4)
    texts = [_source(c) for c in nb.cells]
    tests_meta = nb.metadata.get("otter", {}).get("tests", {}) or {}
    texts += [t if isinstance(t, str) else json.dumps(t) for t in tests_meta.values()]
    for other in Path(student).parent.rglob("*"):
        if other.is_file() and other != Path(student) and other.suffix in {".py", ".ipynb", ".txt", ".json"}:
            texts.append(other.read_text(errors="replace"))
    present = {_norm(line) for t in texts for line in t.splitlines()}
    problems = []
    for kind, secrets in (("hidden test", hidden), ("solution", solution)):
        for line in sorted(secrets):
            if line in present:
                problems.append(f"{kind} line found in {Path(student).name}: {line!r}")
    return problems


# ================================================================================================
# A1 — tabular control: TD control driven by a student's update function
# ================================================================================================

UpdateFn = Callable[..., float]
"""``update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> new Q(s, a)``.

``q`` is the ``(n_states, n_actions)`` table (read it, do not modify it), ``s, a`` the state and
action taken, ``r`` the reward, ``s_next`` the next state, ``a_next`` the action the ε-greedy
behaviour policy picks there (``None`` for updates that do not use it, see ``uses_next_action``),
``terminated`` whether the episode ended in ``s_next``.
"""


def is_implemented(update: UpdateFn) -> bool:
    """Whether ``update`` returns a finite number on a small made-up transition.

    A student copy's unfinished function returns ``...`` (otter's prompt) or ``None``; cells that
    train with it check this first and say so instead of crashing.
    """
    q = np.array([[0.0, 1.0, 2.0, 3.0], [0.5, -1.0, 0.0, 2.0]])
    try:
        value = update(q.copy(), 0, 1, -1.0, 1, 3, False, 0.5, 0.9, 0.1)
    except Exception:  # an unfinished body may raise anything; the notebook shows the error later
        return False
    return isinstance(value, (int, float, np.floating, np.integer)) and bool(np.isfinite(value))


def train_with_update(env, update: UpdateFn, episodes: int = 500, alpha: float = 0.5,
                      gamma: float = 0.95, epsilon: float = 0.1, seed: int = 0, *,
                      uses_next_action: bool = True, name: str = "custom", progress: bool = False):
    """Tabular TD control with the update rule ``update`` (see :data:`UpdateFn`).

    The loop is the kit's own (:func:`navlab.agents.tabular.train`): Q starts at 0, the behaviour policy is
    ε-greedy (constant ε) with random tie-breaking, the generator is seeded with ``seed`` and the
    env's first reset with a number drawn from it. With ``uses_next_action=True`` the next action
    is chosen *before* the update (as SARSA needs, Eq. 8); with ``False`` after it (as Q-learning
    does, Eq. 6, and the kit's Expected SARSA) and ``a_next=None`` is passed. So the SARSA update
    reproduces the kit's ``sarsa(...)``, and the Q-learning and Expected SARSA updates its
    ``q_learning(...)`` and ``expected_sarsa(...)``, Q-table for Q-table (tests hold this).

    Args:
        env: a :class:`navlab.envs.GridWorld` (any env with discrete spaces and ``move`` works).
        update: the update rule; it returns the new ``Q(s, a)``.
        episodes, alpha, gamma, epsilon, seed: as ``navlab.agents.tabular.sarsa``.
        uses_next_action: whether ``update`` needs ``a_next``.
        name: recorded as the result's ``algorithm``.
        progress: show a progress bar.
    Returns:
        A ``navlab.agents.tabular.TabularResult`` (``.q``, ``.history``, ``.greedy_path(env)``).
    Raises:
        TypeError: ``update`` returned something that is not a finite number.
    """
    from navlab.agents.tabular import train

    return train(env, update, episodes, alpha, gamma, epsilon, seed, uses_next_action=uses_next_action,
                 name=name, progress=progress)


def compare_on_map(env, algorithms: Mapping[str, Callable[[int], Any]], seeds: Sequence[int]
                   ) -> tuple[pd.DataFrame, dict[str, list[Any]]]:
    """Train each algorithm over ``seeds`` on ``env`` and tabulate what its greedy path does.

    Args:
        env: the grid world.
        algorithms: name → ``train(seed) -> TabularResult`` (e.g. a ``functools.partial`` of
            ``navlab.agents.tabular.q_learning`` or of :func:`train_with_update`).
        seeds: the seeds; every algorithm gets the same ones.
    Returns:
        ``(table, results)``: ``table`` has one row per algorithm with ``seeds``, ``reaches_goal``
        (fraction of seeds whose greedy path reaches the goal), ``path_length`` (mean steps of
        those paths), ``cliff_side_cells`` (mean over seeds, see :func:`cliff_side_cells`),
        ``last_return`` (mean return over the last 10 % of episodes, i.e. *while exploring*);
        ``results`` maps each name
        to its per-seed ``TabularResult`` list.
    """
    rows, results = [], {}
    for name, train in algorithms.items():
        runs = [train(int(seed)) for seed in seeds]
        results[name] = runs
        paths = [r.greedy_path(env) for r in runs]
        reach = [p[-1] == env.goal for p in paths]
        lengths = [len(p) - 1 for p, ok in zip(paths, reach) if ok]
        tail = [r.history.tail(max(1, len(r.history) // 10)) for r in runs]
        rows.append({
            "algorithm": name,
            "seeds": len(runs),
            "reaches_goal": float(np.mean(reach)),
            "path_length": float(np.mean(lengths)) if lengths else float("nan"),
            "cliff_side_cells": float(np.mean([cliff_side_cells(env, p) for p in paths])),
            "last_return": float(np.mean([t["return"].mean() for t in tail])),
        })
    return pd.DataFrame(rows), results


# ================================================================================================
# A2 — reward design on CA1: a target, a reward-shaping wrapper, fine-tuning a pretrained agent
# ================================================================================================

TermFn = Callable[..., Any]
"""``term(chi_t, obstacle_distances, config) -> array``, vectorised like
``navlab.envs.usv.reward_terms``: ``chi_t`` of shape ``S`` (radians), ``obstacle_distances`` of
shape ``S + (n,)`` (metres), result of shape ``S``."""


@dataclass(frozen=True)
class RewardTarget:
    """What A2 asks of a reward configuration on a scenario.

    Measured with the kit's own evaluation (``navlab.experiments.ch04.evaluate``) on the first
    ``episodes`` fixed evaluation variations of ``scenario`` — the same variations for every agent
    and at every budget, so a grade does not depend on the budget it is computed at.

    Attributes:
        scenario: ``"CA1"``.
        episodes: evaluation variations used.
        success_rate: at least this fraction of episodes reach the target (0-1).
        clearance: the mean, over successful episodes, of each episode's minimum distance to an
            obstacle (centre to centre, metres; ``ch04.summarise``'s ``min_distance``) is at least this.
    """

    scenario: str = "CA1"
    episodes: int = 20
    success_rate: float = 0.75
    clearance: float = 20.0

    def met(self, metrics: Mapping[str, float]) -> bool:
        """Whether ``{"success_rate": ..., "clearance": ...}`` meets the target."""
        sr, cl = float(metrics["success_rate"]), float(metrics["clearance"])
        return bool(sr >= self.success_rate and np.isfinite(cl) and cl >= self.clearance)

    def describe(self) -> str:
        return (f"on the first {self.episodes} {self.scenario} evaluation variations: success rate >= "
                f"{self.success_rate:.0%} and mean minimum obstacle distance of successful episodes "
                f">= {self.clearance:g} m")


#: A2's target (see :class:`RewardTarget`; values chosen from the pretrained quick grid, see A2)
CA1_TARGET = RewardTarget()


def kit_metrics(episodes: pd.DataFrame) -> dict[str, float]:
    """Success rate (0-1) and clearance (m) of an evaluation frame, by the kit's ``ch04.summarise``."""
    from navlab.experiments import ch04

    row = ch04.summarise(episodes.assign(name="agent", seed=0)).iloc[0]
    return {"success_rate": float(row["target_reached"]) / 100.0, "clearance": float(row["min_distance"])}


def grid_name(config) -> str | None:
    """The Table 1 name ``"C_i_j"`` of a ``RewardConfig`` whose weights are on the study's grid
    (and whose other constants are the study's), else ``None``."""
    from navlab.envs.usv import GAMMA_OA_GRID, GAMMA_TC_GRID, RewardConfig

    for i, g_oa in enumerate(GAMMA_OA_GRID, start=1):
        for j, g_tc in enumerate(GAMMA_TC_GRID, start=1):
            if config == RewardConfig(gamma_oa=g_oa, gamma_tc=g_tc):
                return f"C_{i}_{j}"
    return None


def evaluate_pretrained(config, target: RewardTarget = CA1_TARGET, seed: int = 0) -> tuple[pd.DataFrame, dict[str, float]]:
    """Evaluate the pretrained agent trained with the weights ``config`` (a Table 1 grid point).

    Returns ``(episodes, metrics)``: the kit's per-episode frame and :func:`kit_metrics`.
    Raises ``ValueError`` when ``config`` is not on the grid (no pretrained agent exists for it).
    """
    from navlab.experiments import ch04

    name = grid_name(config)
    if name is None:
        raise ValueError(f"{config} is not a weight pair of the study's grid (Table 1): there is no "
                         "pretrained agent for it; pick gamma_oa from GAMMA_OA_GRID and gamma_tc from GAMMA_TC_GRID")
    model = ch04.load_agent(target.scenario, name, seed)
    episodes = ch04.evaluate(model, target.scenario, config, target.episodes)
    return episodes, kit_metrics(episodes)


def pretrained_grid_table(target: RewardTarget = CA1_TARGET, seed: int = 0, episodes: int | None = None,
                          progress: bool = True) -> pd.DataFrame:
    """Every pretrained grid agent of ``target.scenario`` evaluated by the kit on ``episodes``
    variations (default ``target.episodes``): weights, success rate, clearance, other outcomes
    (fractions) and whether the target's thresholds are met — in a column ``meets_target`` when
    ``episodes`` is the target's own number, else ``meets_thresholds_on_<n>`` (not the target)."""
    from dataclasses import replace

    from tqdm.auto import tqdm

    from navlab.envs.usv import grid_names
    from navlab.experiments import ch04
    from navlab.metrics import outcome_rates

    n = target.episodes if episodes is None else int(episodes)
    met_column = "meets_target" if n == target.episodes else f"meets_thresholds_on_{n}"
    rows = []
    for name in tqdm(grid_names(), desc=f"{target.scenario} grid", disable=not progress, leave=False):
        config = ch04.reward_for(name)
        ep, metrics = evaluate_pretrained(config, replace(target, episodes=n), seed)
        rates = outcome_rates(ep["outcome"], labels=False)
        rows.append({"agent": name, "gamma_oa": config.gamma_oa, "gamma_tc": config.gamma_tc, **metrics,
                     **{k: v / 100.0 for k, v in rates.items() if k != "target_reached"},
                     met_column: target.met(metrics), "episodes": n})
    return pd.DataFrame(rows)


def term_is_implemented(term: TermFn) -> bool:
    """Whether ``term`` returns finite numbers of the right shape on a small batch of states
    (an unfinished student function returns ``...`` or ``None``)."""
    from navlab.envs.usv import RewardConfig

    try:
        value = np.asarray(term(np.array([0.0, 1.0, -2.0]), np.full((3, 2), 30.0), RewardConfig()), dtype=float)
    except Exception:  # an unfinished body may raise anything; the notebook shows the error later
        return False
    return value.shape == (3,) and bool(np.isfinite(value).all())


def _shaped_reward_wrapper():
    import gymnasium as gym

    class ShapedReward(gym.Wrapper):
        """Adds ``weight * term(chi_t, obstacle_distances, config)`` to every step's reward of a
        ``navlab.envs.usv.USVEnv`` (``config`` is the env's own ``RewardConfig``); the added value is
        in ``info["extra_reward"]``. The episode's outcome and the kit's metrics are unchanged."""

        def __init__(self, env, term: TermFn, weight: float):
            super().__init__(env)
            if not np.isfinite(weight) or weight < 0:
                raise ValueError(f"weight must be a finite number >= 0, got {weight!r}")
            self.term, self.weight = term, float(weight)

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            usv = self.env.unwrapped
            extra = self.weight * float(np.asarray(self.term(usv.chi_t(), usv.obstacle_distances(), usv.params.reward)))
            if not np.isfinite(extra):
                raise ValueError(f"the reward term returned a non-finite value ({extra!r})")
            info = {**info, "extra_reward": extra}
            return obs, float(reward) + extra, terminated, truncated, info

    return ShapedReward


def shaped_env(config, term: TermFn, weight: float, scenario: str = "CA1"):
    """A ``USVEnv`` of ``scenario`` with reward weights ``config`` plus ``weight * term``
    (the wrapper class is ``ShapedReward``)."""
    from navlab.envs.usv import USVEnv
    from navlab.experiments import ch04

    name = grid_name(config)
    params = ch04.env_params(scenario, name) if name else None
    if params is None:
        from navlab.envs.usv import USVParams

        params = USVParams(scenario=scenario, reward=config, allocation=ch04.CONFIG.allocation)
    return _shaped_reward_wrapper()(USVEnv(params), term, weight)


def finetune_with_term(config, term: TermFn, weight: float, steps: int, seed: int = 0,
                       target: RewardTarget = CA1_TARGET):
    """Continue training the pretrained agent of ``config`` with ``weight * term`` added to its reward.

    PPO (Stable-Baselines3, the chapter's hyperparameters) continues from the pretrained weights
    for ``steps`` environment steps (at least one rollout of ``n_steps``) on ``target.scenario``.
    Returns the fine-tuned model; evaluate it with ``ch04.evaluate`` like any other agent.
    """
    import torch

    from navlab.experiments import ch04
    from navlab.seeding import seed_everything

    torch.set_num_threads(1)
    name = grid_name(config)
    if name is None:
        raise ValueError(f"{config} is not on the study's grid: there is no pretrained agent to fine-tune")
    env = shaped_env(config, term, weight, target.scenario)
    seed_everything(seed, env)
    model = ch04.load_agent(target.scenario, name, 0)
    model.set_random_seed(seed)
    model.set_env(env)
    model.learn(int(steps), reset_num_timesteps=False, progress_bar=False)
    return model


# ================================================================================================
# Command line
# ================================================================================================


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m navlab.course", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="otter assign every assignment (or the named ones)")
    b.add_argument("names", nargs="*", help=f"assignments (default: all of {', '.join(list_assignments())})")
    b.add_argument("--out", default=str(BUILD_DIR), help="build folder (default course/_build)")
    b.add_argument("--run-tests", action="store_true", help="also let otter assign run the tests on the solution")
    g = sub.add_parser("grade", help="grade one submission offline with otter run")
    g.add_argument("submission")
    g.add_argument("--assignment", required=True)
    g.add_argument("--build", default=str(BUILD_DIR))
    g.add_argument("--out", default=".", help="where results.json goes (default: here)")
    c = sub.add_parser("check", help="check that a built student copy leaks no hidden test or solution")
    c.add_argument("name")
    c.add_argument("--build", default=str(BUILD_DIR))
    args = p.parse_args(argv)
    try:
        if args.command == "build":
            build_assignments(args.out, args.names, run_tests=args.run_tests)
            return 0
        if args.command == "grade":
            built = locate_build(args.assignment, args.build)
            report = grade(args.submission, built.autograder, out_dir=args.out)
            print(report.summary())
            print(f"graded in {report.seconds:.1f} s; results.json in {Path(args.out).resolve()}")
            return 0
        problems = check_student_copy(locate_build(args.name, args.build))
        for line in problems:
            print(line)
        print("clean" if not problems else f"{len(problems)} leak(s)")
        return 1 if problems else 0
    except CourseError as err:
        print(f"navlab.course: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
