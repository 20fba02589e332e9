"""Assignments A3 (DQN on chapter 02's forest), A4 (actor-critic on chapter 03's city) and, in a section
of its own at the end, A5 (IBVS gain tuning and DDPG on chapter 05's servo world): each
hidden test accepts the worked solution and rejects named wrong answers (one-line mutations of the
solution, and the kit's own functions given as the answer); the training grade is the kit's noise
rule over three seeds. End to end (build, ``otter run`` on the solution and on a named wrong submission, the
student copy, the leak check) they go through tests/test_course.py with A1 and A2, once each. A6 (SAC with the
AASP on chapter 06's world) has the same kinds of tests in tests/test_course_a6.py.
"""

from __future__ import annotations

import importlib.util

import nbformat
import numpy as np
import pytest

from navlab import course
from navlab.course.leaks import hidden_test_failures, hidden_test_outcomes

pytestmark = pytest.mark.filterwarnings("ignore:Traits should be given as instances:DeprecationWarning")

HEADER = """import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from navlab import course
"""

# named wrong answers: (question, what it is, original line, wrong line) — one-line edits of the solution
A3_WRONG = [
    ("q1_replay_buffer", "samples empty slots", "idx = self.rng.integers(0, self.size,", "idx = self.rng.integers(0, self.capacity,"),
    ("q1_replay_buffer", "no ring (overwrites the last slot)", "self.pos = (self.pos + 1) % self.capacity",
     "self.pos = min(self.pos + 1, self.capacity - 1)"),
    ("q2_td_loss", "online net in the target", "next_q = target_net(next_obs)", "next_q = q_net(next_obs)"),
    ("q2_td_loss", "missing (1 - done) mask", "y = rewards + gamma * (1.0 - dones) * next_q", "y = rewards + gamma * next_q"),
    ("q2_td_loss", "wrong gamma (hard-coded 0.99)", "y = rewards + gamma * (1.0 - dones) * next_q",
     "y = rewards + 0.99 * (1.0 - dones) * next_q"),
    ("q2_td_loss", "target not detached", "with torch.no_grad():  # the target is a number", "if True:  #"),
    ("q2_td_loss", "square error instead of Huber", "return F.smooth_l1_loss(q, y)", "return F.mse_loss(q, y)"),
    ("q2_td_loss", "max over Q(s, .) instead of the action taken",
     "q = q_net(obs).gather(1, actions.long().view(-1, 1)).squeeze(1)", "q = q_net(obs).max(dim=1).values"),
    ("q3_target_update", "update in the wrong direction", "t.copy_(tau * p + (1.0 - tau) * t)", "p.copy_(tau * t + (1.0 - tau) * p)"),
    ("q3_target_update", "tau on the wrong network", "t.copy_(tau * p + (1.0 - tau) * t)", "t.copy_((1.0 - tau) * p + tau * t)"),
]
A4_WRONG = [
    ("q1_returns", "no cut at episode ends", "running = rewards[t] + gamma * (1.0 - dones[t]) * running",
     "running = rewards[t] + gamma * running"),
    ("q1_returns", "no bootstrap", "running = np.asarray(last_values, dtype=np.float32)",
     "running = 0.0 * np.asarray(last_values, dtype=np.float32)"),
    ("q1_returns", "wrong gamma (hard-coded 0.99)", "running = rewards[t] + gamma * (1.0 - dones[t]) * running",
     "running = rewards[t] + 0.99 * (1.0 - dones[t]) * running"),
    ("q2_losses", "advantage without baseline", "advantages = returns - values.detach()", "advantages = returns"),
    ("q2_losses", "actor loss with an un-detached advantage", "advantages = returns - values.detach()",
     "advantages = returns - values"),
    ("q2_losses", "critic loss with the wrong sign", "critic_loss = ((returns - values) ** 2).mean()",
     "critic_loss = -((returns - values) ** 2).mean()"),
    ("q2_losses", "actor loss with the wrong sign", "actor_loss = -(dist.log_prob(actions) * advantages).mean()",
     "actor_loss = (dist.log_prob(actions) * advantages).mean()"),
]


def _solution_source(name: str) -> str:
    """The worked solution's code cells of a master (the functions the questions ask for)."""
    cells = [mc for mc in course.walk_master(course.master_notebook(name))
             if mc.in_solution and mc.cell.cell_type == "code"]
    return HEADER + "\n\n".join("\n".join(mc.lines) for mc in cells) + "\n"


