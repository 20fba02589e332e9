"""Assignment A6 (SAC with the AASP on chapter 06's navigation task): its world, its hidden tests and its grade.

Each hidden test accepts the worked solution and rejects named wrong answers (one-line edits of the solution, and
the kit's own functions given as the answer) with a message that names the mistake, never the reference value;
the training grade is the kit's noise rule over seeds 0, 1, 2 (slow). End to end (build, ``otter run`` on the
solution and on a named wrong submission, the student copy, the leak check) A6 goes through tests/test_course.py
with the other assignments.
"""

from __future__ import annotations

import importlib.util
import math
import re

import numpy as np
import pytest

from navlab import course
from navlab.course.leaks import hidden_test_failures, hidden_test_outcomes

pytestmark = pytest.mark.filterwarnings("ignore:Traits should be given as instances:DeprecationWarning")

NAME = "a6_safersac"
HEADER = """import math
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from navlab import course
"""

# named wrong answers: (question, what it is, original text, wrong text, how many times the text occurs)
A6_WRONG = [
    ("q1_critic_loss", "max instead of min over the twin targets", "soft_value = torch.min(q1_next, q2_next)",
     "soft_value = torch.max(q1_next, q2_next)", 1),
    ("q1_critic_loss", "one target critic only", "soft_value = torch.min(q1_next, q2_next) - alpha",
     "soft_value = q1_next - alpha", 1),
    ("q1_critic_loss", "no entropy term", "soft_value = torch.min(q1_next, q2_next) - alpha * next_log_probs",
     "soft_value = torch.min(q1_next, q2_next)", 1),
    ("q1_critic_loss", "the entropy term with the wrong sign", "torch.min(q1_next, q2_next) - alpha * next_log_probs",
     "torch.min(q1_next, q2_next) + alpha * next_log_probs", 1),
    ("q1_critic_loss", "the stored action a instead of a'", "(next_obs, next_actions).squeeze(1)",
     "(next_obs, actions).squeeze(1)", 2),
    ("q1_critic_loss", "the online critics in the target", "critic_targets[", "critics[", 2),
    ("q1_critic_loss", "no (1 - d) mask", "y = rewards + gamma * (1.0 - dones) * soft_value",
     "y = rewards + gamma * soft_value", 1),
    ("q1_critic_loss", "hard-coded gamma 0.99", "y = rewards + gamma * (1.0 - dones) * soft_value",
     "y = rewards + 0.99 * (1.0 - dones) * soft_value", 1),
    ("q1_critic_loss", "target not detached", "with torch.no_grad():  # y is a fixed number for this step", "if True:  #", 1),
    ("q1_critic_loss", "one critic's loss only",
     "return F.mse_loss(critics[0](obs, actions).squeeze(1), y) + F.mse_loss(critics[1](obs, actions).squeeze(1), y)",
     "return F.mse_loss(critics[0](obs, actions).squeeze(1), y)", 1),
    ("q1_critic_loss", "Q (B, 1) against y (B,) broadcast", "(obs, actions).squeeze(1), y)", "(obs, actions), y)", 2),
    ("q2_actor", "no tanh correction", "log_prob = normal.log_prob(x) - torch.log(1.0 - action.pow(2) + 1e-6)",
     "log_prob = normal.log_prob(x)", 1),
    ("q2_actor", "the tanh correction with the wrong sign", "log_prob = normal.log_prob(x) - torch.log(",
     "log_prob = normal.log_prob(x) + torch.log(", 1),
    ("q2_actor", "sampling without rsample", "x = normal.rsample()", "x = normal.sample()", 1),
    ("q2_actor", "the sampled action detached", "action = torch.tanh(x)", "action = torch.tanh(x).detach()", 1),
    ("q2_actor", "the mean instead of a sample", "x = normal.rsample()", "x = mean + 0.0 * normal.rsample()", 1),
    ("q2_actor", "σ = log_std instead of exp(log_std)", "normal = torch.distributions.Normal(mean, log_std.exp())",
     "normal = torch.distributions.Normal(mean, log_std.abs())", 1),
    ("q2_actor", "max of the Qs in the actor loss", "q = torch.min(critics[0](obs, actions)",
     "q = torch.max(critics[0](obs, actions)", 1),
    ("q2_actor", "the actor loss's sign", "return (alpha * log_probs - q).mean()", "return (q - alpha * log_probs).mean()", 1),
    ("q2_actor", "the action detached in the actor loss", "critics[0](obs, actions), critics[1](obs, actions)",
     "critics[0](obs, actions.detach()), critics[1](obs, actions.detach())", 1),
    ("q2_actor", "no entropy term in the actor loss", "return (alpha * log_probs - q).mean()", "return (-q).mean()", 1),
    ("q3_aasp", "the tie d_min = θ_obs on the wrong side", "if d_min < theta_obs:", "if d_min <= theta_obs:", 1),
    ("q3_aasp", "left and right swapped", "if rho_left < rho_right:", "if rho_left > rho_right:", 1),
    ("q3_aasp", "the density tie on the wrong branch", "if rho_left < rho_right:", "if rho_left <= rho_right:", 1),
    ("q3_aasp", "v_max not halved", "v_max = 0.5 * v_hi  #", "v_max = v_hi  #", 1),
    ("q3_aasp", "the displacement bound applied", "v_max = 0.5 * v_hi  #",
     "v_max = min(0.5 * v_hi, max(v_lo, (d_min - 1.0) / dt))  #", 1),
    ("q3_aasp", "the speed clipped instead of ray-mapped",
     "v = (v_lo + v_max) / 2 + (v_max - v_lo) / (v_hi - v_lo) * (v_cmd - (v_lo + v_hi) / 2)",
     "v = min(max(v_cmd, v_lo), v_max)", 1),
    ("q3_aasp", "the yaw rate clipped instead of ray-mapped",
     "w = (w_min + w_max) / 2 + (w_max - w_min) / (2.0 * omega_base) * w_cmd", "w = min(max(w_cmd, w_min), w_max)", 1),
    ("q3_aasp", "the yaw map without the adapted centre",
     "w = (w_min + w_max) / 2 + (w_max - w_min) / (2.0 * omega_base) * w_cmd",
     "w = (w_max - w_min) / (2.0 * omega_base) * w_cmd", 1),
    ("q3_aasp", "the default base box hard-coded", "v_lo, v_hi = v_base", "v_lo, v_hi = 0.5, 5.0", 1),
]


