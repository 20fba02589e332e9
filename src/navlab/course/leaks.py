"""The leak check: no hidden test and no solution may appear in a student copy.

It walks an otter *master* notebook (:func:`master_secrets` splits its lines into solution, hidden
test and public lines; :func:`master_tests` lists its tests) and looks for every secret line in the
built student copy (:func:`check_student_copy`). :func:`run_master_test` runs one test of the
master against a namespace, as otter does, so tests of the kit can show that each hidden test
fails on a wrong answer.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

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


def walk_master(master: str | Path) -> Iterator[MasterCell]:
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
    for mc in walk_master(master):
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
    for mc in walk_master(master):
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


def hidden_test_outcomes(master: str | Path, question: str, namespace: Mapping[str, Any]) -> list[bool]:
    """Pass (True) / fail (False) of each hidden test of ``question`` in ``master`` run against ``namespace``
    (:func:`run_master_test`): how tests of the kit show a hidden test accepting a solution and rejecting a
    named wrong answer."""
    results = []
    for hidden, source in master_tests(master)[question]:
        if not hidden:
            continue
        try:
            run_master_test(source, namespace)
            results.append(True)
        except Exception:  # noqa: BLE001 - any failure of a student's answer is a fail
            results.append(False)
    return results


def hidden_test_failures(master: str | Path, question: str, namespace: Mapping[str, Any]) -> list[str]:
    """The messages of the hidden tests of ``question`` in ``master`` that fail against ``namespace`` (empty: all
    pass): how tests of the kit show *which* named mistake a hidden test reports."""
    messages = []
    for hidden, source in master_tests(master)[question]:
        if hidden:
            try:
                run_master_test(source, namespace)
            except Exception as err:  # noqa: BLE001 - any failure is a rejection
                messages.append(str(err))
    return messages


def check_student_copy(built: Any) -> list[str]:
    """Problems with a student copy: hidden tests or solution lines that appear in it.

    Looks at every cell of the student notebook *and* at the tests otter stores in its metadata
    (the public ones belong there; hidden ones must not), and at the other files of the student
    folder. Returns a list of messages, empty when the copy is clean.

    Args:
        built: a :class:`navlab.course.BuiltAssignment` (anything with ``.master`` and
            ``.student`` paths), or ``(master, student_notebook)`` paths.
    """
    import nbformat

    if hasattr(built, "master") and hasattr(built, "student"):
        master, student = Path(built.master), Path(built.student)
    else:
        try:
            master, student = (Path(p) for p in built)
        except (TypeError, ValueError) as err:
            raise TypeError("built must be a BuiltAssignment or a (master, student_notebook) pair of paths, "
                            f"got {built!r}") from err
    solution, hidden, _ = master_secrets(master)
    nb = nbformat.read(str(student), as_version=4)
    texts = [_source(c) for c in nb.cells]
    tests_meta = nb.metadata.get("otter", {}).get("tests", {}) or {}
    texts += [t if isinstance(t, str) else json.dumps(t) for t in tests_meta.values()]
    for other in student.parent.rglob("*"):
        if other.is_file() and other != student and other.suffix in {".py", ".ipynb", ".txt", ".json"}:
            texts.append(other.read_text(errors="replace"))
    present = {_norm(line) for t in texts for line in t.splitlines()}
    problems = []
    for kind, secrets in (("hidden test", hidden), ("solution", solution)):
        for line in sorted(secrets):
            if line in present:
                problems.append(f"{kind} line found in {student.name}: {line!r}")
    return problems