def _module(source: str, path, tag: str):
    """Import ``source`` from a file (the hidden tests read an answer's source with ``inspect``)."""
    file = path / f"answer_{tag}.py"
    file.write_text(source)
    spec = importlib.util.spec_from_file_location(f"answer_{tag}", file)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return vars(mod)


def _mutated(source: str, old: str, new: str) -> str:
    assert source.count(old) == 1, f"the solution no longer holds {old!r} exactly once"
    return source.replace(old, new)


def _outcomes(name, question, namespace):
    """Pass (True) / fail (False) of each hidden test of ``question`` on ``namespace``."""
    return hidden_test_outcomes(course.master_notebook(name), question, namespace)


def _fails_with(name, question, namespace):
    """The assertion messages of the failing hidden tests of ``question``."""
    return hidden_test_failures(course.master_notebook(name), question, namespace)


# ------------------------------------------------------------------------------ the grading rule
def test_training_target_needs_every_seed_beyond_the_spread():
    t = course.TrainingTarget(threshold=10.0, seeds=(0, 1, 2))
    assert t.met([20.0, 21.0, 19.0])
    assert t.decide([40.0, 11.0, 2.0]).holds == "undetermined"  # one lucky seed: the spread straddles it
    assert t.decide([1.0, 2.0, 3.0]).holds == "no"
    assert t.decide([20.0, float("nan"), 20.0]).holds == "no"
    with pytest.raises(ValueError, match="one score per seed"):
        t.decide([50.0])  # one seed decides nothing
    assert "mean − std above 10" in t.describe()
    assert course.A3_TARGET.seeds == course.A4_TARGET.seeds == (0, 1, 2)


def test_own_code_problems_refuse_the_kits_functions():
    from navlab.agents.sb3 import ddpg
    from navlab.experiments import ch02

    assert course.own_code_problems(ch02.td_loss)
    assert course.own_code_problems(ddpg.critic_target)
    assert course.own_code_problems(_mutated) == []
    assert course.own_code_problems(_outcomes, kit_calls=True) == []  # a loop may call navlab.course
    ns = _module("from navlab.experiments.ch02 import td_loss\n\ndef f(a, b):\n    return td_loss(a, b)\n",
                 __import__("pathlib").Path(__import__("tempfile").mkdtemp()), "kitcall")
    assert any("navlab" in p for p in course.own_code_problems(ns["f"]))


def test_references_sit_between_random_and_the_target():
    """The thresholds are far from both ends: the random policy scores well below them."""
    assert course.random_policy_returns().mean() < course.A3_TARGET.threshold - 10
    assert course.random_policy_score() < course.A4_TARGET.threshold - 2


# ------------------------------------------------------------------------------ the hidden tests
@pytest.mark.parametrize("name,questions,wrong", [
    ("a3_dqn", ["q1_replay_buffer", "q2_td_loss", "q3_target_update"], A3_WRONG),
    ("a4_actor_critic", ["q1_returns", "q2_losses"], A4_WRONG),
])
def test_hidden_tests_pass_the_solution_and_reject_named_wrong_answers(name, questions, wrong, tmp_path):
    source = _solution_source(name)
    ok = _module(source, tmp_path, "solution")
    for q in questions:
        assert all(_outcomes(name, q, ok)), (q, _fails_with(name, q, ok))
    for i, (q, what, old, new) in enumerate(wrong):
        ns = _module(_mutated(source, old, new), tmp_path, f"wrong{i}")
        assert not all(_outcomes(name, q, ns)), f"{name} {q}: the hidden tests accept the wrong answer '{what}'"


def test_hidden_tests_reject_the_kits_reference_functions(tmp_path):
    from navlab.experiments import ch02

    ok = _module(_solution_source("a3_dqn"), tmp_path, "solution3")
    assert not all(_outcomes("a3_dqn", "q2_td_loss", {**ok, "dqn_loss": ch02.td_loss}))
    ok4 = _module(_solution_source("a4_actor_critic"), tmp_path, "solution4")
    from navlab.exercises import ch03 as ex3

    kit = next(getattr(ex3, n) for n in dir(ex3) if n.startswith("check_a2c"))
    assert not all(_outcomes("a4_actor_critic", "q2_losses", {**ok4, "a2c_losses": kit}))
    # a training loop that is SB3's: refused before any training
    sb3 = _module(HEADER + "def train_dqn(settings, seed):\n    from stable_baselines3 import DQN\n"
                  "    return DQN('MlpPolicy', course.a3_env()).learn(10).q_net, []\n", tmp_path, "sb3")
    msgs = _fails_with("a3_dqn", "q4_train", sb3)
    assert msgs and "stable_baselines3" in msgs[0]


