"""The chapter notebooks' worked solutions (navlab.course.solutions): built from the student notebook
and course/solutions/*.yml, kept out of notebooks/, and each one accepted by its exercise's check."""

from __future__ import annotations

import math
import re
import shutil

import nbformat
import numpy as np
import pytest

from navlab.course.solutions import (SOLUTIONS_DIR, build_all, build_solution_notebook, check_chapter_notebook,
                                     load_solutions, solution_files)


def _solutions(stem):
    return {s.exercise.split(" — ")[0]: s for s in load_solutions(SOLUTIONS_DIR / f"{stem}.yml")}


ALL_CHAPTERS = {"01_q_learning_vs_sarsa", "02_dqn_depth_images", "03_dqn_vs_a2c_connectivity",
                "04_ppo_reward_tradeoffs_usv", "05_ddpg_ibvs", "06_safersac"}


def test_every_chapter_with_exercises_has_solutions_and_they_build(tmp_path):
    stems = [f.stem for f in solution_files()]
    assert ALL_CHAPTERS <= set(stems)
    paths, leaks = build_all(tmp_path)
    assert leaks == []  # no student notebook holds a solution or answers an exercise in its own words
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
    nb.cells.append(nbformat.v4.new_code_cell(_solutions(f.stem)["Exercise 2"].solution))  # DQN's TD loss
    nbformat.write(nb, str(nb_path))
    leaks = check_chapter_notebook(f, notebooks_dir=tmp_path)
    assert leaks and all("Exercise 2" in line for line in leaks)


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
    assert "correct" in ex.check_dqn_td_loss(_define(s["Exercise 2"].solution)["dqn_td_loss"], dqn_fixed_batch())
    assert "correct" in ex.check_nlos_drop(_define(s["Exercise 4"].solution)["NLOS_DROP_DB"])
    ns = _define(s["Exercise 3"].solution)
    rollout = a2c_fixed_rollout()
    assert "correct" in ex.check_a2c_advantages(ns["a2c_advantages"], rollout)
    assert "correct" in ex.check_a2c_losses(ns["a2c_losses"], rollout)


def test_chapter_04_solutions_pass_their_checks():
    from navlab.exercises import ch04 as ex
    from navlab.experiments.ch04 import ppo_fixed_batch

    s = _solutions("04_ppo_reward_tradeoffs_usv")
    ns = _define(s["Exercise 1"].solution, exercises=ex)
    assert ex.check_gae(ns["gae"]).startswith("correct")
    ns = _define(s["Exercise 2"].solution)
    assert ex.check_clipped_surrogate(ns["clipped_surrogate"], ppo_fixed_batch()).startswith("correct")
    assert ex.check_penalty_balance(_define(s["Exercise 3"].solution)["gamma_oa_answer"]).startswith("correct")


def _ch04_ca1_summaries(budget):
    """``summaries["CA1"]`` as notebook 04 builds it at ``budget``: the CA1 grid's evaluations, read from the
    evaluation cache beside the shipped agents (as the notebook's ``ch04.run(..., cache="read")`` does)."""
    from navlab.experiments import ch04

    seeds = ch04.scenario_seeds("CA1", ch04.default_seeds(budget), budget=budget)
    return {"CA1": ch04.summarise(ch04.evaluate_grid("CA1", seeds, budget, progress=False, n_jobs=1, cache="read"))}


@pytest.mark.parametrize("budget", ["smoke", "quick"])
def test_chapter_04_weights_and_prediction_solutions_pass_at_smoke_and_quick(budget):
    """Exercises 4 and 5 of notebook 04 are graded on the shipped agents: their worked solutions pass outright at
    the CI budget and at the classroom one (no ``raises-exception``), on the data the notebook computes."""
    import torch

    from navlab.envs.usv import RewardConfig
    from navlab.exercises import ch04 as ex
    from navlab.experiments import ch04

    torch.set_num_threads(1)
    s = _solutions("04_ppo_reward_tradeoffs_usv")
    summaries = _ch04_ca1_summaries(budget)
    choice = _define(s["Exercise 4"].solution, summaries=summaries)["MY_CA1_CHOICE"]
    assert ex.check_ca1_choice(choice, summaries["CA1"]).startswith("correct")
    prediction = _define(s["Exercise 5"].solution, summaries=summaries)["MY_PREDICTION"]
    n_grade = max(ch04.CONFIG(budget).eval_episodes, 200)  # the notebook's N_GRADE
    _, ep = ch04.reward_episodes(RewardConfig(gamma_oa=0.3, gamma_tc=0.05), "CA1", seed=0, budget=budget,
                                 n_episodes=n_grade)
    assert ex.check_prediction_band(prediction, ep).startswith("within")