def _source() -> str:
    """The worked solution's code cells of A6's master (the functions the questions ask for)."""
    cells = [mc for mc in course.walk_master(course.master_notebook(NAME)) if mc.in_solution and mc.cell.cell_type == "code"]
    return HEADER + "\n\n".join("\n".join(mc.lines) for mc in cells) + "\n"


def _module(source: str, path, tag: str) -> dict:
    """Import ``source`` from a file (the hidden tests read an answer's source with ``inspect``)."""
    file = path / f"answer_{tag}.py"
    file.write_text(source)
    spec = importlib.util.spec_from_file_location(f"answer_{tag}", file)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return vars(mod)


def _mutated(source: str, old: str, new: str, count: int = 1) -> str:
    assert source.count(old) == count, f"the solution no longer holds {old!r} {count} time(s)"
    return source.replace(old, new)


def _outcomes(question: str, namespace) -> list[bool]:
    return hidden_test_outcomes(course.master_notebook(NAME), question, namespace)


def _fails_with(question: str, namespace) -> list[str]:
    return hidden_test_failures(course.master_notebook(NAME), question, namespace)


# ------------------------------------------------------------------------------ the world
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the command is physical, by design
def test_a6_env_passes_check_env_and_keeps_the_papers_command():
    from gymnasium.utils.env_checker import check_env

    env = course.a6_env()
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (14,) and env.action_space.shape == (2,)
    assert np.allclose(env.action_space.low, [0.5, -math.pi / 3]) and np.allclose(env.action_space.high, [5.0, math.pi / 3])
    obs, _ = env.reset(seed=3)
    # a command is flown as (v_xy, v_z = 0, ω): the altitude holds, the speed is the commanded one after the lag
    for _ in range(4):
        obs, r, terminated, truncated, info = env.step(np.array([2.0, 0.0], np.float32))
    assert abs(info["command"][1]) < 1e-9 and abs(info["command"][0] - 2.0) < 1e-6
    with pytest.raises(ValueError, match="envelope"):
        env.step(np.array([6.0, 0.0], np.float32))


def test_a6_evaluation_episodes_are_fixed_by_their_seeds():
    env = course.a6_env()
    a, _ = env.reset(seed=course.A6_EVAL_SEEDS[0])
    goal = env.inner.goal.copy()
    env.reset(seed=course.A6_EVAL_SEEDS[1])
    b, _ = env.reset(seed=course.A6_EVAL_SEEDS[0])
    assert np.array_equal(a, b) and np.array_equal(goal, env.inner.goal)
    assert course.a6_random_score() == course.a6_random_score()