def test_hidden_messages_name_the_mistake_never_the_reference_value(tmp_path):
    """A wrong loss is told which known mistake it matches, not the number it should be."""
    import re

    source = _solution_source("a3_dqn")
    ns = _module(_mutated(source, "next_q = target_net(next_obs)", "next_q = q_net(next_obs)"), tmp_path, "online")
    msgs = _fails_with("a3_dqn", "q2_td_loss", ns)
    assert msgs and "online network" in msgs[0]
    assert not re.search(r"\d\.\d{3,}", msgs[0]), msgs[0]  # no loss value printed
    ns = _module(_mutated(_solution_source("a4_actor_critic"), "advantages = returns - values.detach()",
                          "advantages = returns"), tmp_path, "nobase")
    msgs = _fails_with("a4_actor_critic", "q2_losses", ns)
    assert msgs and "no baseline" in msgs[0] and not re.search(r"\d\.\d{3,}", msgs[0])


# ------------------------------------------------------------------------------ training graded (slow)
@pytest.mark.slow
def test_training_grade_accepts_the_solution_and_rejects_a_loop_that_does_not_learn(tmp_path):
    source = _solution_source("a3_dqn")
    ok = _module(source, tmp_path, "sol")
    assert _outcomes("a3_dqn", "q4_train", ok) == [True]
    frozen = _module(_mutated(source, "            optimizer.step()", "            pass"), tmp_path, "frozen")
    assert _outcomes("a3_dqn", "q4_train", frozen) == [False]
    source4 = _solution_source("a4_actor_critic")
    assert _outcomes("a4_actor_critic", "q3_train", _module(source4, tmp_path, "sol4")) == [True]
    frozen4 = _module(_mutated(source4, "        optimizer.step()", "        pass"), tmp_path, "frozen4")
    assert _outcomes("a4_actor_critic", "q3_train", frozen4) == [False]


# ------------------------------------------------------------------------------ end to end (slow)
# The end-to-end run of A3-A5 (build, the solution at full marks, a named wrong submission below full marks, the
# student copy with and without otter, the leak check) is tests/test_course.py's one build and grade per
# assignment (its WRONG_SUBMISSIONS); it is not repeated here.


# ============================================================================== A5 (visual servoing, ch05)
# The A5 section: its solution reads the setup cell's constants; its Q3 cell runs the λ sweep (about 2 s of
# CPU), so the mutants of the other questions are imported without it.
A5_HEADER = HEADER + """from navlab.envs.servo import ServoParams, project_corners
_p = ServoParams()
FOCAL_PX = float(_p.camera.focal_px)
CX, CY = (float(c) for c in _p.camera.principal_point)
DEPTH = float(_p.depth)
DT = float(_p.dt)
DESIRED_PX = project_corners(np.zeros((1, 2)), np.zeros((1, 2)), _p)[0]
"""

