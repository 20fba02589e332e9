import numpy as np
import pytest

from navlab.agents.tabular import epsilon_greedy_probabilities, expected_sarsa_target
from navlab.exercises.ch01 import NOT_ATTEMPTED, check_expected_sarsa_target, check_prediction


def test_expected_sarsa_target_by_hand():
    # Q(s',·) = [1, 3, 3, 0], ε = 0.2: π = [0.05, 0.45, 0.45, 0.05]; E[Q] = 0.05 + 1.35 + 1.35 = 2.75
    np.testing.assert_allclose(epsilon_greedy_probabilities(np.array([1, 3, 3, 0.0]), 0.2), [0.05, 0.45, 0.45, 0.05])
    assert expected_sarsa_target(-1.0, np.array([1, 3, 3, 0.0]), 0.9, 0.2, False) == pytest.approx(-1 + 0.9 * 2.75)
    assert expected_sarsa_target(5.0, np.array([1, 3, 3, 0.0]), 0.9, 0.2, True) == 5.0


def test_check_accepts_right_rejects_wrong_and_reports_template():
    def right(r, q, g, e, t):
        return r if t else r + g * float(epsilon_greedy_probabilities(q, e) @ q)

    def sarsa_like(r, q, g, e, t):  # a common mistake: greedy value instead of the expectation
        return r if t else r + g * q.max()

    assert "correct" in check_expected_sarsa_target(right)
    with pytest.raises(AssertionError, match="expected"):
        check_expected_sarsa_target(sarsa_like)
    assert check_expected_sarsa_target(lambda *a: None) == NOT_ATTEMPTED


def test_check_prediction():
    measured = {0.01: 10.0, 0.2: 12.0}
    assert "right" in check_prediction("shorter", measured)
    with pytest.raises(AssertionError, match="measured"):
        check_prediction("longer", measured)
    with pytest.raises(ValueError):
        check_prediction("faster", measured)
    assert check_prediction(None, measured) == NOT_ATTEMPTED


def test_check_prediction_same_and_the_measured_epsilon_effect():
    assert "right" in check_prediction("same", {0.01: 10.0, 0.2: 10.0})
    with pytest.raises(AssertionError, match="same"):
        check_prediction("shorter", {0.01: 10.0, 0.2: 10.0})
    # measured on a small cliff map: SARSA's greedy path keeps further from the cliff at a larger ε,
    # so at the smallest ε it is shorter; "longer" and "same" are rejected on that measurement
    from navlab.envs import GridWorld
    from navlab.exercises.ch01 import sarsa_path_vs_epsilon

    env = GridWorld.from_text(".....\n.....\n.....\nSCCCG", max_steps=100)
    lengths = sarsa_path_vs_epsilon(env, [0.01, 0.3], seeds=[0, 1], episodes=300)
    assert lengths == sarsa_path_vs_epsilon(env, [0.01, 0.3], seeds=[0, 1], episodes=300)  # seeded: repeatable
    assert lengths[0.01] < lengths[0.3]
    assert "right" in check_prediction("shorter", lengths)
    for wrong in ("longer", "same"):
        with pytest.raises(AssertionError):
            check_prediction(wrong, lengths)


def test_check_prediction_refuses_a_missing_length():
    """A NaN length (the path missed the goal) once made 'longer' look right; now nothing is judged."""
    import math

    import pytest

    from navlab.exercises.ch01 import check_prediction

    with pytest.raises(ValueError, match="missed the goal"):
        check_prediction("longer", {0.01: 12.0, 0.3: math.nan})


# --------------------------------------------------------------------------- exercise 1b: Bellman sweeps
def _q_pi_right(q, model, policy, gamma):
    follow = (policy[model.next_state] * q[model.next_state]).sum(-1)
    return model.reward + gamma * np.where(model.terminal, 0.0, follow)


def _q_star_right(q, model, gamma):
    return model.reward + gamma * np.where(model.terminal, 0.0, q[model.next_state].max(-1))


