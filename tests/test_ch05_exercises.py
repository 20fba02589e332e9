"""ch05 exercise checks accept the right answer and reject plausible wrong ones."""

import numpy as np
import pytest
import torch

from navlab.agents.ibvs import interaction_matrix
from navlab.agents.sb3.ddpg import DDPGConfig, make_ddpg
from navlab.envs.servo import ServoEnv
from navlab.exercises import ch05 as X


def _rows(x, y, z):
    return interaction_matrix(np.array([[x, y]]), np.array([z]))


def test_interaction_row_check_accepts_the_right_rows():
    assert "matches" in X.check_interaction_row(_rows)
    assert X.check_interaction_row(lambda x, y, z: None) == X.NOT_ATTEMPTED


def _slipped_rows(slip):
    """A student's rows with one plausible slip: v_z's sign, ω_x/ω_y swapped, or the 1/Z forgotten."""
    def wrong(x, y, z):
        L = _rows(x, y, z).copy()
        if slip == "sign_vz":
            L[:, 2] *= -1
        elif slip == "swap_rot":
            L[:, [3, 4]] = L[:, [4, 3]]
        else:
            L[:, :3] *= z  # forgot the 1/Z
        return L
    return wrong


@pytest.mark.parametrize("slip", ["sign_vz", "swap_rot", "no_depth"])
def test_interaction_row_check_rejects_plausible_slips(slip):
    with pytest.raises(AssertionError):
        X.check_interaction_row(_slipped_rows(slip))


@pytest.fixture(scope="module")
def model():
    torch.set_num_threads(1)
    m = make_ddpg(ServoEnv(), DDPGConfig(buffer_size=1000, learning_starts=20), seed=0)
    m.learn(60)
    return m


def _right(model, rewards, next_obs, dones):
    with torch.no_grad():
        s = torch.as_tensor(next_obs)
        q = model.critic_target(s, model.actor_target(s))[0].numpy().ravel()
    return rewards + model.gamma * (1 - dones) * q


def test_critic_target_check_accepts_the_right_answer(model):
    assert "matches" in X.check_critic_target(_right, model)
    assert X.check_critic_target(lambda *a: None, model) == X.NOT_ATTEMPTED


def _online(model, rewards, next_obs, dones):
    """A plausible wrong critic target: the online networks instead of the target networks."""
    with torch.no_grad():
        s = torch.as_tensor(next_obs)
        q = model.critic(s, model.actor(s))[0].numpy().ravel()
    return rewards + model.gamma * (1 - dones) * q


def _no_done(model, rewards, next_obs, dones):
    """A plausible wrong critic target: bootstraps through terminal transitions."""
    return _right(model, rewards, next_obs, np.zeros_like(dones))


def test_critic_target_check_rejects_online_networks_and_missing_done(model):
    with pytest.raises(AssertionError):
        X.check_critic_target(_online, model)
    with pytest.raises(AssertionError):
        X.check_critic_target(_no_done, model)


def _reveals(msg, values, inputs=()):
    """The formats in which ``msg`` prints any of ``values`` (the expected answer); empty: none. Values equal
    to ± an input (the point's x, y given to the student anyway) are not counted."""
    out = []
    for v in np.ravel(values):
        if abs(v) < 1e-9 or abs(abs(v) - 1) < 1e-9:  # 0 and ±1 are everywhere (indices, "1/Z"); they say nothing
            continue
        if any(abs(abs(v) - abs(x)) < 1e-6 for x in inputs):
            continue
        out += [f for f in {f"{v:.2f}", f"{v:.3f}", f"{v:.4f}", repr(round(float(v), 4))} if f in msg]
    return out


@pytest.mark.parametrize("slip", ["sign_vz", "swap_rot", "no_depth"])
def test_interaction_row_check_does_not_print_the_rows(slip):
    with pytest.raises(AssertionError) as info:
        X.check_interaction_row(_slipped_rows(slip))
    msg = str(info.value)
    rng = np.random.default_rng(0)  # case 0 of the check: the point it failed on
    P = np.array([rng.uniform(-1, 1), rng.uniform(-0.8, 0.8), rng.uniform(0.5, 3.0)])
    assert msg.startswith("case 0:")
    assert _reveals(msg, X.projection_fd_rows(P), inputs=(P[0] / P[2], P[1] / P[2], P[2])) == [], msg
    if slip == "sign_vz":
        assert "L_x[v_z] wrong sign" in msg and "L_y[v_z] wrong sign" in msg


def test_critic_target_check_names_what_is_wrong_without_the_targets(model):
    def reward_only(model, rewards, next_obs, dones):  # no bootstrap at all
        return np.asarray(rewards, float)

    batch = X.fixed_batch(model)
    want = _right(model, batch["rewards"], batch["next_obs"], batch["dones"])
    assert batch["dones"].any() and not batch["dones"].all()
    for wrong, says in ((_online, "non-terminal"), (_no_done, "terminal transitions"), (reward_only, "non-terminal")):
        with pytest.raises(AssertionError) as info:
            X.check_critic_target(wrong, model)
        msg = str(info.value)
        assert says in msg
        assert _reveals(msg, want) == [], msg
    with pytest.raises(AssertionError) as info:
        X.check_critic_target(_no_done, model)
    assert "non-terminal" not in str(info.value)  # only the terminal rows are off