A5_WRONG = [
    ("q1_ibvs_law", "the sign", "v_cam = -gain * np.linalg.pinv(L) @ e", "v_cam = gain * np.linalg.pinv(L) @ e"),
    ("q1_ibvs_law", "no camera-to-world flip of y", "return np.array([v_cam[0], -v_cam[1]])",
     "return np.array([v_cam[0], v_cam[1]])"),
    ("q1_ibvs_law", "pixels instead of normalised coordinates", "e = (s - s_star).reshape(-1)",
     "e = (s - s_star).reshape(-1) * FOCAL_PX"),
    ("q1_ibvs_law", "the depth left out", "e = (s - s_star).reshape(-1)", "e = (s - s_star).reshape(-1) / DEPTH"),
    ("q1_ibvs_law", "the transpose instead of the pseudo-inverse", "v_cam = -gain * np.linalg.pinv(L) @ e",
     "v_cam = -gain * L.T @ e"),
    ("q2_step_metrics", "settling at the first entry into the band", "return overshoot, float((outside[-1] + 1) * dt)",
     "return overshoot, float(np.argmax(np.abs(e) <= band * abs(e0)) * dt)"),
    ("q2_step_metrics", "overshoot in pixels", "overshoot = 100.0 * max(0.0, float(np.max(-np.sign(e0) * e))) / abs(e0)",
     "overshoot = max(0.0, float(np.max(-np.sign(e0) * e)))"),
    ("q2_step_metrics", "overshoot as the largest |e| after the start",
     "overshoot = 100.0 * max(0.0, float(np.max(-np.sign(e0) * e))) / abs(e0)",
     "overshoot = 100.0 * float(np.max(np.abs(e[1:]))) / abs(e0)"),
    ("q2_step_metrics", "unsettled reported as the run's length", 'return overshoot, float("inf")',
     "return overshoot, float(len(e) * dt)"),
    ("q2_step_metrics", "the band argument ignored", "outside = np.flatnonzero(np.abs(e) > band * abs(e0))",
     "outside = np.flatnonzero(np.abs(e) > 0.05 * abs(e0))"),
    ("q4_critic_loss", "the online actor in the target", "critic_target(next_obs, actor_target(next_obs))",
     "critic_target(next_obs, actor(next_obs))"),
    ("q4_critic_loss", "the online critic in the target", "critic_target(next_obs, actor_target(next_obs))",
     "critic(next_obs, actor_target(next_obs))"),
    ("q4_critic_loss", "the stored action in Q(s', .)", "critic_target(next_obs, actor_target(next_obs))",
     "critic_target(next_obs, actions)"),
    ("q4_critic_loss", "missing (1 - done) mask", "y = rewards + gamma * (1.0 - dones) * next_q",
     "y = rewards + gamma * next_q"),
    ("q4_critic_loss", "wrong gamma (hard-coded 0.99)", "y = rewards + gamma * (1.0 - dones) * next_q",
     "y = rewards + 0.99 * (1.0 - dones) * next_q"),
    ("q4_critic_loss", "target not detached", "with torch.no_grad():  # y is a fixed number for this step", "if True:  #"),
    ("q4_critic_loss", "Huber instead of the square error", "return F.mse_loss(q, y)", "return F.smooth_l1_loss(q, y)"),
    ("q5_actor_loss", "the sign (minimises Q)", "return -critic(obs, actor(obs)).mean()", "return critic(obs, actor(obs)).mean()"),
    ("q5_actor_loss", "the action detached", "return -critic(obs, actor(obs)).mean()",
     "return -critic(obs, actor(obs).detach()).mean()"),
    ("q5_actor_loss", "the sum instead of the mean", "return -critic(obs, actor(obs)).mean()",
     "return -critic(obs, actor(obs)).sum()"),
]
# named wrong choices of Q3 (the solution's frontier, another gain)
A5_WRONG_GAINS = {0.75: "the paper's gain", 1.5: "the fastest settling, overshoot ignored",
                  0.25: "the smallest overshoot (the smallest gain)", 8.0: "the largest gain"}


def _a5_source(with_frontier: bool = False) -> str:
    cells = [mc for mc in course.walk_master(course.master_notebook("a5_servoing"))
             if mc.in_solution and mc.cell.cell_type == "code" and (with_frontier or mc.question != "q3_frontier")]
    return A5_HEADER + "\n\n".join("\n".join(mc.lines) for mc in cells) + "\n"


def test_a5_reference_frontier_has_a_binding_trade_off():
    """The rule's pick is neither end of the grid nor the unconstrained fastest, nor the paper's 0.75."""
    from navlab.course import a5_servoing

    ref = {g: (po, ts) for g, po, ts in a5_servoing._reference_frontier()}
    ok = a5_servoing._acceptable_gains()
    assert len(ok) == 1 and ok[0] not in A5_WRONG_GAINS
    fastest = min(ref, key=lambda g: ref[g][1])
    assert ref[fastest][0] > course.A5_MAX_PO and fastest not in ok  # the overshoot limit binds
    assert ref[0.75][1] > ref[ok[0]][1] and ref[max(ref)][0] > course.A5_MAX_PO


