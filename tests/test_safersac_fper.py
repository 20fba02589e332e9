"""FPER: membership rules, per-env staged success buffer, priorities, importance weights, SB3 fields."""

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from navlab.agents.safersac.fper import FPERReplayBuffer, PERReplayBuffer, SumTree

OBS = spaces.Box(-10, 10, (3,), np.float32)
ACT = spaces.Box(-1, 1, (2,), np.float32)


def make(n_envs=1, size=64, **kw):
    return FPERReplayBuffer(size, OBS, ACT, device="cpu", n_envs=n_envs, seed=0, **kw)


def step(buf, tag, infos, done=None):
    n = buf.n_envs
    obs = np.full((n, 3), tag, np.float32)
    done = np.zeros(n) if done is None else np.asarray(done, float)
    buf.add(obs, obs + 0.5, np.zeros((n, 2), np.float32), np.full(n, tag, np.float32), done, infos)


def test_membership_rules():
    buf = make()
    step(buf, 1, [dict(d_min=20.0, d_goal=50.0)])  # main only
    step(buf, 2, [dict(d_min=7.9, d_goal=50.0)])  # obstacle (d_min < 8)
    step(buf, 3, [dict(d_min=8.0, d_goal=50.0)])  # exactly 8: not below the threshold
    step(buf, 4, [dict(d_min=30.0, d_goal=50.0, collision=True)], done=[1])  # collision -> obstacle
    step(buf, 5, [dict(d_min=30.0, d_goal=9.0)])  # precision (d_goal < 10, no collision)
    step(buf, 6, [dict(d_min=3.0, d_goal=9.0, collision=True)], done=[1])  # obstacle but NOT precision
    sizes = buf.buffer_sizes()
    assert sizes == {"main": 6, "obstacle": 3, "success": 0, "precision": 1}
    ob = buf.stores[1]
    assert sorted(ob.a["rewards"][: ob.size].tolist()) == [2, 4, 6]
    assert buf.stores[3].a["rewards"][0] == 5
    assert buf.size() == 6


def test_success_buffer_is_staged_per_env():
    buf = make(n_envs=2)
    # env 0 flies 3 steps and reaches the goal; env 1 flies 2 steps and crashes, then starts again
    step(buf, 1, [dict(), dict()])
    step(buf, 2, [dict(), dict(collision=True)], done=[0, 1])
    assert buf.staged_sizes() == [2, 0]
    step(buf, 3, [dict(is_success=True), dict()], done=[1, 0])
    assert buf.buffer_sizes()["success"] == 3 and buf.staged_sizes() == [0, 1]
    s = buf.stores[2]
    assert s.a["rewards"][:3].tolist() == [1, 2, 3]  # env 0's own episode, in order
    # a time-out is no success: the staged transitions are dropped
    step(buf, 4, [dict(), {"TimeLimit.truncated": True}], done=[0, 1])
    assert buf.buffer_sizes()["success"] == 3 and buf.staged_sizes() == [1, 0]


def test_timeouts_are_not_terminal():
    buf = make()
    step(buf, 1, [{"TimeLimit.truncated": True}], done=[1])
    step(buf, 2, [dict()], done=[1])
    assert buf.stores[0].a["dones"][:2].tolist() == [0.0, 1.0]


def test_sample_has_sb3_fields_and_split():
    buf = make(size=200)
    for t in range(40):
        step(buf, t, [dict(d_min=5.0 if t % 4 == 0 else 20.0, d_goal=5.0 if t % 5 == 0 else 40.0)])
    s = buf.sample(32)
    for f in ReplayBufferSamples._fields:  # SB3 2.9's fields, including discounts
        assert hasattr(s, f)
    assert s.discounts is None and s.observations.shape == (32, 3) and s.weights.shape == (32, 1)
    # success buffer empty -> its share goes to main
    assert np.bincount(s.buffer_ids, minlength=4).tolist() == [32 - 8 - 4, 8, 0, 4]
    # rows come from the buffers they claim to: obstacle rows have d_min-tagged rewards (t % 4 == 0)
    obst = s.rewards[s.buffer_ids == 1].numpy().ravel()
    assert np.all(obst % 4 == 0)


def test_priorities_and_importance_weights():
    buf = make(size=64, alpha=1.0, beta=1.0, fractions=(1, 0, 0, 0))
    for t in range(4):
        step(buf, t, [dict()])
    # make transition 3 nine times as likely as each of the others
    buf.update_priorities(np.zeros(4, int), np.arange(4), np.array([1.0, 1.0, 1.0, 9.0]))
    assert buf.priorities() == pytest.approx([1, 1, 1, 9], rel=1e-5)
    counts = np.zeros(4)
    for _ in range(300):
        s = buf.sample(12)
        counts += np.bincount(s.indices, minlength=4)
    frac = counts / counts.sum()
    assert frac[3] == pytest.approx(0.75, abs=0.03) and frac[0] == pytest.approx(1 / 12, abs=0.02)
    # w = (N P)^-beta / max: P = 1/12 for the light ones, 9/12 for the heavy one
    s = buf.sample(12)
    w = s.weights.numpy().ravel()
    heavy = s.indices == 3
    assert w[~heavy] == pytest.approx(1.0)
    assert w[heavy] == pytest.approx((4 * 9 / 12) ** -1 / (4 / 12) ** -1)
    # new transitions get the current maximum priority
    step(buf, 9, [dict()])
    assert buf.priorities()[-1] == pytest.approx(9.0, rel=1e-5)


def test_uniform_when_priorities_equal_and_per_variant():
    per = PERReplayBuffer(50, OBS, ACT, device="cpu", seed=1)
    for t in range(10):
        step(per, t, [dict(d_min=1.0, d_goal=1.0, is_success=True)], done=[1])
    assert per.buffer_sizes() == {"main": 10, "obstacle": 0, "success": 0, "precision": 0}
    s = per.sample(10)
    assert np.all(s.buffer_ids == 0) and np.allclose(s.weights.numpy(), 1.0)
    assert sorted(s.indices.tolist()) == list(range(10))  # stratified over equal priorities


def test_ring_buffer_wraps_and_capacities():
    buf = make(size=16)
    assert buf.buffer_capacities() == {"main": 16, "obstacle": 4, "success": 2, "precision": 2}
    for t in range(10):
        step(buf, t, [dict(d_min=1.0)])
    assert buf.buffer_sizes()["obstacle"] == 4
    assert sorted(buf.stores[1].a["rewards"].tolist()) == [6, 7, 8, 9]


def test_bad_arguments():
    with pytest.raises(ValueError, match="fractions"):
        make(fractions=(0.5, 0.5, 0.5, 0))
    with pytest.raises(ValueError, match="equal lengths"):
        buf = make()
        step(buf, 0, [dict()])
        buf.update_priorities(np.zeros(2, int), np.zeros(2, int), np.ones(3))


def test_sumtree_find():
    t = SumTree(5)
    t.update(np.arange(5), np.array([1.0, 0.0, 2.0, 3.0, 4.0]))
    assert t.total == 10
    assert t.find(np.array([0.5, 1.0, 2.9, 3.0, 9.99]), 5).tolist() == [0, 2, 2, 3, 4]
