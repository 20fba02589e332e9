"""The course: every assignment builds, its solution gets full marks, its student copy runs (with and
without otter), a named wrong submission scores below full marks, and no hidden test or solution leaks
into the student copy (the CI steps of issues 5 and 22). Plus unit tests of navlab.course's helpers.

The end-to-end test builds into a temporary folder (not course/_build) and runs at the budget of
the environment (``make test`` sets smoke).
"""

from __future__ import annotations

import json
import shutil
import time
from functools import partial

import nbformat
import numpy as np
import pytest

from navlab import course
from navlab.course.leaks import hidden_test_outcomes
from navlab.agents.tabular import expected_sarsa, expected_sarsa_target, q_learning, sarsa
from navlab.envs import GridWorld

# otter-grader comes with the `course` extra, which `make test` installs; without it the end-to-end
# tests fail with navlab.course's message saying so (deliberately not skipped: CI must grade).

ASSIGNMENTS = ["a1_tabular_control", "a2_reward_design", "a3_dqn", "a4_actor_critic", "a5_servoing", "a6_safersac"]

#: One named wrong submission per assignment, graded end to end by the autograder: the worked solution with one
#: plausible mistake, ``(solution line, mistaken line, the question that must lose points)``.
WRONG_SUBMISSIONS = {
    "a1_tabular_control": ("target = r if terminated else r + gamma * q[s_next, a_next]",
                           "target = r + gamma * q[s_next, a_next]", None),  # bootstraps after the cliff
    "a2_reward_design": ("return -config.gamma_oa * np.sum(np.exp(-((d / config.beta) ** 4)), axis=-1)",
                         "return -config.gamma_oa * np.sum(np.exp(-((d / config.beta) ** 2)), axis=-1)", None),
    "a3_dqn": ("next_q = target_net(next_obs)", "next_q = q_net(next_obs)", "q2_td_loss"),
    "a4_actor_critic": ("advantages = returns - values.detach()", "advantages = returns - values", "q2_losses"),
    "a5_servoing": ("critic_target(next_obs, actor_target(next_obs))", "critic_target(next_obs, actor(next_obs))",
                    "q4_critic_loss"),
    "a6_safersac": ("soft_value = torch.min(q1_next, q2_next) - alpha * next_log_probs",
                    "soft_value = torch.max(q1_next, q2_next) - alpha * next_log_probs", "q1_critic_loss"),
}

# nbclient's traitlets, not ours
pytestmark = pytest.mark.filterwarnings("ignore:Traits should be given as instances:DeprecationWarning")