def test_a5_hidden_tests_pass_the_solution_and_reject_named_wrong_answers(tmp_path):
    source = _a5_source()
    ok = _module(source, tmp_path, "a5solution")
    for q in ("q1_ibvs_law", "q2_step_metrics", "q4_critic_loss", "q5_actor_loss"):
        assert all(_outcomes("a5_servoing", q, ok)), (q, _fails_with("a5_servoing", q, ok))
    for i, (q, what, old, new) in enumerate(A5_WRONG):
        ns = _module(_mutated(source, old, new), tmp_path, f"a5wrong{i}")
        assert not all(_outcomes("a5_servoing", q, ns)), f"a5 {q}: the hidden tests accept the wrong answer '{what}'"


def test_a5_frontier_accepts_the_solution_and_rejects_named_wrong_gains(tmp_path):
    full = _a5_source(with_frontier=True)
    ok = _module(full, tmp_path, "a5frontier")
    assert all(_outcomes("a5_servoing", "q3_frontier", ok)), _fails_with("a5_servoing", "q3_frontier", ok)
    for gain, what in A5_WRONG_GAINS.items():
        assert not all(_outcomes("a5_servoing", "q3_frontier", {**ok, "MY_GAIN": gain})), what
    # a frontier that is not the mean over starts and axes
    bad = _module(_mutated(full, "float(m[:, 1].mean())", "float(m[:, 1].max())"), tmp_path, "a5max")
    msgs = _fails_with("a5_servoing", "q3_frontier", bad)
    assert msgs and "settling" in msgs[0]


def test_a5_hidden_tests_reject_the_kits_functions_and_never_print_the_reference(tmp_path):
    import re

    from navlab.agents import ibvs
    from navlab.agents.sb3 import ddpg

    ok = _module(_a5_source(), tmp_path, "a5kit")
    kit_law = _module("from navlab.agents.ibvs import VehicleIBVS\nfrom navlab.envs.servo import ServoParams\n\n"
                      "def ibvs_velocity(corners_px, gain):\n    return VehicleIBVS(ServoParams(), gain)(corners_px)\n",
                      tmp_path, "a5kitlaw")
    assert not all(_outcomes("a5_servoing", "q1_ibvs_law", {**ok, **kit_law}))
    assert not all(_outcomes("a5_servoing", "q1_ibvs_law", {**ok, "ibvs_velocity": ibvs.classic_ibvs}))
    assert not all(_outcomes("a5_servoing", "q4_critic_loss", {**ok, "critic_loss": ddpg.critic_target}))
    sb3 = _module(HEADER + "def train_ddpg(settings, seed):\n    from stable_baselines3 import DDPG\n"
                  "    return DDPG('MlpPolicy', course.a5_env()).learn(10).actor, []\n", tmp_path, "a5sb3")
    msgs = _fails_with("a5_servoing", "q6_train", sb3)
    assert msgs and "stable_baselines3" in msgs[0]
    # a wrong answer is told which known mistake it matches, not the value it should have
    for q, old, new, words in (("q4_critic_loss", "critic_target(next_obs, actor_target(next_obs))",
                                "critic_target(next_obs, actor(next_obs))", "online actor"),
                               ("q1_ibvs_law", "return np.array([v_cam[0], -v_cam[1]])",
                                "return np.array([v_cam[0], v_cam[1]])", "world -y"),
                               ("q5_actor_loss", "return -critic(obs, actor(obs)).mean()",
                                "return critic(obs, actor(obs)).mean()", "the sign")):
        ns = _module(_mutated(_a5_source(), old, new), tmp_path, f"a5msg_{q}")
        msgs = _fails_with("a5_servoing", q, ns)
        assert msgs and words in msgs[0], msgs
        assert not re.search(r"\d\.\d{3,}", msgs[0]), msgs[0]


def test_a5_reference_scores_sit_below_the_target():
    assert course.servo_random_score() < course.A5_TARGET.threshold - 2
    assert course.A5_TARGET.seeds == (0, 1, 2)


@pytest.mark.slow
def test_a5_training_grade_accepts_the_solution_and_rejects_loops_that_do_not_learn(tmp_path):
    source = _a5_source()
    assert _outcomes("a5_servoing", "q6_train", _module(source, tmp_path, "a5sol")) == [True]
    frozen = _module(_mutated(source, "            actor_opt.step()", "            pass"), tmp_path, "a5frozen")
    assert _outcomes("a5_servoing", "q6_train", frozen) == [False]
