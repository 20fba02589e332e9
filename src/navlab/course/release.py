"""The student release: the tree a class clones, with no masters, hidden tests or solutions.

``navlab course release --out DIR`` (:func:`release`) writes, into ``DIR``:

* the kit itself: ``README.md``, ``Makefile``, ``pyproject.toml``, ``constraints.txt``, ``conftest.py``, ``binder/``,
  ``environment.yml``, ``jupyter-config/``, ``src/``, ``data/``, ``docs/``, ``notebooks/``
  (the chapter notebooks are student copies already: committed without outputs or solutions);
* ``course/README.md`` (the syllabus) and, per assignment, the **student copy** that ``otter assign``
  builds (``course/assignments/<name>/<name>.ipynb``) with the support files otter put beside it;
* ``RELEASE.json``: what was released, from which commit, and the leak check's result.

Its ``make lab`` is the kit's; its ``make test`` runs the six chapter notebooks at smoke (there is no
``tests/`` folder to run).

It leaves out what only instructors hold: the assignment masters (questions, solutions and hidden
tests in one notebook), the autograder zips, ``course/solutions/`` (the chapter exercises' worked
solutions), ``course/INSTRUCTORS.md``, and ``tests/`` (the kit's tests show every hidden test
rejecting named wrong answers, which is to say they hold the answers).

The release is refused — and nothing is left at ``DIR`` — when :func:`check_release` finds a leak:
a line of a master's solution or hidden test, or of a worked solution, in any text file of the
tree a student reads (notebooks, docs, course, data), a hidden-test line anywhere (``src/``
included), or a file that only instructors may hold. ``src/`` is not searched for solution
*lines*: the kit's library implements the algorithms the assignments teach (that is what the
chapters run), so a generic line such as ``target = r + gamma * q_next`` may well appear there;
the checks refuse the kit's own functions submitted as an answer instead.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from navlab.course.leaks import _norm, check_student_copy, master_secrets
from navlab.course.otter_tools import (
    ASSIGNMENTS_DIR,
    BUILD_DIR,
    COURSE_DIR,
    CourseError,
    build_assignment,
    list_assignments,
    locate_build,
)
from navlab.paths import REPO_ROOT

#: What a student gets from the repository, as it is (paths relative to the repository root).
RELEASED_PATHS: tuple[str, ...] = (
    "README.md", "Makefile", "pyproject.toml", "constraints.txt", "environment.yml", ".gitignore", "conftest.py",
    "jupyter-config", "binder", "src", "data", "docs", "notebooks", "course/README.md",
)
#: Paths no release may hold, whatever else it copies.
INSTRUCTOR_ONLY: tuple[str, ...] = ("course/solutions", "course/INSTRUCTORS.md", "course/_build", "tests", ".ci")
#: Folders whose text a student reads: searched for solution lines as well as hidden-test lines.
STUDENT_TEXT: tuple[str, ...] = ("notebooks", "docs", "course", "data", "README.md")
_TEXT_SUFFIXES = {".py", ".ipynb", ".md", ".txt", ".json", ".yml", ".yaml", ".toml", ".cfg", ".csv", ".html"}
_MIN_LINE = 8  # shorter lines carry no solution (as in navlab.course.leaks)
_MASTER_MARKERS = ("# BEGIN QUESTION", "# BEGIN SOLUTION", "# BEGIN TESTS")


@dataclass
class ReleaseReport:
    """What :func:`release` wrote.

    Attributes:
        out: the release folder.
        assignments: the assignments whose student copies it holds.
        files: the number of files in it.
        commit: the git commit released (``"unknown"`` outside a git checkout).
        problems: leak-check findings (empty: the release was written).
    """

    out: Path
    assignments: list[str]
    files: int
    commit: str
    problems: list[str] = field(default_factory=list)

    def summary(self) -> str:
        return (f"released {self.files} files ({len(self.assignments)} assignment student copies: "
                f"{', '.join(self.assignments)}) from commit {self.commit[:12]} into {self.out}; leak check clean")


def _commit(root: Path) -> str:
    try:
        proc = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return proc.stdout.strip() if proc.returncode == 0 else "unknown"


def _tracked(root: Path, rel: str) -> list[Path]:
    """Files under ``rel`` that git tracks (so no caches, results or build folders travel); all files
    under it outside a git checkout."""
    try:
        proc = subprocess.run(["git", "ls-files", "-z", "--", rel], cwd=root, capture_output=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        proc = None
    if proc is not None and proc.returncode == 0:
        return [root / p for p in proc.stdout.decode().split("\0") if p and (root / p).is_file()]
    base = root / rel
    return [base] if base.is_file() else [p for p in base.rglob("*") if p.is_file() and "__pycache__" not in p.parts]


def _text_lines(path: Path) -> Iterable[tuple[int, str]]:
    if path.suffix not in _TEXT_SUFFIXES:
        return ()
    try:
        text = path.read_text()
    except (UnicodeDecodeError, OSError):
        return ()
    if path.suffix == ".ipynb":
        try:
            nb = json.loads(text)
            text = "\n".join("".join(c.get("source", "")) for c in nb.get("cells", []))
        except json.JSONDecodeError:
            pass
    return enumerate(text.splitlines(), start=1)


def worked_solution_lines(solutions_dir: Path = COURSE_DIR / "solutions") -> set[str]:
    """The lines of every worked solution in ``course/solutions/*.yml`` (whitespace-normalised, at
    least 8 characters), minus lines the kit's public code already shows (a template's own lines, a notebook's,
    the library's: :func:`_public_code_lines`)."""
    import yaml

    public = _public_code_lines()
    lines: set[str] = set()
    for path in sorted(solutions_dir.glob("*.yml")):
        for entry in yaml.safe_load(path.read_text()) or []:
            for line in str(entry.get("solution", "")).splitlines():
                norm = _norm(line)
                if len(norm) >= _MIN_LINE and norm not in public and not norm.startswith("#"):
                    lines.add(norm)
    return lines


def _public_code_lines(root: Path = REPO_ROOT) -> set[str]:
    """Every line of the kit's public code (``src/``, ``notebooks/``), whitespace-normalised."""
    lines: set[str] = set()
    for rel in ("src", "notebooks"):
        for path in _tracked(root, rel):
            lines.update(_norm(line) for _, line in _text_lines(path))
    return lines


def check_release(tree: str | Path, masters: Sequence[Path] | None = None,
                  solution_lines: set[str] | None = None) -> list[str]:
    """Leaks in a release tree; an empty list when it is clean.

    Args:
        tree: the release folder.
        masters: the assignment master notebooks whose secrets must not appear (default: all of them).
        solution_lines: worked-solution lines that must not appear (default: :func:`worked_solution_lines`).
    Returns:
        One message per problem: an instructor-only path, a master notebook, a hidden-test line
        anywhere, or a solution line in a file a student reads (``file:line: 'text'``).
    """
    tree = Path(tree)
    masters = list(masters) if masters is not None else [ASSIGNMENTS_DIR / n / f"{n}.ipynb" for n in list_assignments()]
    solution_lines = worked_solution_lines() if solution_lines is None else solution_lines
    problems = [f"instructor-only path in the release: {rel}" for rel in INSTRUCTOR_ONLY if (tree / rel).exists()]
    hidden: set[str] = set()
    solution = set(solution_lines)
    for master in masters:
        sol, hid, _ = master_secrets(master)
        hidden |= hid
        solution |= sol
    # A hidden test's `import inspect` or `if rng.random() < 0.3:` is no secret when the kit's own public code
    # has the same line; its test names (`def test_q3_hidden(...)`) and every other line are.
    public = _public_code_lines()
    hidden = {line for line in hidden if line.startswith("def test_") or line not in public}
    for path in sorted(p for p in tree.rglob("*") if p.is_file()):
        rel = path.relative_to(tree).as_posix()
        if path.name.endswith(".zip") and "autograder" in path.name:
            problems.append(f"an autograder zip in the release: {rel}")
            continue
        student_text = any(rel == s or rel.startswith(s + "/") for s in STUDENT_TEXT)
        for lineno, line in _text_lines(path):
            norm = _norm(line)
            if path.suffix == ".ipynb" and norm.upper().startswith(_MASTER_MARKERS):
                problems.append(f"{rel}:{lineno}: an otter master's delimiter {norm!r} (a master notebook)")
            elif norm in hidden:
                problems.append(f"{rel}:{lineno}: hidden-test line {norm!r}")
            elif student_text and norm in solution:
                problems.append(f"{rel}:{lineno}: solution line {norm!r}")
    return problems


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src, dst)


def _student_makefile(path: Path) -> None:
    """The release has no ``tests/``: its ``make test`` runs the chapter notebooks at smoke instead."""
    if not path.is_file():
        return
    text = path.read_text()
    line = "TEST_PATHS ?= tests notebooks"
    if line not in text:
        raise CourseError(f"{path}: no line {line!r} to point `make test` at the notebooks; update navlab.course.release")
    path.write_text(text.replace(line, "# student release: no tests/ folder, so `make test` runs the notebooks at smoke\n"
                                      "TEST_PATHS ?= notebooks"))


def release(out: str | Path, *, build: str | Path | None = None, names: Sequence[str] | None = None,
            root: Path = REPO_ROOT) -> ReleaseReport:
    """Write the student release into ``out`` (which must not exist or be empty).

    Args:
        out: the release folder.
        build: a folder where the assignments are already built (``course/_build`` after ``make
            assignments``); ``None`` builds them afresh into a temporary folder with ``otter assign``.
        names: the assignments to include (default ``None``: all; ``[]``: none, e.g. a quick release for a test).
        root: the repository to release (the kit's own by default).
    Returns:
        A :class:`ReleaseReport`.
    Raises:
        CourseError: ``out`` is not empty, an assignment does not build, or the leak check finds
            anything (the message lists every problem; nothing is left at ``out``).
    """
    out = Path(out).resolve()
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CourseError(f"release folder {out} exists and is not empty; name a new folder")
    names = list(names) if names is not None else list_assignments()
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.tmp") as tmp_name:
        tmp = Path(tmp_name)
        tree = tmp / "tree"
        for rel in RELEASED_PATHS:
            for path in _tracked(root, rel):
                _copy(path, tree / path.relative_to(root))
        built_dir = Path(build) if build is not None else tmp / "build"
        for name in names:
            built = locate_build(name, built_dir) if build is not None else build_assignment(name, built_dir)
            problems = check_student_copy(built)
            if problems:
                raise CourseError(f"the student copy of {name!r} leaks:\n  " + "\n  ".join(problems))
            for path in sorted(p for p in built.student.parent.rglob("*") if p.is_file()):
                _copy(path, tree / "course" / "assignments" / name / path.relative_to(built.student.parent))
        _student_makefile(tree / "Makefile")
        masters = [ASSIGNMENTS_DIR / n / f"{n}.ipynb" for n in names]
        problems = check_release(tree, masters)
        if problems:
            raise CourseError(f"the release leaks ({len(problems)} problem(s)); nothing written:\n  "
                              + "\n  ".join(problems[:40]))
        commit = _commit(root)
        files = sum(1 for p in tree.rglob("*") if p.is_file()) + 1
        (tree / "RELEASE.json").write_text(json.dumps(
            {"commit": commit, "assignments": names, "files": files, "leak_check": "clean",
             "left_out": list(INSTRUCTOR_ONLY) + ["course/assignments/*/ masters", "autograder zips"]},
            indent=2) + "\n")
        if out.exists():
            out.rmdir()
        tree.rename(out)
    return ReleaseReport(out, names, files, commit)