def test_ch04_choice_check_rejects_every_agent_but_the_best_lower_bound():
    """On the quick data, only the highest Wilson lower bound passes; the runners-up (whose intervals overlap
    the winner's) and a high rate over few episodes are refused, and a wrong answer is not told the winner."""
    from navlab.exercises import ch04 as ex

    summary = _ch04_ca1_summaries("quick")["CA1"]
    choice = _define(_solutions("04_ppo_reward_tradeoffs_usv")["Exercise 4"].solution, summaries={"CA1": summary})
    best = choice["MY_CA1_CHOICE"]
    for name in sorted(set(summary["name"]) - {best}):
        with pytest.raises(AssertionError) as err:
            ex.check_ca1_choice(name, summary)
        assert best not in str(err.value)
    lucky = summary.copy()
    lucky.loc[len(lucky)] = {**summary.iloc[0].to_dict(), "name": "C_9_9", "target_reached": 100.0, "episodes": 5}
    with pytest.raises(AssertionError, match="not the highest"):  # 5/5: a lower bound of 57 %
        ex.check_ca1_choice("C_9_9", lucky)


def test_no_worked_solution_hides_a_failure():
    """A worked solution must pass its check outright: no solution cell is tagged ``raises-exception``."""
    tagged = [(f.name, s.exercise) for f in solution_files() for s in load_solutions(f) if "raises-exception" in s.tags]
    assert tagged == []


def test_tags_reach_the_solution_cell(tmp_path):
    """The ``tags`` of a solutions entry reach the solution cell (for tags other than raises-exception, e.g. a
    cell an instructor hides); shown on a copy of chapter 04's file with a tag added."""
    src = SOLUTIONS_DIR / "04_ppo_reward_tradeoffs_usv.yml"
    tagged = tmp_path / src.name
    tagged.write_text(src.read_text().replace('  marker: "MY_CA1_CHOICE = None"\n',
                                              '  marker: "MY_CA1_CHOICE = None"\n  tags: [hide-input]\n'))
    path = build_solution_notebook(tagged, tmp_path / "out")
    nb = nbformat.read(str(path), as_version=4)
    cell = [c for c in nb.cells if c.cell_type == "code" and "MY_CA1_CHOICE = max(lower" in c.source]
    assert len(cell) == 1 and "hide-input" in cell[0].metadata["tags"]


def test_chapter_03_placement_solution_passes_its_check():
    """The worked search of Exercise 5, run on the shipped agents (a few flights), finds an accepted placement."""
    from navlab.exercises import ch03 as ex

    code = _solutions("03_dqn_vs_a2c_connectivity")["Exercise 5"].solution
    ns = _define(code, disagreement=ex.disagreement)
    assert "correct" in ex.check_disagreement(ns["PLACEMENT"])


# ---------------------------------------------------------------- chapters 02, 05 and 06
def _student_copy(tmp_path, stem):
    nb_path = tmp_path / f"{stem}.ipynb"
    shutil.copy(SOLUTIONS_DIR.parents[1] / "notebooks" / nb_path.name, nb_path)
    return nb_path, nbformat.read(str(nb_path), as_version=4)


def test_leak_check_catches_a_pasted_solution_in_a_new_chapter(tmp_path):
    f = SOLUTIONS_DIR / "02_dqn_depth_images.yml"
    assert check_chapter_notebook(f) == []
    nb_path, nb = _student_copy(tmp_path, f.stem)
    sol = _solutions(f.stem)["Exercise B"].solution
    nb.cells.append(nbformat.v4.new_markdown_cell("A hint:\n\n" + "\n".join(sol.splitlines()[2:4])))  # two lines, as text
    nbformat.write(nb, str(nb_path))
    leaks = check_chapter_notebook(f, notebooks_dir=tmp_path)
    assert len(leaks) == 2 and all("Exercise B" in line and "solution line" in line for line in leaks)


def test_leak_check_catches_a_student_copy_that_answers_in_its_own_words(tmp_path):
    """A template already filled in (here with code that is not the worked solution's), or a second cell that
    defines the answer, is refused; the untouched student copy is clean."""
    f = SOLUTIONS_DIR / "05_ddpg_ibvs.yml"
    assert check_chapter_notebook(f) == []
    nb_path, nb = _student_copy(tmp_path, f.stem)
    i = next(i for i, c in enumerate(nb.cells) if "def my_interaction_rows(x, y, Z):" in c.source)
    nb.cells[i].source = ("def my_interaction_rows(x, y, Z):\n"
                          "    return np.array([[-1/Z, 0, x/Z, x*y, -1-x*x, y], [0, -1/Z, y/Z, 1+y*y, -x*y, -x]])")
    nb.cells.append(nbformat.v4.new_code_cell("# solution\ndef my_critic_target(model, r, s, d):\n    return r"))
    nbformat.write(nb, str(nb_path))
    leaks = check_chapter_notebook(f, notebooks_dir=tmp_path)
    assert any("Exercise 1" in ln and "already filled in" in ln for ln in leaks)
    assert any("Exercise 2" in ln and "also binds my_critic_target" in ln for ln in leaks)
    assert len(leaks) == 2