def test_a6_lidar_zones_and_the_kits_command_follow_chapter_06():
    from navlab.agents.safersac.aasp import zone_statistics
    from navlab.envs.aero.ch06 import lidar_paper_angles

    rng = np.random.default_rng(1)
    obs = rng.uniform(0, 1, (5, 14)).astype(np.float32)
    d_min, rl, rr = course.a6_lidar_zones(obs)
    want = zone_statistics(obs[:, 6:] * 20.0, lidar_paper_angles(8), threshold=course.A6_THETA_OBS)
    assert all(np.allclose(x, y) for x, y in zip((d_min, rl, rr), want))
    assert np.allclose(d_min, obs[:, 6:].min(axis=1) * 20.0)
    free = np.concatenate([np.zeros(6), np.ones(8)])
    assert np.allclose(course.a6_reference_command([0.0, 0.0], free), [2.75, 0.0])  # the base box's centre
    near_right = free.copy()
    near_right[-1] = 0.1  # 2 m on the right: slow down, widen the turn to the left (ω < 0)
    assert np.allclose(course.a6_reference_command([1.0, -1.0], near_right), [2.5, -math.pi / 3])


def test_a6_target_sits_between_random_and_the_solution():
    assert course.A6_TARGET.seeds == (0, 1, 2)
    assert course.a6_random_score() < course.A6_TARGET.threshold - 100
    assert course.SACSettings() == course.A6_SETTINGS and course.A6_SETTINGS.total_steps <= 1_500


# ------------------------------------------------------------------------------ the hidden tests
@pytest.mark.filterwarnings("ignore:Using a target size")  # the broadcasting mutant warns, as it should
def test_a6_hidden_tests_pass_the_solution_and_reject_named_wrong_answers(tmp_path):
    source = _source()
    ok = _module(source, tmp_path, "a6solution")
    for q in ("q1_critic_loss", "q2_actor", "q3_aasp"):
        assert all(_outcomes(q, ok)), (q, _fails_with(q, ok))
    for i, (q, what, old, new, count) in enumerate(A6_WRONG):
        ns = _module(_mutated(source, old, new, count), tmp_path, f"a6wrong{i}")
        assert not all(_outcomes(q, ns)), f"a6 {q}: the hidden tests accept the wrong answer '{what}'"


def test_a6_solution_command_is_the_kits_aasp_map(tmp_path):
    ns = _module(_source(), tmp_path, "a6map")
    rng = np.random.default_rng(2)
    for _ in range(40):
        obs = np.concatenate([rng.uniform(-1, 1, 6), rng.uniform(0, 1, 8) ** 2])
        u = rng.uniform(-1, 1, 2)
        d_min, rl, rr = course.a6_lidar_zones(obs)
        got = ns["aasp_command"](u, d_min, rl, rr, course.A6_THETA_OBS, course.A6_DT, course.A6_V_BASE,
                                 course.A6_OMEGA_BASE)
        assert np.allclose(got, course.a6_reference_command(u, obs))


@pytest.mark.parametrize("question,old,new,count,words", [
    ("q1_critic_loss", "critic_targets[", "critics[", 2, "online critics"),
    ("q1_critic_loss", "soft_value = torch.min(q1_next, q2_next)", "soft_value = torch.max(q1_next, q2_next)", 1, "the max"),
    ("q1_critic_loss", "(next_obs, next_actions).squeeze(1)", "(next_obs, actions).squeeze(1)", 2, "stored action"),
    ("q1_critic_loss", "with torch.no_grad():  # y is a fixed number for this step", "if True:  #", 1, "without gradient"),
    ("q1_critic_loss", "torch.min(q1_next, q2_next) - alpha * next_log_probs",
     "torch.min(q1_next, q2_next) + alpha * next_log_probs", 1, "entropy term's sign"),
    ("q2_actor", "log_prob = normal.log_prob(x) - torch.log(1.0 - action.pow(2) + 1e-6)", "log_prob = normal.log_prob(x)", 1,
     "no tanh correction"),
    ("q2_actor", "x = normal.rsample()", "x = normal.sample()", 1, "rsample"),
    ("q2_actor", "return (alpha * log_probs - q).mean()", "return (q - alpha * log_probs).mean()", 1, "the sign"),
    ("q2_actor", "q = torch.min(critics[0](obs, actions)", "q = torch.max(critics[0](obs, actions)", 1, "the max"),
    ("q2_actor", "critics[0](obs, actions), critics[1](obs, actions)",
     "critics[0](obs, actions.detach()), critics[1](obs, actions.detach())", 1, "detached"),
    ("q3_aasp", "if d_min < theta_obs:", "if d_min <= theta_obs:", 1, "the tie d_min = θ_obs"),
    ("q3_aasp", "if rho_left < rho_right:", "if rho_left > rho_right:", 1, "left and right swapped"),
    ("q3_aasp", "v_max = 0.5 * v_hi  #", "v_max = v_hi  #", 1, "not halved"),
    ("q3_aasp", "v = (v_lo + v_max) / 2 + (v_max - v_lo) / (v_hi - v_lo) * (v_cmd - (v_lo + v_hi) / 2)",
     "v = min(max(v_cmd, v_lo), v_max)", 1, "clipping the speed"),
])
def test_a6_hidden_messages_name_the_mistake_never_the_reference(question, old, new, count, words, tmp_path):
    ns = _module(_mutated(_source(), old, new, count), tmp_path, f"a6msg_{question}")
    msgs = _fails_with(question, ns)
    assert msgs and any(words in m for m in msgs), msgs
    for m in msgs:
        assert not re.search(r"\d\.\d{3,}", m), m  # no loss value, no bound, no command printed


