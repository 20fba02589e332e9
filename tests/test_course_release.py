"""The student release (``navlab course release``): what a class clones holds no master, hidden test or
worked solution, the leak check catches each planted kind, a refused release leaves nothing behind, and
the released tree installs and runs in a fresh virtual environment."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

pytest.importorskip("otter", reason="the course extra (otter-grader) builds the student copies")

from navlab.course import list_assignments  # noqa: E402
from navlab.course.leaks import master_secrets  # noqa: E402
from navlab.course.otter_tools import CourseError  # noqa: E402
from navlab.course.release import check_release, release, worked_solution_lines  # noqa: E402
from navlab.paths import REPO_ROOT  # noqa: E402

A1 = "a1_tabular_control"
A1_MASTER = REPO_ROOT / "course" / "assignments" / A1 / f"{A1}.ipynb"


@pytest.fixture(scope="module")
def a1_build(course_assignment) -> Path:
    """The session's build folder with A1 in it, built once with ``otter assign`` (tests/conftest.py's
    course_assignment)."""
    return course_assignment(A1)[0]


@pytest.fixture(scope="module")
def released(course_release) -> Path:
    """The session's whole student release (tests/conftest.py's course_release), read only."""
    return course_release


def test_release_holds_the_kit_and_student_copies_only(released):
    names = list_assignments()
    for rel in ("README.md", "Makefile", "pyproject.toml", "constraints.txt", "src/navlab/__init__.py",
                "data/maps", "docs/ch04.md", "course/README.md", *(f"course/assignments/{n}/{n}.ipynb" for n in names)):
        assert (released / rel).exists(), rel
    notebooks = sorted(p.name for p in (released / "notebooks").glob("*.ipynb"))
    assert notebooks == sorted(p.name for p in (REPO_ROOT / "notebooks").glob("*.ipynb"))
    for rel in ("course/solutions", "course/INSTRUCTORS.md", "tests", ".ci", "course/_build"):
        assert not (released / rel).exists(), rel
    assert not list(released.rglob("*autograder*.zip"))
    meta = json.loads((released / "RELEASE.json").read_text())
    assert meta["assignments"] == names and meta["leak_check"] == "clean" and len(meta["commit"]) >= 7
    # each student copy is otter's, not the master: no solution block and no hidden test in it
    for n in names:
        text = (released / "course" / "assignments" / n / f"{n}.ipynb").read_text()
        assert "BEGIN SOLUTION" not in text and "# HIDDEN" not in text.upper(), n
    # no tests/ in the release: its `make test` runs the notebooks
    assert "TEST_PATHS ?= notebooks" in (released / "Makefile").read_text()
    assert check_release(released, [REPO_ROOT / "course" / "assignments" / n / f"{n}.ipynb" for n in names]) == []


def _tree_with(tmp_path: Path, rel: str, text: str) -> Path:
    tree = tmp_path / "tree"
    path = tree / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return tree


def test_leak_check_finds_a_planted_solution_line_in_a_student_file(tmp_path):
    solution, hidden, _ = master_secrets(A1_MASTER)
    line = sorted(solution, key=len)[-1]
    tree = _tree_with(tmp_path, "docs/notes.md", f"some text\n    {line}\n")
    problems = check_release(tree, [A1_MASTER], solution_lines=set())
    assert any("solution line" in p and "docs/notes.md:2" in p for p in problems), problems


def test_leak_check_finds_a_planted_hidden_test_anywhere_even_in_src(tmp_path):
    _, hidden, _ = master_secrets(A1_MASTER)
    names = sorted(h for h in hidden if h.startswith("def test_"))
    assert names, "A1's master has hidden tests"
    tree = _tree_with(tmp_path, "src/navlab/extra.py", names[0] + "\n    pass\n")
    problems = check_release(tree, [A1_MASTER], solution_lines=set())
    assert any("hidden-test line" in p and "src/navlab/extra.py:1" in p for p in problems), problems


def test_leak_check_finds_a_worked_solution_master_zip_and_instructor_paths(tmp_path):
    worked = sorted(worked_solution_lines(), key=len)
    assert worked, "course/solutions/*.yml hold worked solutions"
    tree = _tree_with(tmp_path, "notebooks/99_copy.ipynb", json.dumps(
        {"cells": [{"cell_type": "code", "source": [worked[-1] + "\n"]},
                   {"cell_type": "raw", "source": ["# BEGIN QUESTION\n", "name: q1\n"]}]}))
    (tree / "course" / "solutions").mkdir(parents=True)
    (tree / "course" / "a1-autograder_2026.zip").write_bytes(b"PK")
    problems = check_release(tree, [A1_MASTER])
    assert any("solution line" in p and "99_copy.ipynb" in p for p in problems), problems
    assert any("master's delimiter" in p for p in problems), problems
    assert any("autograder zip" in p for p in problems), problems
    assert any("instructor-only path" in p and "course/solutions" in p for p in problems), problems


def test_generic_lines_are_not_leaks(tmp_path):
    tree = _tree_with(tmp_path, "notebooks/x.py", "import inspect\nimport numpy as np\nq = q\n")
    assert check_release(tree, [A1_MASTER], solution_lines=set()) == []


def test_refused_release_leaves_nothing_and_a_full_folder_is_refused(a1_build, tmp_path, monkeypatch):
    from navlab.course import release as rel_mod

    monkeypatch.setattr(rel_mod, "RELEASED_PATHS", rel_mod.RELEASED_PATHS + ("course/solutions",))
    out = tmp_path / "bad"
    with pytest.raises(CourseError, match="instructor-only path in the release: course/solutions"):
        release(out, build=a1_build, names=[A1])
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".bad")]
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("x")
    with pytest.raises(CourseError, match="not empty"):
        release(full, build=a1_build, names=[A1])


@pytest.mark.slow
def test_released_tree_installs_and_runs_in_a_fresh_venv(released, tmp_path):
    """A fresh venv gets the released tree installed editable, as `make lab` does; the kit's pinned
    dependencies come from this environment (a .pth file) so that the test downloads and builds nothing.
    The released package, its data and its command line must then work from outside the repository. (An editable
    install writes into the tree it installs, so it installs a copy of the session's shared release.)"""
    released = Path(shutil.copytree(released, tmp_path / "navlab-student", symlinks=True))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    Path(site, "kit_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "NAVLAB_DATA", "VIRTUAL_ENV"}}
    pip = subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index",
                          "-e", str(released)], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert pip.returncode == 0, pip.stdout[-2000:] + pip.stderr[-2000:]
    probe = ("import navlab, navlab.paths, navlab.pretrained as p; "
             "print(navlab.__file__); print(navlab.paths.data_dir()); print(len(p.list_pretrained('ch04')))")
    out = subprocess.run([str(py), "-c", probe], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    file_, data, n = out.stdout.split()
    assert Path(file_).resolve().is_relative_to(released.resolve()), file_
    assert Path(data).resolve() == (released / "data").resolve() and int(n) > 0
    cli = subprocess.run([str(py), "-m", "navlab", "list"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert cli.returncode == 0 and "ch01" in cli.stdout and "ch06" in cli.stdout, cli.stderr[-2000:]
    shutil.rmtree(venv)