def test_chapter_02_solutions_pass_their_checks():
    from navlab.exercises import ch02 as ex

    s = _solutions("02_dqn_depth_images")
    assert "right" in ex.check_theta(_define(s["Exercise A"].solution)["my_theta"])
    batch = ex.loss_exercise_batch(seed=0, timesteps=400)  # the notebook's batch
    assert "matches" in ex.check_dqn_loss(_define(s["Exercise B"].solution)["my_dqn_loss"], batch)
    assert "correct" in ex.check_filter_step(_define(s["Exercise C"].solution)["my_filter_step"])


def test_chapter_02_checks_reject_the_mistakes_the_notes_name():
    """The worked notes name mistakes each check rejects; those not shown in tests/test_ch02_exercises.py are here."""
    from navlab.exercises import ch02 as ex

    for wrong in (lambda i, fov, n: fov / n * (i - n / 2),                        # not symmetric about 0
                  lambda i, fov, n: math.radians(fov / n * (i - (n - 1) / 2))):  # radians
        with pytest.raises(AssertionError):
            ex.check_theta(wrong)
    step = _define(_solutions("02_dqn_depth_images")["Exercise C"].solution)["my_filter_step"]

    def away(pings, previous, tol):  # steps by the tolerance away from the median
        out = step(pings, previous, tol)
        return out if previous is None or out == float(np.median(pings)) else 2 * previous - out

    with pytest.raises(AssertionError):
        ex.check_filter_step(away)


def test_chapter_05_solutions_pass_their_checks():
    import torch

    from navlab.exercises import ch05 as ex
    from navlab.experiments import ch05

    torch.set_num_threads(1)
    s = _solutions("05_ddpg_ibvs")
    assert "matches" in ex.check_interaction_row(_define(s["Exercise 1"].solution)["my_interaction_rows"])
    models, _ = ch05.load_models([0], "smoke")  # the notebook's agent at smoke: the pretrained seed-0 DDPG
    fn = _define(s["Exercise 2"].solution, torch=torch)["my_critic_target"]
    assert "matches" in ex.check_critic_target(fn, models[0])


def test_chapter_06_solutions_pass_their_checks():
    from navlab.exercises import ch06 as ex

    s = _solutions("06_safersac")
    batch = ex.sac_target_batch(seed=0)
    assert "correct" in ex.check_sac_target(_define(s["Exercise 1"].solution, batch=batch)["target"], batch)
    assert "correct" in ex.check_aasp_closed_form(_define(s["Exercise 2"].solution)["my_bounds"])
    assert "correct" in ex.check_ray_map(_define(s["Exercise 3"].solution)["mapped"])


def test_chapter_06_student_templates_are_unanswered_and_their_checks_say_so():
    """The student copy's template cells, run as they are, leave each answer open, and each check cell that
    follows its template reports "not answered" instead of failing (so the notebook runs top to bottom)."""
    from navlab.exercises import ch06 as ex

    nb = nbformat.read(str(SOLUTIONS_DIR.parents[1] / "notebooks" / "06_safersac.ipynb"), as_version=4)
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    for s in load_solutions(SOLUTIONS_DIR / "06_safersac.yml"):
        i = next(i for i, src in enumerate(code) if s.marker in src)
        assert "check_" in code[i + 1] and "check_" not in code[i], s.exercise  # a template, then its check cell
    batch = ex.sac_target_batch(seed=0)
    markers = ("target = None", "def my_bounds(", "mapped = None")
    templates = "\n".join(src for src in code if any(m in src for m in markers))
    ns = _define(templates.replace("batch = ex.sac_target_batch(seed=0)", ""), batch=batch, ex=ex)
    assert ns["target"] is None and ns["mapped"] is None and ns["my_bounds"](4.0, 1.0, 2.0, 8.0, 0.5) is None
    assert "not answered" in ex.check_sac_target(ns["target"], batch)
    assert "not answered" in ex.check_aasp_closed_form(ns["my_bounds"])
    assert "not answered" in ex.check_ray_map(ns["mapped"])


