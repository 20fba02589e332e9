"""Each chapter-02 check accepts the right answer and rejects plausible wrong ones."""

import numpy as np
import pytest

from navlab.exercises import ch02 as X


@pytest.fixture(scope="module")
def data():
    return X.loss_exercise_batch(seed=0, timesteps=300)


def right_loss(q, qn, a, r, d, g):
    y = r + g * (1 - d) * qn.max(axis=1)
    e = q[np.arange(len(a)), a] - y
    return float(np.mean(np.where(np.abs(e) < 1, 0.5 * e**2, np.abs(e) - 0.5)))


def test_dqn_loss_check_accepts_the_huber_td_loss(data):
    assert data.dones.sum() >= 1
    assert "matches" in X.check_dqn_loss(right_loss, data)


@pytest.mark.parametrize("wrong", ["mse", "no_done_mask", "online_target", "max_q_not_taken"])
def test_dqn_loss_check_rejects_wrong_losses(data, wrong):
    def loss(q, qn, a, r, d, g):
        if wrong == "mse":
            y = r + g * (1 - d) * qn.max(axis=1)
            return float(np.mean((q[np.arange(len(a)), a] - y) ** 2))
        if wrong == "no_done_mask":
            return right_loss(q, qn, a, r, np.zeros_like(d), g)
        if wrong == "online_target":
            return right_loss(q, q, a, r, d, g)
        y = r + g * (1 - d) * qn.max(axis=1)
        e = q.max(axis=1) - y
        return float(np.mean(np.where(np.abs(e) < 1, 0.5 * e**2, np.abs(e) - 0.5)))

    with pytest.raises(AssertionError):
        X.check_dqn_loss(loss, data)


def test_dqn_loss_not_attempted(data):
    assert X.check_dqn_loss(lambda *a: None, data) == X.NOT_ATTEMPTED


def right_step(pings, previous, tol):
    m = float(np.median(np.sort(pings)))
    if previous is not None and abs(m - previous) > tol:
        return previous + np.sign(m - previous) * tol
    return m


def test_filter_step_check():
    assert "correct" in X.check_filter_step(right_step)
    with pytest.raises(AssertionError):
        X.check_filter_step(lambda p, prev, tol: right_step(np.full(5, np.mean(p)), prev, tol))  # mean, not median
    with pytest.raises(AssertionError):
        X.check_filter_step(lambda p, prev, tol: float(np.median(p)))  # no clamp
    assert X.check_filter_step(lambda *a: None) == X.NOT_ATTEMPTED


def test_theta_check_rejects_the_printed_equation():
    assert "right" in X.check_theta(lambda i, fov, n: fov / n * (i - (n - 1) / 2))
    with pytest.raises(AssertionError):
        X.check_theta(lambda i, fov, n: fov / n**2 * (i - (n**2 - 1)) / 2)  # Eq. 11 as printed