def test_bellman_check_accepts_the_equations():
    from navlab.exercises.ch01 import check_bellman_backups

    assert "correct" in check_bellman_backups(_q_pi_right, _q_star_right)
    assert check_bellman_backups(lambda *a: None, lambda *a: None) == NOT_ATTEMPTED


@pytest.mark.parametrize("wrong", ["no_terminal_pi", "no_terminal_star", "max_in_q_pi", "policy_at_s", "mean_in_q_star"])
def test_bellman_check_rejects_plausible_mistakes(wrong):
    from navlab.exercises.ch01 import check_bellman_backups

    def q_pi(q, model, policy, gamma):
        if wrong == "no_terminal_pi":  # bootstraps after the goal / an obstacle
            return model.reward + gamma * (policy[model.next_state] * q[model.next_state]).sum(-1)
        if wrong == "max_in_q_pi":  # the optimality equation where the expectation belongs
            return _q_star_right(q, model, gamma)
        if wrong == "policy_at_s":  # π(·|s) instead of π(·|s')
            follow = (policy[:, None, :] * q[model.next_state]).sum(-1)
            return model.reward + gamma * np.where(model.terminal, 0.0, follow)
        return _q_pi_right(q, model, policy, gamma)

    def q_star(q, model, gamma):
        if wrong == "no_terminal_star":
            return model.reward + gamma * q[model.next_state].max(-1)
        if wrong == "mean_in_q_star":  # the uniform policy's expectation, not the max
            return model.reward + gamma * np.where(model.terminal, 0.0, q[model.next_state].mean(-1))
        return _q_star_right(q, model, gamma)

    with pytest.raises(AssertionError, match="expected"):
        check_bellman_backups(q_pi, q_star)


def test_solve_q_fixed_points_and_the_epsilon_effect():
    """q_* gives the shortest (cliff-side) path; the ε-greedy fixed point keeps away from the cliff,
    further with a larger ε; both satisfy their Bellman equation."""
    from navlab.experiments.ch01 import (SETUPS, _bellman_backup, _eps_policy_fast, epsilon_greedy_policy,
                                         solve_q, tabular_model, values_beside_cliff)

    env = SETUPS["cliff_world"].env()
    model = tabular_model(env)
    q_star = solve_q(env, 1.0)
    np.testing.assert_allclose(_bellman_backup(q_star, model, 1.0), q_star, atol=1e-6)
    q_eps = solve_q(env, 1.0, 0.1)
    np.testing.assert_allclose(_bellman_backup(q_eps, model, 1.0, epsilon_greedy_policy(q_eps, 0.1)), q_eps, atol=1e-6)
    np.testing.assert_allclose(_eps_policy_fast(q_eps, 0.1), epsilon_greedy_policy(q_eps, 0.1))
    lens = {e: {k: len(p) - 1 for k, p in values_beside_cliff(env, e).attrs["paths"].items()} for e in (0.0, 0.1, 0.3)}
    assert lens[0.0]["q_learning"] == lens[0.0]["sarsa"] == 10 == lens[0.3]["q_learning"]
    assert 10 < lens[0.1]["sarsa"] < lens[0.3]["sarsa"]


# --------------------------------------------------------------------------- exercise 3: own map, several seeds
CORRIDOR = "...........\n...........\n.#########.\nS.........G\n.#########."


def test_own_map_check_accepts_a_corridor_and_rejects_lucky_or_wrong_maps():
    from navlab.exercises.ch01 import check_own_map

    assert "correct" in check_own_map(CORRIDOR)
    assert check_own_map(None) == NOT_ATTEMPTED
    with pytest.raises(AssertionError, match="mean − std"):  # an open row: no reason to detour
        check_own_map("...........\nS.........G")
    with pytest.raises(AssertionError):  # the cliff world: SARSA keeps only ~1 row away here, < 4 steps
        check_own_map(".........\n.........\n.........\nSCCCCCCCG")
    with pytest.raises(ValueError, match="3 seeds"):  # one seed could be lucky
        check_own_map(CORRIDOR, seeds=[0])