#: the instructor copies run at both budgets a class uses: smoke (CI's) and quick (the classroom default, where
#: the numbers mean something and a check tied to them can fail). Measured at quick, one at a time beside two
#: training runs on the kit's 2-core container (22 December 2026): 01 298 s, 03 77 s, 04 39 s (cached evaluation),
#: the others below in the closing note of that day; hence slow and a per-test timeout of 30 min.
SOLUTION_RUNS = [(stem, budget) for stem in sorted(ALL_CHAPTERS) for budget in ("smoke", "quick")]


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("stem, budget", SOLUTION_RUNS)
def test_solution_notebooks_run_and_every_check_passes(tmp_path, stem, budget, monkeypatch):
    """The instructor copy runs top to bottom at smoke and at quick; no check says "not attempted" or
    fails, and every exercise prints its verdict."""
    from nbclient import NotebookClient

    from navlab.paths import REPO_ROOT

    monkeypatch.setenv("NAVLAB_BUDGET", budget)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(str(build_solution_notebook(SOLUTIONS_DIR / f"{stem}.yml", tmp_path)), as_version=4)
    NotebookClient(nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(REPO_ROOT / "notebooks")}}).execute()
    printed = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                        if o.get("output_type") == "stream")
    assert "not attempted" not in printed and "not answered" not in printed
    n_exercises = len(load_solutions(SOLUTIONS_DIR / f"{stem}.yml"))
    verdicts = [ln for ln in printed.splitlines() if re.match(r"(correct|right|matches|within the band)\b", ln)]  # not "corrected, θ"
    assert len(verdicts) >= n_exercises, printed


def test_syllabus_matches_the_notebooks_and_every_chapter_has_time_estimates():
    """course/README.md: the 12-week syllabus numbers its weeks 1-12, names exactly the notebooks in notebooks/,
    one chapter week each, has foundation and project weeks and a project rubric; each chapter has a per-section
    estimate row whose minutes add up to its total."""
    root = SOLUTIONS_DIR.parents[1]
    readme = (root / "course" / "README.md").read_text()
    schedule = readme[readme.index("## Syllabus"):readme.index("### Project rubric")]
    all_weeks = [int(w) for w in re.findall(r"^\| (\d+) \| ", schedule, re.M)]
    assert all_weeks == list(range(1, 13))
    weeks = re.findall(r"^\| (\d+) \| [^|]*\| `(\d\d_\w+\.ipynb)`", schedule, re.M)
    assert sorted(nb for _, nb in weeks) == sorted(p.name for p in (root / "notebooks").glob("*.ipynb"))
    assert len({nb for _, nb in weeks}) == len(weeks)
    assert len(re.findall(r"\*\*Foundations", schedule)) == 3 and len(re.findall(r"\*\*Project", schedule)) == 3
    rubric = readme[readme.index("### Project rubric"):readme.index("## Learning objectives")]
    assert sum(int(p) for p in re.findall(r"^\| [^|]+ \| (\d+) \|", rubric, re.M)) == 100
    estimates = readme[readme.index("## Time for students"):readme.index("## How long each notebook takes")]
    rows = dict(re.findall(r"^\| (\w\w) \| (.*) \|$", estimates, re.M))
    assert {nb[:2] for _, nb in weeks} <= set(rows)
    for name, row in rows.items():
        sections, total = row.rsplit("|", 1)
        minutes = sum(int(m) for m in re.findall(r": (\d+)(?: ·|\s*$)", sections.strip()))
        h, m = re.fullmatch(r"≈ (\d+) h(?: (\d+))?", total.strip()).groups()
        assert minutes == 60 * int(h) + int(m or 0), name


# what each new chapter's check compares with: a worked solution must compute, not call these
REFERENCES = {"angles_corrected", "angles_printed", "UltrasonicFilter", "sb3_loss_on_batch", "critic_target",
              "projection_fd_rows", "interaction_matrix", "reference_target", "adaptive_bounds",
              "adaptive_bounds_batch", "solve_aasp", "ray_map", "map_action"}


@pytest.mark.parametrize("stem", ["02_dqn_depth_images", "05_ddpg_ibvs", "06_safersac"])
def test_new_solutions_compute_instead_of_calling_the_reference(stem):
    import ast

    for s in load_solutions(SOLUTIONS_DIR / f"{stem}.yml"):
        tree = ast.parse(s.solution)
        imports = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
        assert imports == [], f"{s.exercise}: imports {[ast.unparse(n) for n in imports]}"
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} & REFERENCES
        assert not names, f"{s.exercise}: calls the check's reference {names}"
        assert s.notes.strip() and "#" in s.solution, f"{s.exercise}: a worked solution explains itself"
