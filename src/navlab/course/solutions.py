"""Worked solutions of the chapter notebooks' exercises, for instructors.

One source: the student notebook in ``notebooks/`` (committed without solutions) and, per
notebook, ``course/solutions/<stem>.yml``: a list of exercises, each with the ``marker`` that
finds its template cell, a ``mode`` — ``cell`` (replace the cell), ``line`` (replace the one line
holding the marker) or ``function`` (replace the ``def`` the marker starts, up to the next
unindented line) — the ``solution`` code, worked ``notes`` and optional cell ``tags``
(``raises-exception`` where a check rightly refuses the answer at ``smoke``). From these
:func:`build_solution_notebook` writes ``course/_build/solutions/<stem>.ipynb`` (git-ignored with
the rest of ``course/_build``): the student notebook with each template filled in and a "Worked
solution" note before it. :func:`check_chapter_notebook` is the leak check of the student side, in
two parts: no line of a solution (that is not already in its template) may appear in ``notebooks/``
(a pasted copy), and the student notebook must not answer an exercise in another way — its template
must still hold a placeholder (``None``, ``...`` or ``NotImplementedError``) where the solution goes,
and no other code cell may bind the name the template asks for (a "solution below" cell).

Command line: ``python -m navlab.course solutions [--out DIR]`` builds every notebook that has a
solutions file and leak-checks the student copies (exit status 1 on a leak).
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from navlab.course.otter_tools import BUILD_DIR, COURSE_DIR, CourseError
from navlab.paths import REPO_ROOT

SOLUTIONS_DIR = COURSE_DIR / "solutions"
NOTEBOOKS_DIR = REPO_ROOT / "notebooks"
MODES = ("cell", "line", "function")
_MIN_LINE = 8  # shorter lines carry no solution (as in navlab.course.leaks)


@dataclass(frozen=True)
class Solution:
    """One exercise's worked solution (a row of ``course/solutions/<stem>.yml``)."""

    exercise: str
    marker: str
    mode: str
    solution: str
    notes: str = ""
    tags: tuple[str, ...] = ()  # cell tags for the solution cell, e.g. "raises-exception"


def solution_files() -> list[Path]:
    """The solutions files, one per chapter notebook that has them."""
    return sorted(SOLUTIONS_DIR.glob("*.yml"))


def load_solutions(path: str | Path) -> list[Solution]:
    """Read and validate one solutions file; ``CourseError`` names the entry and the problem."""
    import yaml

    path = Path(path)
    rows = yaml.safe_load(path.read_text()) or []
    out = []
    for i, row in enumerate(rows):
        missing = [k for k in ("exercise", "marker", "mode", "solution") if not row.get(k)]
        if missing:
            raise CourseError(f"{path.name}, entry {i}: missing {', '.join(missing)}")
        if row["mode"] not in MODES:
            raise CourseError(f"{path.name}, entry {i} ({row['exercise']}): mode must be one of {MODES}, got {row['mode']!r}")
        out.append(Solution(row["exercise"], row["marker"], row["mode"], row["solution"].rstrip("\n"), row.get("notes", ""),
                            tuple(row.get("tags", ()))))
    return out


def _template_cell(nb, sol: Solution, name: str) -> int:
    hits = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and sol.marker in c.source]
    if len(hits) != 1:
        raise CourseError(f"{name}: {sol.exercise}: the marker {sol.marker!r} is in {len(hits)} code cells, not exactly one")
    return hits[0]


def _span(lines: list[str], sol: Solution) -> tuple[int, int]:
    """``[start, end)`` of the lines the solution replaces: all of them (``cell``), the marked line
    (``line``) or the ``def`` the marker starts with its indented body (``function``)."""
    if sol.mode == "cell":
        return 0, len(lines)
    start = next(i for i, ln in enumerate(lines) if sol.marker in ln)
    if sol.mode == "line":
        return start, start + 1
    end = start + 1  # "function": the def, its indented body and blank lines inside it
    while end < len(lines) and (not lines[end].strip() or lines[end].startswith((" ", "\t"))):
        end += 1
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1
    return start, end


def _fill(source: str, sol: Solution) -> str:
    if sol.mode == "cell":
        return sol.solution
    lines = source.splitlines()
    start, end = _span(lines, sol)
    return "\n".join(lines[:start] + sol.solution.splitlines() + lines[end:])