def _sarsa(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
    target = r if terminated else r + gamma * q[s_next, a_next]
    return q[s, a] + alpha * (target - q[s, a])


def _q_learning(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
    target = r if terminated else r + gamma * q[s_next].max()
    return q[s, a] + alpha * (target - q[s, a])


def _expected_sarsa(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
    return q[s, a] + alpha * (expected_sarsa_target(r, q[s_next], gamma, epsilon, terminated) - q[s, a])


def _expected_sarsa_own(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
    target = r if terminated else r + gamma * (epsilon * q[s_next].mean() + (1 - epsilon) * q[s_next].max())
    return q[s, a] + alpha * (target - q[s, a])


def _unfinished(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
    ...


# ------------------------------------------------------------------------------ the assignments
def test_every_assignment_has_a_master():
    assert course.list_assignments() == ASSIGNMENTS
    for name in ASSIGNMENTS:
        nb = nbformat.read(course.master_notebook(name), as_version=4)
        assert nb.cells[0].cell_type == "raw" and "ASSIGNMENT CONFIG" in nb.cells[0].source
        # committed without outputs, like every notebook of the kit
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{name} has outputs"
        tagged = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
        assert len(tagged) == 1 and "NAVLAB_BUDGET" in tagged[0].source


@pytest.mark.slow
@pytest.mark.parametrize("name", ASSIGNMENTS)
def test_assignment_builds_grades_and_hides_its_answers(name, tmp_path, course_assignment):
    """CI steps 1-5 for one assignment, in order; the wall time of each is printed."""
    from nbclient import NotebookClient

    times = {}
    # 1. build (otter assign; the build itself refuses a leaky student copy). The session builds each assignment
    #    once (tests/conftest.py's course_assignment, which the release and the book read too); this reads its result.
    folder, seconds = course_assignment(name)
    built = course.locate_build(name, folder)
    times["build"] = seconds
    assert built.student.is_file() and built.solution.is_file() and built.autograder.is_file()

    # 2. the solution gets full marks from the autograder (otter run, offline)
    solution = course.grade(built.solution, built.autograder)
    times["grade solution"] = solution.seconds
    assert solution.max_score > 0
    assert solution.full_marks, (
        f"the solution of {name} no longer gets full marks ({solution.summary()}); an API of the kit "
        f"that the assignment uses may have changed:\n{json.dumps(solution.failures, indent=1)}"
    )

    # 3. the student copy runs top to bottom without error (what a student gets first)
    work = tmp_path / "student_run"
    shutil.copytree(built.student.parent, work)
    nb = nbformat.read(work / built.student.name, as_version=4)
    t0 = time.perf_counter()
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(work)}}).execute()
    times["run student copy"] = time.perf_counter() - t0
    # ... also where only the kit is installed (a student's `make lab`: no otter-grader)
    nb = nbformat.read(work / built.student.name, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell("import sys\nsys.modules['otter'] = None  # as if not installed"))
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(work)}}).execute()
    # A cell's stream output can arrive in several chunks (the kernel flushes when it likes), so the text of
    # each check cell is joined before it is read.
    checks = ["".join(o.get("text", "") for o in c.get("outputs", []) if o.get("output_type") == "stream")
              for c in nb.cells if c.cell_type == "code" and "grader.check(" in c.source]
    assert checks and all("public tests skipped" in t for t in checks), checks

    # 4. a named wrong submission (the solution with one plausible mistake) goes through the autograder and scores
    #    below full marks, on the question the mistake is in. (Grading the blank student copy as well would add
    #    one more otter run per assignment; step 3 already runs that copy top to bottom.)
    right, mistaken, question = WRONG_SUBMISSIONS[name]
    wrong = nbformat.read(built.solution, as_version=4)
    hits = [c for c in wrong.cells if c.cell_type == "code" and right in c.source]
    assert len(hits) == 1, f"{name}: the line {right!r} is not in exactly one solution cell"
    hits[0].source = hits[0].source.replace(right, mistaken)
    nbformat.write(wrong, tmp_path / f"{name}.ipynb")
    report = course.grade(tmp_path / f"{name}.ipynb", built.autograder)
    times["grade wrong submission"] = report.seconds
    assert set(report.questions) == set(solution.questions) and report.max_score == solution.max_score
    assert 0 <= report.score < report.max_score, report.summary()
    lost = [q for q, (got, best) in report.questions.items() if got < best]
    assert lost and (question is None or question in lost), (lost, report.summary())

    # 5. no hidden test, no solution in the student copy (cells, otter metadata, other files)
    assert course.check_student_copy(built) == []
    meta_tests = nbformat.read(built.student, as_version=4).metadata["otter"]["tests"]
    assert "hidden=True" not in "".join(meta_tests.values())
    print(f"\n{name}: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items()))


# ------------------------------------------------------------------------------ leak check
def test_leak_check_finds_planted_hidden_test_and_solution(tmp_path):
    name = "a1_tabular_control"
    master = course.master_notebook(name)
    solution, hidden, public = course.master_secrets(master)
    assert "assert q3_answer == \"b\"" in hidden
    assert "target = r if terminated else r + gamma * q[s_next, a_next]" in solution
    assert 'q3_answer = "b"' in solution  # `x = value  # SOLUTION`, without its comment
    assert '"b"' not in solution  # lines under 8 characters are never secrets on their own
    assert not (solution | hidden) & public

    # a student copy with none of them is clean ...
    clean = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import numpy as np")])
    clean_path = tmp_path / "clean.ipynb"
    nbformat.write(clean, clean_path)
    assert course.check_student_copy((master, clean_path)) == []
    # ... and one with a hidden test pasted in, or a solution line, is not
    for planted in ("def test_q3_answer(q3_answer):\n    assert q3_answer == \"b\"",
                    "x = 1\n    target = r if terminated else r + gamma * q[s_next, a_next]"):
        leaky = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(planted)])
        path = tmp_path / "leaky.ipynb"
        nbformat.write(leaky, path)
        problems = course.check_student_copy((master, path))
        assert problems, planted
    # hidden tests hidden in otter's metadata are found too
    meta = nbformat.v4.new_notebook(cells=[])
    meta.metadata["otter"] = {"tests": {"q3": "def test_q3_answer(q3_answer):\n    assert q3_answer == \"b\"\n"}}
    path = tmp_path / "meta.ipynb"
    nbformat.write(meta, path)
    assert any("hidden test" in p for p in course.check_student_copy((master, path)))


