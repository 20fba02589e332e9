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


@pytest.mark.parametrize("slip", ["sign_vz", "swap_rot", "no_depth"])
def test_interaction_row_check_rejects_plausible_slips(slip):
    def wrong(x, y, z):
        L = _rows(x, y, z).copy()
        if slip == "sign_vz":
            L[:, 2] *= -1
        elif slip == "swap_rot":
            L[:, [3, 4]] = L[:, [4, 3]]
        else:
            L[:, :3] *= z  # forgot the 1/Z
        return L

    with pytest.raises(AssertionError):
        X.check_interaction_row(wrong)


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


def test_critic_target_check_rejects_online_networks_and_missing_done(model):
    def online(model, rewards, next_obs, dones):
        with torch.no_grad():
            s = torch.as_tensor(next_obs)
            q = model.critic(s, model.actor(s))[0].numpy().ravel()
        return rewards + model.gamma * (1 - dones) * q

    def no_done(model, rewards, next_obs, dones):
        return _right(model, rewards, next_obs, np.zeros_like(dones))

    with pytest.raises(AssertionError):
        X.check_critic_target(online, model)
    with pytest.raises(AssertionError):
        X.check_critic_target(no_done, model)
