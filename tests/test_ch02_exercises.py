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


def _reveals(msg, values):
    """The formats in which ``msg`` prints any of ``values`` (the expected answer); empty: none."""
    out = []
    for v in np.ravel(values):
        if abs(v) < 1e-9:
            continue
        out += [f for f in {f"{v:.2f}", f"{v:.3f}", f"{v:.4f}", f"{v:.5f}", f"{v:.6f}", f"{v:g}",
                            repr(round(float(v), 4))} if f in msg]
    return out


@pytest.mark.parametrize("wrong", ["mse", "no_done_mask", "online_target", "max_q_not_taken", "half_mse", "sum"])
def test_dqn_loss_check_names_the_mistake_without_sb3s_loss(data, wrong):
    def loss(q, qn, a, r, d, g):
        y = r + g * (1 - d) * qn.max(axis=1)
        e = q[np.arange(len(a)), a] - y
        if wrong == "mse":
            return float(np.mean(e ** 2))
        if wrong == "half_mse":
            return float(np.mean(0.5 * e ** 2))
        if wrong == "no_done_mask":
            return right_loss(q, qn, a, r, np.zeros_like(d), g)
        if wrong == "online_target":
            return right_loss(q, q, a, r, d, g)
        if wrong == "sum":  # summed, not averaged over the batch
            return len(a) * right_loss(q, qn, a, r, d, g)
        return float(np.mean(np.where(np.abs(q.max(axis=1) - y) < 1, 0.5 * (q.max(axis=1) - y) ** 2,
                                      np.abs(q.max(axis=1) - y) - 0.5)))

    want = right_loss(data.q, data.q_next_target, data.actions, data.rewards, data.dones, data.gamma)
    with pytest.raises(AssertionError) as info:
        X.check_dqn_loss(loss, data)
    msg = str(info.value)
    yours = loss(data.q, data.q_next_target, data.actions, data.rewards, data.dones, data.gamma)
    assert f"{yours:.6f}" in msg  # the student's own number is echoed; SB3's is not
    assert _reveals(msg.replace(f"{yours:.6f}", ""), [want]) == [], msg
    assert "too high" in msg or "too low" in msg
    if wrong != "sum":
        assert "it looks like" in msg, msg  # the check names the mistake


def test_filter_step_check_does_not_print_the_expected_output():
    for wrong in (lambda p, prev, tol: float(np.median(p)),                                 # no clamp
                  lambda p, prev, tol: right_step(np.full(5, np.mean(p)), prev, tol)):     # mean, not median
        with pytest.raises(AssertionError) as info:
            X.check_filter_step(wrong)
        msg = str(info.value)
        k = int(msg.split(":")[0].split()[-1])
        # replay the reference up to reading k, as the check does, to know the output it expected there
        rng, f, want = np.random.default_rng(0), X.UltrasonicFilter(0.3, reference="output"), None
        for j in range(k + 1):
            if j % 40 == 0:
                f.reset()
            pings = 100 + 5 * np.sin(j / 7) + rng.normal(0, 0.3, 5)
            if rng.random() < 0.3:
                pings[rng.integers(5)] = rng.uniform(2, 400)
            want = f.update(pings)
        assert f"{want:.4f}" not in msg and "expected" not in msg, msg


def test_theta_check_names_the_mistake_without_the_angles():
    want = [-36.0, -18.0, 0.0, 18.0, 36.0]
    for wrong, says in ((lambda i, fov, n: fov / n**2 * (i - (n**2 - 1)) / 2, "printed Eq. 11"),
                        (lambda i, fov, n: fov / n * (i - n / 2), "not symmetric"),
                        (lambda i, fov, n: np.radians(fov / n * (i - (n - 1) / 2)), "radians"),
                        (lambda i, fov, n: fov / (n - 1) * (i - (n - 1) / 2), "spacing")):
        with pytest.raises(AssertionError) as info:
            X.check_theta(wrong)
        msg = str(info.value)
        assert says in msg, msg
        assert all(f"{w:g}" not in msg.replace("FOV_h = 90°", "") for w in want if w), msg
        assert "θ_0 is too" in msg