def test_a6_hidden_tests_reject_the_kits_functions(tmp_path):
    from navlab.agents.safersac import aasp
    from navlab.exercises import ch06

    ok = _module(_source(), tmp_path, "a6kit")
    assert not all(_outcomes("q3_aasp", {**ok, "aasp_command": aasp.map_action}))
    wrapped = _module("import numpy as np\nfrom navlab.agents.safersac.aasp import adaptive_bounds, ray_map\n\n"
                      "def aasp_command(u, d_min, rho_left, rho_right, theta_obs, dt, v_base=(0.5, 5.0), omega_base=0.5):\n"
                      "    v_max, w_min, w_max = adaptive_bounds(d_min, rho_left, rho_right, theta_obs=theta_obs, dt=dt,\n"
                      "                                          v_base=v_base, omega_base=omega_base)\n"
                      "    v = v_base[0] + 0.5 * (u[0] + 1) * (v_base[1] - v_base[0])\n"
                      "    return np.array([ray_map(v, *v_base, v_base[0], v_max),\n"
                      "                     ray_map(omega_base * u[1], -omega_base, omega_base, w_min, w_max)])\n",
                      tmp_path, "a6kitwrap")
    msgs = _fails_with("q3_aasp", {**ok, **wrapped})
    assert msgs and "adaptive_bounds" in msgs[0]
    assert not all(_outcomes("q1_critic_loss", {**ok, "critic_loss": ch06.reference_target}))
    sb3 = _module(HEADER + "def train_sac(settings, seed):\n    from stable_baselines3 import SAC\n"
                  "    return SAC('MlpPolicy', course.a6_env()).learn(10).actor, []\n", tmp_path, "a6sb3")
    msgs = _fails_with("q4_train", sb3)
    assert msgs and "stable_baselines3" in msgs[0]
    # a loop that flies the kit's AASP instead of the student's: refused before any training
    source = _source()
    old = ("command = aasp_command(u, d_min, rho_left, rho_right, course.A6_THETA_OBS, course.A6_DT,\n"
           "                               course.A6_V_BASE, course.A6_OMEGA_BASE)")
    kit_loop = _module(_mutated(source, old, "command = course.a6_reference_command(u, obs)"), tmp_path, "a6kitloop")
    msgs = _fails_with("q4_train", kit_loop)
    assert msgs and "a6_reference_command" in msgs[0]


# ------------------------------------------------------------------------------ training graded (slow)
@pytest.mark.slow
def test_a6_training_grade_accepts_the_solution_and_rejects_a_loop_that_does_not_learn(tmp_path, monkeypatch):
    source = _source()
    ns = _module(source, tmp_path, "a6sol")
    # the hidden test trains the loop on seeds 0-2 through course.grade_sac_training: its scores are read from that
    # one call (a spy), instead of training the solution a second time for them
    graded, real = [], course.grade_sac_training
    monkeypatch.setattr(course, "grade_sac_training", lambda fn, *a, **k: graded.append((fn, real(fn, *a, **k))) or graded[-1][1])
    assert _outcomes("q4_train", ns) == [True]
    [(fn, (scores, decision))] = graded
    assert fn is ns["train_sac"] and decision.holds == "yes", (scores, decision.evidence)
    assert min(scores) > course.A6_TARGET.threshold + 50  # the threshold is far below every seed of the solution
    frozen = _module(_mutated(source, "            actor_opt.step()", "            pass"), tmp_path, "a6frozen")
    assert _outcomes("q4_train", frozen) == [False]
