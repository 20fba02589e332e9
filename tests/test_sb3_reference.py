"""navlab.agents.sb3.reference: SB3's numbers on given data, the references of the exercises' checks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from navlab.agents.sb3.reference import PPOBatch, ppo_fixed_batch, sb3_gae
from navlab.exercises.checks import random_rollouts


def _gae_by_hand(r, v, st, lv, ld, g, lam):
    """Schulman et al. (2016), written out: δ_t = r_t + γV_{t+1}(1 − d_t) − V_t, A_t = δ_t + γλ(1 − d_t)A_{t+1}."""
    T = len(r)
    adv = np.zeros(r.shape)
    carried = np.zeros(lv.shape)
    for t in reversed(range(T)):
        not_done = 1.0 - (ld if t == T - 1 else st[t + 1])
        nxt = lv if t == T - 1 else v[t + 1]
        carried = r[t] + g * nxt * not_done - v[t] + g * lam * not_done * carried
        adv[t] = carried
    return adv


@pytest.mark.parametrize("case", random_rollouts(3, ((6, 4, 0.95), (9, 2, 0.0), (5, 3, 1.0))))
def test_sb3_gae_is_gae(case):
    r, v, st, lv, ld, g, lam = case
    adv, ret = sb3_gae(r, v, st, lv, ld, g, lam)
    assert adv.shape == ret.shape == r.shape and adv.dtype == np.float32
    np.testing.assert_allclose(adv, _gae_by_hand(r, v, st, lv, ld, g, lam), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ret, adv + v, rtol=1e-6, atol=1e-6)  # SB3: returns = advantages + values
    assert not np.allclose(adv, _gae_by_hand(r, v, st, lv, np.zeros_like(ld), g, lam)) or not ld.any()


def test_sb3_gae_leaves_its_inputs_alone():
    r, v, st, lv, ld, g, lam = random_rollouts(0, ((4, 2, 0.9),))[0]
    before = [x.copy() for x in (r, v, st, lv, ld)]
    sb3_gae(r, v, st, lv, ld, g, lam)
    for a, b in zip(before, (r, v, st, lv, ld)):
        np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def cartpole_batch() -> PPOBatch:
    return ppo_fixed_batch(gym.make("Pendulum-v1"), {"learning_rate": 3e-4, "gamma": 0.99, "gae_lambda": 0.95,
                                                     "clip_range": 0.2}, seed=1, n_steps=64, perturbation=0.5)


def test_ppo_fixed_batch_logs_the_clipped_surrogate_sb3_computes(cartpole_batch):
    b = cartpole_batch
    assert b.advantages.shape == b.log_prob_old.shape == b.log_prob_new.shape == (64,)
    assert (b.clip_range, b.gamma, b.gae_lambda) == (0.2, 0.99, 0.95)
    ratio = np.exp(b.log_prob_new - b.log_prob_old)
    loss = -np.minimum(ratio * b.advantages, np.clip(ratio, 0.8, 1.2) * b.advantages).mean()
    assert b.sb3_policy_loss == pytest.approx(float(loss), rel=1e-4)
    assert b.sb3_clip_fraction == pytest.approx(float((np.abs(ratio - 1) > 0.2).mean()), abs=1e-6)
    assert 0 < b.sb3_clip_fraction < 1  # the perturbation moved some ratios out of [1 - ε, 1 + ε], not all


def test_ppo_fixed_batch_is_seeded(cartpole_batch):
    again = ppo_fixed_batch(gym.make("Pendulum-v1"), {"learning_rate": 3e-4, "gamma": 0.99, "gae_lambda": 0.95,
                                                      "clip_range": 0.2}, seed=1, n_steps=64, perturbation=0.5)
    np.testing.assert_array_equal(again.log_prob_new, cartpole_batch.log_prob_new)
    assert again.sb3_policy_loss == cartpole_batch.sb3_policy_loss


def test_ppo_fixed_batch_needs_continuous_actions():
    with pytest.raises(ValueError, match="Box"):
        ppo_fixed_batch(gym.make("CartPole-v1"), {}, n_steps=8)
