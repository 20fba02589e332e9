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