def test_unknown_assignment_names_the_known_ones():
    with pytest.raises(course.CourseError, match="known assignments: a1_tabular_control"):
        course.master_notebook("a9_nothing")
    with pytest.raises(course.CourseError, match="not built"):
        course.locate_build("a1_tabular_control", "/nonexistent/build")


def test_grade_rejects_missing_files(tmp_path):
    with pytest.raises(course.CourseError, match="submission not found"):
        course.grade(tmp_path / "none.ipynb", tmp_path / "none.zip")


def test_parse_results_reads_otter_results_json():
    results = {"tests": [
        {"name": "Public Tests", "visibility": "visible", "output": "", "status": "passed"},
        {"name": "q1", "score": 4.0, "max_score": 4.0, "output": "q1 results: All test cases passed!"},
        {"name": "q2", "score": 1.0, "max_score": 4.0, "output": "q2 - 1 result: failed"},
    ]}
    report = course.parse_results(results)
    assert (report.score, report.max_score) == (5.0, 8.0)
    assert report.questions == {"q1": (4.0, 4.0), "q2": (1.0, 4.0)}
    assert list(report.failures) == ["q2"] and not report.full_marks


# ------------------------------------------------------------------------------ A1 helpers
@pytest.mark.parametrize("text", ["....\n.#..\nSCCG", "S...#\n.C...\n...CG"])
@pytest.mark.parametrize("alpha,gamma,epsilon,seed", [(0.5, 0.95, 0.1, 0), (0.2, 1.0, 0.3, 7)])
def test_train_with_update_is_the_kits_loop(text, alpha, gamma, epsilon, seed):
    """With the SARSA / Q-learning / Expected SARSA updates the course loop reproduces the kit's agents;
    if chapter 01 changes its loop, this (and A1's hidden tests) fail and say so."""
    def env():
        return GridWorld.from_text(text, max_steps=60)
    got = course.train_with_update(env(), _sarsa, 50, alpha, gamma, epsilon, seed)
    np.testing.assert_array_equal(got.q, sarsa(env(), 50, alpha, gamma, epsilon, seed).q)
    got = course.train_with_update(env(), _q_learning, 50, alpha, gamma, epsilon, seed, uses_next_action=False)
    np.testing.assert_array_equal(got.q, q_learning(env(), 50, alpha, gamma, epsilon, seed).q)
    assert list(got.history["episode"]) == list(range(1, 51))
    got = course.train_with_update(env(), _expected_sarsa, 50, alpha, gamma, epsilon, seed, uses_next_action=False)
    np.testing.assert_allclose(got.q, expected_sarsa(env(), 50, alpha, gamma, epsilon, seed).q, atol=1e-12)


def test_unfinished_update_is_detected_and_rejected():
    assert course.is_implemented(_sarsa)
    assert not course.is_implemented(_unfinished)
    assert not course.is_implemented(lambda *args: float("nan"))
    with pytest.raises(TypeError, match="must return the new Q"):
        course.train_with_update(GridWorld.from_text("S.G"), _unfinished, 2)


