"""Pins the behaviour of navlab.agents.sb3.internals (SB3's private API) on the SB3 version in
constraints.txt: if an SB3 upgrade changes ``_setup_learn`` or ``_get_samples``, these fail here
rather than somewhere deep in a chapter."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from navlab.agents.sb3.internals import replay_samples, setup_learn

stable_baselines3 = pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.buffers import ReplayBuffer  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_sb3_is_the_pinned_version():
    pinned = re.search(r"^stable_baselines3==(\S+)", (ROOT / "constraints.txt").read_text(), re.M)
    assert pinned, "constraints.txt pins stable_baselines3"
    assert stable_baselines3.__version__ == pinned.group(1)


class _Starts(BaseCallback):
    def __init__(self):
        super().__init__()
        self.starts = 0

    def _on_training_start(self) -> None:
        self.starts += 1

    def _on_step(self) -> bool:
        return True


def _ppo(seed: int = 0, n_steps: int = 32) -> PPO:
    return PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=n_steps, batch_size=n_steps, n_epochs=1, seed=seed,
               device="cpu", verbose=0)


def test_setup_learn_resets_the_counter_starts_the_callback_and_resets_the_env():
    model = _ppo()
    model.num_timesteps = 500
    cb = _Starts()
    out = setup_learn(model, 64, callback=cb)
    assert out is cb and out.model is model          # a single callback is bound, not wrapped
    assert cb.starts == 1                            # on_training_start already called
    assert model.num_timesteps == 0 and model._total_timesteps == 64
    assert model._last_obs is not None and model._last_obs.shape == (1, 4)
    assert model._last_episode_starts.tolist() == [True]


def test_setup_learn_without_reset_keeps_the_counter_and_adds_it():
    model = _ppo()
    setup_learn(model, 64)
    model.num_timesteps = 100
    last = model._last_obs
    cb = _Starts()
    setup_learn(model, 64, reset_num_timesteps=False, callback=cb)
    assert model.num_timesteps == 100 and model._total_timesteps == 164
    assert cb.num_timesteps == 100                   # the callback is told where training stands
    assert model._last_obs is last                   # no env reset when continuing


def test_setup_learn_with_no_callback_returns_a_started_base_callback():
    model = _ppo()
    cb = setup_learn(model, 32)
    assert isinstance(cb, BaseCallback) and cb.model is model


def test_one_rollout_after_setup_learn_equals_learns_first_rollout():
    """setup_learn + collect_rollouts is what learn() does before its first train(): same buffer."""
    n = 32
    a = _ppo(seed=3, n_steps=n)
    cb = setup_learn(a, n)
    a.collect_rollouts(a.env, cb, a.rollout_buffer, n_rollout_steps=n)
    b = _ppo(seed=3, n_steps=n)
    b.learn(n)  # one rollout, then one train(), which flattens (n, 1, ...) to (n, ...) but keeps the rows
    for name in ("observations", "actions", "rewards", "log_probs", "values", "advantages"):
        x, y = getattr(a.rollout_buffer, name), getattr(b.rollout_buffer, name)
        np.testing.assert_array_equal(x.reshape(n, -1), y.reshape(n, -1), err_msg=name)


def _filled_buffer(n_envs: int = 1, size: int = 20) -> ReplayBuffer:
    buf = ReplayBuffer(size, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), device="cpu", n_envs=n_envs)
    rng = np.random.default_rng(0)
    for t in range(size):
        buf.add(rng.normal(size=(n_envs, 3)), rng.normal(size=(n_envs, 3)), rng.normal(size=(n_envs, 2)),
                rng.normal(size=n_envs), rng.random(n_envs) < 0.2, [{} for _ in range(n_envs)])
    return buf


@pytest.mark.parametrize("n_envs", [1, 2])
def test_replay_samples_equals_sample_for_the_indices_sample_draws(n_envs):
    buf = _filled_buffer(n_envs)
    np.random.seed(7)
    ref = buf.sample(6)
    np.random.seed(7)
    idx = np.random.randint(0, buf.buffer_size, size=6)  # what sample() draws first
    got = replay_samples(buf, idx, None)
    assert type(got) is type(ref) and got._fields == ref._fields
    for f in ref._fields:
        x, y = getattr(got, f), getattr(ref, f)
        assert (x is None and y is None) or torch.equal(x, y), f  # SB3 2.x leaves ``discounts`` None here
    assert got.observations.shape == (6, 3) and got.actions.shape == (6, 2) and got.rewards.shape == (6, 1)


def test_replay_samples_reads_the_given_rows_and_draws_from_the_global_rng():
    buf = _filled_buffer(1)
    idx = np.array([4, 0, 4])
    np.random.seed(1)
    got = replay_samples(buf, idx, None)
    np.testing.assert_array_equal(got.observations.numpy(), buf.observations[idx, 0])
    np.testing.assert_array_equal(got.next_observations.numpy(), buf.next_observations[idx, 0])
    np.testing.assert_array_equal(got.rewards.numpy().ravel(), buf.rewards[idx, 0])
    # the env-index draw consumed the global RNG (one randint of len(idx)), as sample() does
    np.random.seed(1)
    np.random.randint(0, 1, size=len(idx))
    after = np.random.random()
    np.random.seed(1)
    replay_samples(buf, idx, None)
    assert np.random.random() == after


def test_replay_samples_uses_the_models_vec_normalize():
    class _Model:  # only the attribute replay_samples reads
        class _VN:
            @staticmethod
            def normalize_obs(obs):
                return obs * 0 + 1.0

            @staticmethod
            def normalize_reward(r):
                return r * 0 - 1.0

        _vec_normalize_env = _VN()

    buf = _filled_buffer(1)
    got = replay_samples(buf, np.array([1, 2]), _Model())
    assert torch.all(got.observations == 1.0) and torch.all(got.rewards == -1.0)


# ------------------------------------------------------------------------------ what SaferSAC's override reads
def _sac(**kw):
    from stable_baselines3 import SAC

    return SAC("MlpPolicy", "Pendulum-v1", learning_starts=10, batch_size=8, buffer_size=200, seed=0,
               policy_kwargs={"net_arch": [8]}, device="cpu", **kw)


def test_sample_action_has_the_signature_safersac_overrides():
    import inspect

    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from navlab.agents.sb3.internals import SAMPLE_ACTION_PARAMETERS

    assert tuple(inspect.signature(OffPolicyAlgorithm._sample_action).parameters) == SAMPLE_ACTION_PARAMETERS


def test_last_obs_is_the_observation_learn_acts_on_next():
    from navlab.agents.sb3.internals import last_obs

    model = _sac()
    with pytest.raises(RuntimeError, match="learn"):
        last_obs(model)  # before any set-up SB3 has none
    setup_learn(model, 50)
    first = last_obs(model).copy()
    assert first.shape == (1, 3) and np.array_equal(first, model._last_obs)  # the reset's observation
    model.learn(20, reset_num_timesteps=False)
    assert last_obs(model).shape == (1, 3) and not np.allclose(last_obs(model), first)  # it moved with the steps


def test_progress_count_learning_rate_and_vec_normalize_read_what_sb3_uses():
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from navlab.agents.sb3.internals import count_updates, progress_remaining, update_learning_rate, vec_normalize_env

    model = _sac(learning_rate=lambda p: 1e-3 * p)
    assert progress_remaining(model) == 1.0
    model.learn(40)
    assert progress_remaining(model) == pytest.approx(0.0, abs=0.03)  # the end of the learn call
    n = model._n_updates
    assert n > 0 and count_updates(model, 3) == n + 3 == model._n_updates
    model._current_progress_remaining = 0.5
    update_learning_rate(model, model.actor.optimizer)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(5e-4)  # the schedule at progress 0.5
    assert vec_normalize_env(model) is None
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    from stable_baselines3 import SAC

    normed = SAC("MlpPolicy", venv, learning_starts=10, buffer_size=100, policy_kwargs={"net_arch": [8]}, device="cpu")
    assert vec_normalize_env(normed) is venv