def build_solution_notebook(solutions_file: str | Path, out_dir: str | Path | None = None,
                            notebooks_dir: str | Path = NOTEBOOKS_DIR) -> Path:
    """Write the solution notebook of one solutions file (``<stem>.yml`` → ``<out_dir>/<stem>.ipynb``,
    default ``course/_build/solutions``); atomically, through :mod:`navlab.fileio`. Returns its path."""
    import nbformat
    from nbformat.v4 import new_markdown_cell

    from navlab.fileio import atomic_write_text

    solutions_file = Path(solutions_file)
    src = Path(notebooks_dir) / f"{solutions_file.stem}.ipynb"
    if not src.exists():
        raise CourseError(f"{solutions_file.name}: no notebook {src}")
    nb = nbformat.read(str(src), as_version=4)
    sols = load_solutions(solutions_file)
    targets = [(_template_cell(nb, s, src.name), s) for s in sols]
    for i, s in sorted(targets, key=lambda t: -t[0]):  # from the end, so the indices stay valid
        nb.cells[i].source = _fill(nb.cells[i].source, s)
        if s.tags:
            nb.cells[i].metadata["tags"] = sorted(set(nb.cells[i].metadata.get("tags", [])) | set(s.tags))
        nb.cells.insert(i, new_markdown_cell(f"**Worked solution — {s.exercise}** *(instructor copy)*\n\n{s.notes}".rstrip()))
    nb.cells.insert(0, new_markdown_cell(
        "> **Instructor copy with worked solutions** — built by `python -m navlab.course solutions` from "
        f"`notebooks/{src.name}` and `course/solutions/{solutions_file.name}`. Do not hand it out."))
    nbformat.validate(nb)
    out = Path(out_dir) if out_dir is not None else BUILD_DIR / "solutions"
    out.mkdir(parents=True, exist_ok=True)
    path = out / src.name
    atomic_write_text(path, nbformat.writes(nb))
    return path


def _norm(line: str) -> str:
    return " ".join(line.split())


_PLACEHOLDER = re.compile(r"\bNone\b|\bNotImplementedError\b|\.\.\.")  # what a template leaves to fill in


def _region(source: str, sol: Solution) -> str:
    """The part of a template cell that the solution replaces (the cell, the marked line or the def)."""
    lines = source.splitlines()
    start, end = _span(lines, sol)
    return "\n".join(lines[start:end])


def _bound_names(source: str) -> set[str]:
    """Names bound at the top level of a code cell (defs, classes, assignments); IPython magics ignored.
    A cell that does not parse as Python binds nothing we can see."""
    code = "\n".join("" if ln.lstrip().startswith(("%", "!")) else ln for ln in source.splitlines())
    try:
        tree = ast.parse(code)
    except SyntaxError:
        return set()
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
    return names


def _template_problems(nb, sol: Solution, name: str, template_index: int) -> list[str]:
    """An exercise the student notebook already answers: a template without its placeholder, or the
    answer's name bound in another code cell."""
    problems = []
    source = nb.cells[template_index].source
    region = _region(source, sol)
    code = "\n".join(ln.split("#")[0] for ln in region.splitlines())  # a placeholder in a comment does not count
    if not _PLACEHOLDER.search(code):
        problems.append(f"{name}: {sol.exercise}: the template is already filled in (no None, ... or "
                        f"NotImplementedError left where the solution goes): {region.splitlines()[0].strip()!r}")
    asked = _bound_names(region) & _bound_names(sol.solution)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code" or i == template_index:
            continue
        again = sorted(asked & _bound_names(cell.source))
        if again:
            first = cell.source.strip().splitlines()[0] if cell.source.strip() else ""
            problems.append(f"{name}: {sol.exercise}: code cell {i} also binds {', '.join(again)} "
                            f"(an answer outside its template cell?): {first!r}")
    return problems


def check_chapter_notebook(solutions_file: str | Path, notebooks_dir: str | Path = NOTEBOOKS_DIR) -> list[str]:
    """The leak check of a student notebook: each line of a solution that is not in its template
    cell (and is long enough to mean something) must appear nowhere in the notebook; each template
    must still hold its placeholder, and the name it asks for must be bound in no other code cell.
    Returns one message per problem (empty: clean)."""
    import nbformat

    solutions_file = Path(solutions_file)
    src = Path(notebooks_dir) / f"{solutions_file.stem}.ipynb"
    nb = nbformat.read(str(src), as_version=4)
    text = {_norm(ln) for c in nb.cells for ln in c.source.splitlines()}
    problems = []
    for s in load_solutions(solutions_file):
        hits = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and s.marker in c.source]
        if not hits:
            raise CourseError(f"{src.name}: {s.exercise}: the marker {s.marker!r} is in no code cell")
        # the first cell holding the marker is the template; a second one is already suspect
        template = {_norm(ln) for ln in nb.cells[hits[0]].source.splitlines()}
        for ln in s.solution.splitlines():
            n = _norm(ln)
            if len(n) >= _MIN_LINE and not n.startswith("#") and n not in template and n in text:
                problems.append(f"{src.name}: {s.exercise}: solution line in the student notebook: {ln.strip()!r}")
        problems += _template_problems(nb, s, src.name, hits[0])
    return problems


def build_all(out_dir: str | Path | None = None, files: Sequence[Path] | None = None) -> tuple[list[Path], list[str]]:
    """Build every solution notebook and leak-check every student notebook; ``(paths, problems)``."""
    paths, problems = [], []
    for f in files if files is not None else solution_files():
        problems += check_chapter_notebook(f)
        paths.append(build_solution_notebook(f, out_dir))
    return paths, problems