def test_cliff_side_cells_and_comparison_table():
    env = GridWorld.from_text(".....\n.....\nSCCCG")
    along = [(2, 0), (1, 0), (1, 1), (1, 2), (1, 3), (1, 4), (2, 4)]
    away = [(2, 0), (1, 0), (0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (2, 4)]
    assert course.cliff_side_cells(env, along) == 3  # (1,1), (1,2), (1,3) lie above a C; (1,0), (1,4) do not
    assert course.cliff_side_cells(env, away) == 0
    table, runs = course.compare_on_map(env, {"q_learning": partial(q_learning, env, 80, 0.5, 0.95, 0.1),
                                              "sarsa": partial(sarsa, env, 80, 0.5, 0.95, 0.1)}, [0, 1])
    assert list(table["algorithm"]) == ["q_learning", "sarsa"]
    assert (table["seeds"] == 2).all() and len(runs["sarsa"]) == 2
    assert table["reaches_goal"].between(0, 1).all()


def test_student_copy_runs_without_otter(monkeypatch, capsys):
    """Students install the kit without the course extra: the grader stands in and says so."""
    import sys

    monkeypatch.setitem(sys.modules, "otter", None)  # `import otter` now raises ImportError
    grader = course.notebook_grader("a1_tabular_control.ipynb")
    assert grader.check("q1_sarsa") is None
    assert "public tests skipped" in capsys.readouterr().out


# ------------------------------------------------------------------------------ the hidden tests can fail
def _outcomes(name, question, namespace):
    """Pass (True) / fail (False) of each hidden test of ``question`` on ``namespace``."""
    return hidden_test_outcomes(course.master_notebook(name), question, namespace)


def test_a1_hidden_tests_pass_the_reference_and_catch_wrong_updates():
    def sarsa_with_max(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon=None):
        return _q_learning(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon)

    def sarsa_ignoring_terminal(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon=None):
        return q[s, a] + alpha * (r + gamma * q[s_next, a_next] - q[s, a])

    def expected_all_on_greedy(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
        return _q_learning(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon)

    def expected_uniform_only(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon):
        target = r if terminated else r + gamma * epsilon * q[s_next].mean()
        return q[s, a] + alpha * (target - q[s, a])

    assert all(_outcomes("a1_tabular_control", "q1_sarsa", {"sarsa_update": _sarsa}))
    assert all(_outcomes("a1_tabular_control", "q2_expected_sarsa", {"expected_sarsa_update": _expected_sarsa_own}))
    for wrong in (sarsa_with_max, sarsa_ignoring_terminal, _unfinished):
        assert not all(_outcomes("a1_tabular_control", "q1_sarsa", {"sarsa_update": wrong})), wrong.__name__
    for wrong in (expected_all_on_greedy, expected_uniform_only, _expected_sarsa, _unfinished):
        # _expected_sarsa is right but calls the kit's expected_sarsa_target: not the student's own
        assert not all(_outcomes("a1_tabular_control", "q2_expected_sarsa", {"expected_sarsa_update": wrong})), wrong.__name__
    assert _outcomes("a1_tabular_control", "q3_why_safe", {"q3_answer": "b"}) == [True]
    assert _outcomes("a1_tabular_control", "q3_why_safe", {"q3_answer": "a"}) == [False]
    assert _outcomes("a1_tabular_control", "q4_epsilon_to_zero", {"q4_answer": "a"}) == [False]


def test_a2_hidden_tests_pass_the_reference_and_catch_wrong_terms():
    from navlab.envs.usv import reward_terms

    def tc(chi_t, config):
        return config.gamma_tc * np.exp(config.delta * ((np.cos(np.asarray(chi_t, float)) + 1) / 2 - 1))

    def oa(d, config):
        return -config.gamma_oa * np.sum(np.exp(-((np.asarray(d, float) / config.beta) ** 4)), axis=-1)

    def oa_max_only(d, config):  # forgets the sum over obstacles
        d = np.asarray(d, float)
        return -config.gamma_oa * np.exp(-((d.min(axis=-1, initial=np.inf) / config.beta) ** 4))

    def tc_degrees(chi_t, config):  # treats radians as degrees
        return tc(np.radians(chi_t), config)

    def tc_kit(chi_t, config):  # right, but only calls reward_terms
        return reward_terms(chi_t, np.full(np.shape(chi_t) + (0,), np.inf), config).target_course

    ok = {"target_course_reward": tc, "obstacle_avoidance_reward": oa}
    assert all(_outcomes("a2_reward_design", "q1_reward_terms", ok))
    for wrong in ({"obstacle_avoidance_reward": oa_max_only}, {"target_course_reward": tc_degrees},
                  {"target_course_reward": tc_kit}):
        assert not all(_outcomes("a2_reward_design", "q1_reward_terms", {**ok, **wrong})), wrong

    def margin(chi_t, d, config):
        d = np.asarray(d, float)
        shape = np.broadcast(np.asarray(chi_t, float), np.zeros(d.shape[:-1])).shape
        nearest = d.min(axis=-1, initial=np.inf)
        return -np.clip(1 - nearest / 15, 0, 1) ** 2 * np.ones(shape)

    def rewards_closeness(chi_t, d, config):
        return -margin(chi_t, d, config)

    def kit_copy(chi_t, d, config):
        return 0.5 * reward_terms(chi_t, d, config).obstacle_avoidance / max(config.gamma_oa, 1e-9) / 3

    def unbounded(chi_t, d, config):
        return 10 * margin(chi_t, d, config)

    assert all(_outcomes("a2_reward_design", "q3_my_term", {"my_term": margin}))
    for wrong in (rewards_closeness, kit_copy, unbounded):
        assert not all(_outcomes("a2_reward_design", "q3_my_term", {"my_term": wrong})), wrong.__name__


# ------------------------------------------------------------------------------ the package's layout
def test_package_modules_hold_their_jobs_and_reexport_every_public_name():
    import importlib

    from navlab.course import a1_tabular_control, a2_reward_design, leaks, otter_tools

    for name in course.__all__:
        assert getattr(course, name) is not None, name
    assert course.build_assignment is otter_tools.build_assignment and course.grade is otter_tools.grade
    assert course.check_student_copy is leaks.check_student_copy
    assert course.train_with_update is a1_tabular_control.train_with_update
    assert course.finetune_with_term is a2_reward_design.finetune_with_term
    from navlab.envs.wrappers import ShapedReward

    assert course.ShapedReward is ShapedReward  # the wrapper lives in navlab.envs, the course re-exports it
    # the leak check knows nothing of otter: it only reads notebooks
    assert "otter_tools" not in importlib.import_module("navlab.course.leaks").__dict__


def test_command_line_runs_as_a_module_and_reports_errors_in_one_line(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "navlab.course", "check", "a1_tabular_control",
                           "--build", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "is not built in" in proc.stderr
    assert course.main(["check", "a9_nothing", "--build", str(tmp_path)]) == 2
    with pytest.raises(SystemExit):
        course.main(["explode"])


def test_check_student_copy_rejects_a_bad_argument():
    with pytest.raises(TypeError, match="BuiltAssignment or a"):
        course.check_student_copy(42)


# ------------------------------------------------------------------------------ A2 helpers
def test_grid_name_and_target():
    from navlab.envs.usv import RewardConfig

    assert course.grid_name(RewardConfig(gamma_oa=1.0, gamma_tc=0.05)) == "C_2_2"
    assert course.grid_name(RewardConfig(gamma_oa=0.1, gamma_tc=0.025)) == "C_1_1"
    assert course.grid_name(RewardConfig(gamma_oa=0.3, gamma_tc=0.05)) is None  # off the grid
    assert course.grid_name(RewardConfig(gamma_oa=1.0, gamma_tc=0.05, delta=2.0)) is None  # not the study's δ
    t = course.CA1_TARGET
    assert t.met({"success_rate": t.success_rate, "clearance": t.clearance})
    assert not t.met({"success_rate": t.success_rate - 0.01, "clearance": 100.0})
    assert not t.met({"success_rate": 1.0, "clearance": t.clearance - 0.1})
    assert not t.met({"success_rate": 1.0, "clearance": float("nan")})  # no successful episode
    assert "20 CA1 evaluation variations" in t.describe()


def test_a2_reads_the_shipped_evaluations_and_they_equal_a_fresh_one():
    """A2's pretrained evaluations come from chapter 04's shipped cache (``navlab course cache`` wrote them), and
    that cache holds what ``ch04.evaluate`` computes now, on any CPU: the outcomes exactly, the rest within
    ``ch04.CACHE_TOLERANCE``. Every grid agent is cached at every size A2 reads."""
    from dataclasses import replace

    from navlab.envs.usv import grid_names
    from navlab.experiments import ch04
    from navlab.pretrained import find_pretrained

    for n in course.a2_reward_design.A2_CACHED_EPISODES:
        data = json.loads(ch04.cache_path("shipped", n).read_text())
        for name in grid_names():
            record = find_pretrained(ch04.CHAPTER, ch04.agent_file_name("CA1", name, 0))
            assert ch04.evaluation_key(record, ch04.env_params("CA1", name), n) in data, (name, n)
    target = replace(course.CA1_TARGET, episodes=5)
    cached, _ = course.evaluate_pretrained(ch04.reward_for("C_1_2"), target)
    model = ch04.load_agent("CA1", "C_1_2", 0)
    fresh = ch04.evaluate(model, "CA1", ch04.reward_for("C_1_2"), 5)[list(ch04.EPISODE_COLUMNS)]
    assert list(cached["outcome"]) == list(fresh["outcome"])
    assert ch04.within_cache_tolerance(ch04.cache_differences(cached, fresh)) == []
    # the comparison can fail: another agent's cached episodes do not pass as C_1_2's
    other, _ = course.evaluate_pretrained(ch04.reward_for("C_3_3"), target)
    assert ch04.within_cache_tolerance(ch04.cache_differences(other, fresh))


def test_kit_metrics_are_chapter_04s_summary():
    import pandas as pd

    ep = pd.DataFrame({"outcome": ["target_reached", "target_reached", "collision", "step_limit"],
                       "mean_velocity": [1.0, 1.2, np.nan, np.nan], "min_distance": [10.0, 12.0, 1.0, 30.0]})
    m = course.kit_metrics(ep)
    assert m["success_rate"] == pytest.approx(0.5)
    assert m["clearance"] == pytest.approx(11.0)  # over the successful episodes only


def test_term_is_implemented_and_shaped_env():
    from navlab.envs.usv import RewardConfig, USVEnv
    from navlab.experiments import ch04

    def term(chi_t, d, config):
        return -np.clip(1 - np.asarray(d, float).min(axis=-1, initial=np.inf) / 15, 0, 1) ** 2 + 0 * np.asarray(chi_t)

    assert course.term_is_implemented(term)
    assert not course.term_is_implemented(lambda chi_t, d, config: ...)  # otter's prompt
    assert not course.term_is_implemented(lambda chi_t, d, config: 0.0)  # one number for a batch of three
    assert not course.term_is_implemented(lambda chi_t, d, config: np.full(3, np.nan))
    on_grid = RewardConfig(gamma_oa=1.0, gamma_tc=0.05)
    env = course.shaped_env(on_grid, term, 0.5)
    assert isinstance(env, course.ShapedReward) and isinstance(env.unwrapped, USVEnv)
    # built with the chapter's parameters for that agent, so the pretrained agent's parameter check passes
    assert env.unwrapped.params == ch04.env_params("CA1", "C_2_2")
    assert env.weight == 0.5 and env.term is term
    off = RewardConfig(gamma_oa=0.3, gamma_tc=0.05)
    assert course.shaped_env(off, term, 1.0).unwrapped.params.reward == off
    for fn in (course.evaluate_pretrained, lambda c: course.finetune_with_term(c, term, 1.0, 10)):
        with pytest.raises(ValueError, match="grid"):
            fn(off)


def test_a1_q5_hidden_tests_grade_the_effect_not_only_a_valid_map():
    """Q5 grades the safe-path effect itself: the model map passes; a valid map without the effect,
    and maps that break the rules, fail (run through the master's own otter tests)."""
    setup = {"SEEDS": [0, 1, 2], "EPISODES": 300, "ALPHA": 0.5, "GAMMA": 0.95, "EPSILON": 0.1}

    def graded(my_map):
        env = GridWorld.from_text(my_map)
        algos = {"q_learning": partial(q_learning, env, setup["EPISODES"], setup["ALPHA"], setup["GAMMA"], setup["EPSILON"]),
                 "sarsa": partial(sarsa, env, setup["EPISODES"], setup["ALPHA"], setup["GAMMA"], setup["EPSILON"])}
        table, _ = course.compare_on_map(env, algos, setup["SEEDS"])
        # the comparison table as the notebook builds it once both of the student's updates work
        table = __import__("pandas").concat(
            [table, table.assign(algorithm=["my_sarsa", "my_expected_sarsa"])], ignore_index=True)
        return _outcomes("a1_tabular_control", "q5_my_map", {"MY_MAP": my_map, "my_table": table, **setup})

    model = "..........\n..........\n...####...\nS.CCCCCC.G\n.........."
    assert all(graded(model))
    # valid (a C, a safe path, small) but the cliff lies off every sensible path: no effect to show
    no_effect = "S...G\n.....\n.....\n....C"
    assert graded(no_effect) == [True, False]  # the table is fine; the effect test is what rejects it
    no_cliff = "S...G\n.....\n....."
    assert not all(graded(no_cliff))


def test_a2_q2_and_q4_hidden_tests_reject_wrong_answers():
    """Q2 grades the target on the chosen agent (a grid pair that misses it fails); Q4 grades the
    student's metrics against the kit's on a fresh evaluation (percent instead of a fraction, and a
    clearance averaged over every episode, fail). Run through the master's own otter tests."""
    from navlab.envs.usv import RewardConfig
    from navlab.experiments import ch04

    right = RewardConfig(gamma_oa=0.1, gamma_tc=0.05)  # C_1_2, the worked solution's pair
    misses = RewardConfig(gamma_oa=5.0, gamma_tc=0.05)  # C_3_2: on the grid, far from the target
    assert _outcomes("a2_reward_design", "q2_weights", {"MY_WEIGHTS": right}) == [True]
    assert _outcomes("a2_reward_design", "q2_weights", {"MY_WEIGHTS": misses}) == [False]

    def good(episodes):
        ok = episodes["outcome"] == "target_reached"
        return {"success_rate": float(ok.mean()),
                "clearance": float(episodes.loc[ok, "min_distance"].mean()) if ok.any() else float("nan")}

    def percent(episodes):
        m = good(episodes)
        return {**m, "success_rate": 100.0 * m["success_rate"]}

    def clearance_over_all(episodes):
        return {**good(episodes), "clearance": float(episodes["min_distance"].mean())}

    # the pretrained agent stands in for the fine-tuned one: the test compares numbers, not training
    agent = ch04.load_agent(course.CA1_TARGET.scenario, course.grid_name(right), 0)
    episodes = ch04.evaluate(agent, course.CA1_TARGET.scenario, right, course.CA1_TARGET.episodes)

    def ns(fn):
        return {"ca1_metrics": fn, "tuned": agent, "tuned_episodes": episodes, "tuned_metrics": fn(episodes),
                "MY_WEIGHTS": right}

    assert _outcomes("a2_reward_design", "q4_metrics", ns(good)) == [True]
    for wrong in (percent, clearance_over_all):
        assert _outcomes("a2_reward_design", "q4_metrics", ns(wrong)) == [False], wrong.__name__


def test_course_imports_an_assignment_only_when_one_of_its_names_is_used():
    """``navlab.course`` is lazy (PEP 562): A1's names, or otter's tooling, load without torch; every public name
    still resolves, and an unknown one is an AttributeError naming it."""
    import subprocess
    import sys

    code = ("import sys\nfrom navlab import course\n"
            "course.train_with_update, course.grade, course.check_student_copy\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'navlab.course.a6_safersac') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
    missing = [n for n in course.__all__ if not hasattr(course, n)]
    assert not missing and "make_sac_actor" in dir(course)
    assert course.a2_reward_design.A2_CACHED_EPISODES  # a submodule, as an attribute
    with pytest.raises(AttributeError, match="no_such_name"):
        course.no_such_name  # noqa: B018
