"""The chapter notebooks' worked solutions (navlab.course.solutions): built from the student notebook
and course/solutions/*.yml, kept out of notebooks/, and each one accepted by its exercise's check."""

from __future__ import annotations

import math
import shutil

import nbformat
import numpy as np
import pytest

from navlab.course.solutions import (SOLUTIONS_DIR, build_all, build_solution_notebook, check_chapter_notebook,
                                     load_solutions, solution_files)


def _solutions(stem):
    return {s.exercise.split(" — ")[0]: s for s in load_solutions(SOLUTIONS_DIR / f"{stem}.yml")}


def test_every_chapter_with_exercises_has_solutions_and_they_build(tmp_path):
    stems = [f.stem for f in solution_files()]
    assert {"01_q_learning_vs_sarsa", "03_dqn_vs_a2c_connectivity", "04_ppo_reward_tradeoffs_usv"} <= set(stems)
    paths, leaks = build_all(tmp_path)
    assert leaks == []
    for path in paths:
        nb = nbformat.read(str(path), as_version=4)
        text = "\n".join(c.source for c in nb.cells)
        assert "Instructor copy with worked solutions" in nb.cells[0].source
        for s in load_solutions(SOLUTIONS_DIR / f"{path.stem}.yml"):
            assert f"Worked solution — {s.exercise}" in text
            assert s.solution.splitlines()[-1].strip() in text
        # no template is left: every exercise's "return None" / "= None" placeholder is filled
        assert "# YOUR CODE HERE" not in text


def test_leak_check_catches_a_solution_pasted_into_a_student_notebook(tmp_path):
    f = SOLUTIONS_DIR / "03_dqn_vs_a2c_connectivity.yml"
    assert check_chapter_notebook(f) == []
    nb_path = tmp_path / "03_dqn_vs_a2c_connectivity.ipynb"
    shutil.copy(f.parents[2] / "notebooks" / nb_path.name, nb_path)
    nb = nbformat.read(str(nb_path), as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(_solutions(f.stem)["Exercise 4"].solution))
    nbformat.write(nb, str(nb_path))
    leaks = check_chapter_notebook(f, notebooks_dir=tmp_path)
    assert leaks and all("Exercise 4" in line for line in leaks)


def test_a_marker_that_is_not_unique_is_refused(tmp_path):
    from navlab.course.otter_tools import CourseError

    bad = tmp_path / "01_q_learning_vs_sarsa.yml"
    bad.write_text("- exercise: x\n  marker: import\n  mode: line\n  solution: y = 1\n")
    with pytest.raises(CourseError, match="not exactly one"):
        build_solution_notebook(bad, tmp_path)
    bad.write_text("- exercise: x\n  marker: PREDICTION = None\n  mode: paste\n  solution: y = 1\n")
    with pytest.raises(CourseError, match="mode"):
        load_solutions(bad)


def _define(code, **ns):
    ns.setdefault("np", np)
    ns.setdefault("math", math)
    exec(compile(code, "<solution>", "exec"), ns)  # the worked solution, as the instructor copy runs it
    return ns


def test_chapter_01_solutions_pass_their_checks():
    from navlab.exercises import ch01 as ex

    s = _solutions("01_q_learning_vs_sarsa")
    ns = _define(s["Exercise 0"].solution)
    assert "correct" in ex.check_bellman_backups(ns["q_pi_sweep"], ns["q_star_sweep"])
    ns = _define(s["Exercise 1"].solution)
    assert "correct" in ex.check_expected_sarsa_target(ns["expected_sarsa_target"])
    assert "correct" in ex.check_own_map(_define(s["Exercise 3"].solution)["MY_MAP"])
    assert _define(s["Exercise 2"].solution)["PREDICTION"] == "shorter"


def test_chapter_03_solutions_pass_their_checks():
    from navlab.exercises import ch03 as ex
    from navlab.experiments.ch03 import a2c_fixed_rollout, dqn_fixed_batch

    s = _solutions("03_dqn_vs_a2c_connectivity")
    assert "correct" in ex.check_broken_line(_define(s["Exercise 1"].solution)["BROKEN_LINE"], start=0)
    assert "correct" in ex.check_nlos_drop(_define(s["Exercise 2"].solution)["NLOS_DROP_DB"])
    assert "correct" in ex.check_dqn_td_loss(_define(s["Exercise 4"].solution)["dqn_td_loss"], dqn_fixed_batch())
    ns = _define(s["Exercise 5"].solution)
    rollout = a2c_fixed_rollout()
    assert "correct" in ex.check_a2c_advantages(ns["a2c_advantages"], rollout)
    assert "correct" in ex.check_a2c_losses(ns["a2c_losses"], rollout)


def test_chapter_04_solutions_pass_their_checks():
    from navlab.exercises import ch04 as ex
    from navlab.experiments.ch04 import ppo_fixed_batch

    s = _solutions("04_ppo_reward_tradeoffs_usv")
    assert ex.check_penalty_balance(_define(s["Exercise 1"].solution)["gamma_oa_answer"]).startswith("correct")
    ns = _define(s["Exercise 4"].solution, exercises=ex)
    assert ex.check_gae(ns["gae"]).startswith("correct")
    ns = _define(s["Exercise 5"].solution)
    assert ex.check_clipped_surrogate(ns["clipped_surrogate"], ppo_fixed_batch()).startswith("correct")


def test_tags_reach_the_solution_cell(tmp_path):
    path = build_solution_notebook(SOLUTIONS_DIR / "04_ppo_reward_tradeoffs_usv.yml", tmp_path)
    nb = nbformat.read(str(path), as_version=4)
    cell = [c for c in nb.cells if c.cell_type == "code" and "MY_CA1_CHOICE = max(lower" in c.source]
    assert len(cell) == 1 and "raises-exception" in cell[0].metadata["tags"]


def test_chapter_03_placement_solution_passes_its_check():
    """The worked search of Exercise 3, run on the shipped agents (a few flights), finds an accepted placement."""
    from navlab.exercises import ch03 as ex

    code = _solutions("03_dqn_vs_a2c_connectivity")["Exercise 3"].solution
    ns = _define(code, disagreement=ex.disagreement)
    assert "correct" in ex.check_disagreement(ns["PLACEMENT"])
