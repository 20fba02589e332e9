"""The two-rate DDPG subclass, its OU noise and the critic target (ch05)."""

import numpy as np
import pytest
import torch

from navlab.agents.sb3.ddpg import DDPGConfig, TwoRateDDPG, critic_target, lillicrap_ou_noise, make_ddpg
from navlab.envs.servo import ServoEnv

torch.set_num_threads(1)


def _model(**kw):
    cfg = DDPGConfig(buffer_size=2_000, learning_starts=50, **kw)
    return make_ddpg(ServoEnv(), cfg, seed=0)


def test_actor_and_critic_get_their_own_rates_through_training(tmp_path):
    m = _model()
    assert m.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    assert m.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    m.learn(120)  # SB3's train() resets the rates every update: ours must survive it
    assert m.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    assert m.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    m.save(tmp_path / "m.zip")
    m2 = TwoRateDDPG.load(tmp_path / "m.zip", env=ServoEnv(), device="cpu")
    m2.learn(60, reset_num_timesteps=False)
    assert m2.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    assert m2.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)


def test_plain_sb3_ddpg_would_use_one_rate():
    """The reason for the subclass: stock DDPG puts both optimisers on one rate."""
    from stable_baselines3 import DDPG

    m = DDPG("MlpPolicy", ServoEnv(), learning_rate=1e-3, buffer_size=1000, learning_starts=10, device="cpu")
    m.learn(30)
    assert m.actor.optimizer.param_groups[0]["lr"] == m.critic.optimizer.param_groups[0]["lr"]


def test_two_rate_rejects_learning_rate_and_bad_values():
    with pytest.raises(TypeError, match="actor_learning_rate"):
        TwoRateDDPG("MlpPolicy", ServoEnv(), learning_rate=1e-3)
    with pytest.raises(ValueError, match="critic_learning_rate"):
        TwoRateDDPG("MlpPolicy", ServoEnv(), critic_learning_rate=0.0)


def test_networks_are_300_200_and_hyperparameters_lillicrap():
    m = _model()
    lin = [l for l in m.actor.mu if isinstance(l, torch.nn.Linear)]
    assert [l.out_features for l in lin] == [300, 200, 2]
    qlin = [l for l in m.critic.qf0 if isinstance(l, torch.nn.Linear)]
    assert [l.out_features for l in qlin] == [300, 200, 1]
    assert (m.gamma, m.tau, m.batch_size) == (0.99, 0.001, 64)
    assert DDPGConfig().buffer_size == 1_000_000


def test_ou_noise_is_the_lillicrap_process_per_step():
    """x_{k+1} = x_k - θ x_k + σ ε (dt = 1): stationary std σ / sqrt(2θ - θ²) ≈ 0.38, lag-1 correlation 1 - θ."""
    np.random.seed(0)
    noise = lillicrap_ou_noise(2)
    xs = np.array([noise() for _ in range(40_000)])[2000:, 0]
    assert xs.std() == pytest.approx(0.2 / np.sqrt(2 * 0.15 - 0.15 ** 2), rel=0.08)
    assert np.corrcoef(xs[:-1], xs[1:])[0, 1] == pytest.approx(0.85, abs=0.02)
    np.random.seed(0)
    sb3_default = lillicrap_ou_noise(2, dt=1e-2)  # SB3's default dt: 100x slower, almost a constant per episode
    ys = np.array([sb3_default() for _ in range(40_000)])[2000:, 0]
    assert np.corrcoef(ys[:-1], ys[1:])[0, 1] > 0.99
    # one step from zero reproduces the formula
    np.random.seed(1)
    x1 = lillicrap_ou_noise(1)()
    np.random.seed(1)
    assert x1[0] == pytest.approx(0.2 * np.random.normal(), rel=1e-5)


def test_critic_target_matches_what_sb3_trains_on(monkeypatch):
    import stable_baselines3.td3.td3 as td3_module

    m = _model()
    m.learn(80)
    captured = {}
    real_sample = m.replay_buffer.sample

    def sample(batch_size, env=None):
        data = real_sample(batch_size, env)
        captured["data"] = data
        return data

    real_mse = td3_module.F.mse_loss

    def mse(pred, target):
        captured.setdefault("target", target.detach().numpy().ravel().copy())
        return real_mse(pred, target)

    monkeypatch.setattr(m.replay_buffer, "sample", sample)
    monkeypatch.setattr(td3_module.F, "mse_loss", mse)
    # compute ours with the target networks as they are before the update
    data = real_sample(16)
    monkeypatch.setattr(m.replay_buffer, "sample", lambda batch_size, env=None: data)
    ours = critic_target(m, data.rewards.numpy().ravel(), data.next_observations.numpy(), data.dones.numpy().ravel())
    m.train(gradient_steps=1, batch_size=16)
    np.testing.assert_allclose(ours, captured["target"], rtol=1e-5, atol=1e-5)
    # a target with the online (not target) networks is a plausible slip and differs
    with torch.no_grad():
        nxt = data.next_observations
        q_online = torch.cat(m.critic(nxt, m.actor(nxt)), dim=1).numpy().ravel()
    wrong = data.rewards.numpy().ravel() + (1 - data.dones.numpy().ravel()) * m.gamma * q_online
    assert not np.allclose(wrong, captured["target"], atol=1e-5)
