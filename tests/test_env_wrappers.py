"""navlab.envs.wrappers.ShapedReward: adds weight * term to the USV env's reward and nothing else."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from navlab.envs.usv import RewardConfig, USVEnv, USVParams, reward_terms
from navlab.envs.wrappers import ShapedReward

ACTIONS = np.random.default_rng(4).uniform(-1, 1, size=(25, 3)).astype(np.float32)


def _env(**kw) -> USVEnv:
    return USVEnv(USVParams(scenario="CA1", reward=RewardConfig(gamma_oa=1.0, gamma_tc=0.05)), **kw)


def _rollout(env, seed=3):
    obs, _ = env.reset(seed=seed, options={"with_obstacles": True})
    out = [(obs, 0.0, False, False, {})]
    for a in ACTIONS:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def nearest_margin(chi_t, d, config):
    """A term that changes with the state at every step: cos(chi_T) - nearest distance / 100 m."""
    d = np.asarray(d, float)
    nearest = d.min(axis=-1, initial=100.0)
    return np.cos(np.asarray(chi_t, float)) - nearest / 100.0


def test_reward_is_the_envs_plus_weight_times_term_on_the_post_step_state():
    seen = []

    def term(chi_t, d, config):
        seen.append((chi_t, np.array(d), config))
        return nearest_margin(chi_t, d, config)

    plain, shaped = _rollout(_env()), _rollout(ShapedReward(_env(), term, 2.5))
    assert len(plain) == len(shaped) > 2
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(plain[1:], shaped[1:]):
        np.testing.assert_array_equal(o1, o2)  # observations, termination and outcome unchanged
        assert (te1, tr1, i1["outcome"]) == (te2, tr2, i2["outcome"])
        assert i2["base_reward"] == pytest.approx(r1)
        assert r2 == pytest.approx(r1 + i2["extra_reward"])
    extras = [s[4]["extra_reward"] for s in shaped[1:]]
    assert np.std(extras) > 0.01 and all(e != 0 for e in extras)  # the term was really added, and varies
    # the term saw what the env's own reward saw: chi_T (a float) and the (n,) obstacle distances
    assert len(seen) == len(extras)
    for (chi, d, config), extra in zip(seen, extras):
        assert isinstance(chi, float) and d.ndim == 1 and isinstance(config, RewardConfig)
        assert extra == pytest.approx(2.5 * float(nearest_margin(chi, d, config)))


def test_term_is_evaluated_where_the_env_evaluates_its_own_reward():
    """A term that *is* the env's R_TC + R_OA (Eqs. 10-11), at weight 1, doubles those parts of the reward."""
    def kit_terms(chi_t, d, config):
        t = reward_terms(chi_t, d, config)
        return t.target_course + t.obstacle_avoidance

    # the env scales R_TC by min(1, U / tc_full_speed) (χ_T at rest); a term sees only (χ_T, d, config), so
    # the identity is tested with that scaling off (tc_full_speed=0: Eq. 10 as printed at every speed)
    env = USVEnv(USVParams(scenario="CA1", reward=RewardConfig(gamma_oa=1.0, gamma_tc=0.05, tc_full_speed=0.0)))
    for (_, r, _, _, info) in _rollout(ShapedReward(env, kit_terms, 1.0))[1:]:
        t = info["reward_terms"]
        assert info["extra_reward"] == pytest.approx(t.target_course + t.obstacle_avoidance)
        assert r == pytest.approx(t.total + t.target_course + t.obstacle_avoidance)


def test_weight_zero_leaves_the_reward_and_the_wrapper_is_a_gymnasium_wrapper():
    env = ShapedReward(_env(), nearest_margin, 0.0)
    assert isinstance(env, gym.Wrapper) and isinstance(env.unwrapped, USVEnv)
    assert env.observation_space == env.unwrapped.observation_space
    assert env.action_space == env.unwrapped.action_space
    for (_, r, _, _, info) in _rollout(env)[1:]:
        assert info["extra_reward"] == 0.0 and r == info["base_reward"]
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env notes that it was given a wrapped env
        check_env(ShapedReward(_env(), nearest_margin, 1.0), skip_render_check=True)


@pytest.mark.parametrize("weight,error,match", [(-0.1, ValueError, ">= 0"), (float("nan"), ValueError, "finite"),
                                                (float("inf"), ValueError, "finite"), ("1", TypeError, "real number"),
                                                (True, TypeError, "real number")])
def test_bad_weight_is_refused(weight, error, match):
    with pytest.raises(error, match=match):
        ShapedReward(_env(), nearest_margin, weight)


def test_bad_term_and_wrong_env_are_refused():
    with pytest.raises(TypeError, match="term must be a function"):
        ShapedReward(_env(), 3.0, 1.0)
    with pytest.raises(TypeError, match="lacks chi_t, obstacle_distances"):
        ShapedReward(gym.make("CartPole-v1"), nearest_margin, 1.0)


@pytest.mark.parametrize("term,match", [(lambda c, d, cfg: float("nan"), "non-finite"),
                                        (lambda c, d, cfg: np.ones(2), "one number"),
                                        (lambda c, d, cfg: None, "must return a number")])
def test_term_returning_garbage_is_an_error_naming_it(term, match):
    env = ShapedReward(_env(), term, 1.0)
    env.reset(seed=0)
    with pytest.raises((ValueError, TypeError), match=match):
        env.step(ACTIONS[0])
