"""Chapter 06 env: Gymnasium contract, reward Eqs. 1-2, frames, the perception wrapper and the set extractor."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium.utils.env_checker import check_env

from navlab.agents.safersac.extractor import ObstacleSetExtractor
from navlab.agents.safersac.observation import ObsLayout, SaferSACObservation
from navlab.envs.aero.ch06 import LEVELS, Ch06Params, SaferSACNavEnv, make_world, reward_terms
from navlab.envs.aero.world import World

th.set_num_threads(1)


def small(**kw):
    return SaferSACNavEnv(Ch06Params(level=kw.pop("level", "map2"), scale=0.4, **kw))


def test_check_env_and_registration():
    import navlab.envs  # noqa: F401

    env = gym.make("navlab/SaferSACNav-v0", level="map1", scale=0.3)
    check_env(env.unwrapped)


def test_level_counts_and_density():
    for level, (n_s, n_d, _) in LEVELS.items():
        w = make_world(Ch06Params(level=level))
        assert len(w) == n_s + n_d and int((np.hypot(*w.velocities.T) > 0).sum()) == n_d
        q = make_world(Ch06Params(level=level, scale=0.4))
        assert len(q) == round(n_s * 0.16) + round(n_d * 0.16)  # same density on a 0.4-scaled square
    w = make_world(Ch06Params(level="map3"))
    assert np.all(np.hypot(w.cylinders[:, 0], w.cylinders[:, 1]) > 10)  # start kept clear


def test_reward_terms_follow_eq2():
    t = reward_terms(d_prev=100, d_now=98, d_total=140, d_obs=3.4, dist_line=4, z=5, z_goal=5, z_max=15, v_z=1,
                     vz_max=2, omega=math.pi / 12, omega_max=math.pi / 6, psi_deg=45)
    assert t["R_goal"] == pytest.approx(2 / 140)
    assert t["R_col"] == pytest.approx(1 - (3.4 - 0.4) / 5)
    assert t["R_pose"] == pytest.approx(0.4 + 0 + (5 / 15) ** 2)
    assert t["R_vel"] == pytest.approx(0.25 + 0.5)
    assert t["R_yaw"] == pytest.approx(0.5)
    assert reward_terms(d_prev=1, d_now=1, d_total=1, d_obs=12, dist_line=0, z=0, z_goal=0, z_max=1, v_z=0, vz_max=1,
                        omega=0, omega_max=1, psi_deg=0)["R_col"] == 0.0


def test_straight_flight_reaches_an_empty_goal_and_crashes_into_a_wall_of_trees():
    env = small(level="map1", depth_noise=False)
    env.world_template = World(None, bounds=env.world_template.bounds)  # empty world
    obs, info = env.reset(seed=3)
    total, done = 0.0, False
    while not done:
        s = obs["self"]
        psi = math.atan2(s[1], s[2])  # ψ > 0: goal to the right -> turn right (ω > 0)
        omega = float(np.clip(2 * psi, -math.pi / 6, math.pi / 6))
        obs, r, term, trunc, info = env.step(env.action_for([5.0, 0.0, omega]))
        total += r
        done = term or trunc
    assert info["outcome"] == "target_reached" and info["is_success"]
    assert info["path_length"] >= info["shortest"] - env.params.goal_radius - 1e-6
    assert total > 0.8 * 300  # Σ α1·R_goal ≈ 300 minus small penalties, +10
    # flying forward into a trunk ends in a collision with -20
    env = small(level="map1", depth_noise=False)
    env.reset(seed=0)
    v = env.vehicle
    env.world = World([[v.x + 6 * math.cos(v.yaw), v.y + 6 * math.sin(v.yaw), 1.0, 20.0]], bounds=env.world.bounds)
    for _ in range(10):
        _, r, term, _, info = env.step(env.action_for([5.0, 0.0, 0.0]))
        if term:
            break
    assert info["outcome"] == "collision" and r == -20.0


def test_paper_sign_of_yaw_rate_and_lidar_order():
    env = small(level="map1", depth_noise=False)
    env.reset(seed=1)
    yaw0 = env.vehicle.yaw
    for _ in range(3):
        env.step(env.action_for([1.0, 0.0, math.pi / 6]))  # ω > 0: turn right = clockwise
    assert ((env.vehicle.yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi) < -0.3
    # one trunk to the vehicle's left shows in the left half of the LiDAR vector (paper's order -90°..+90°)
    env.reset(seed=1)
    v = env.vehicle
    left = v.yaw + math.pi / 3
    env.world = World([[v.x + 6 * math.cos(left), v.y + 6 * math.sin(left), 1.0, 20.0]], bounds=env.world.bounds)
    lid = env._obs()["lidar"]
    assert lid[:16].min() < 0.4 and lid[16:].min() == 1.0


def test_bad_input_and_actions():
    with pytest.raises(ValueError, match="level"):
        Ch06Params(level="map9")
    with pytest.raises(ValueError, match="alphas"):
        Ch06Params(alphas=(1, 2, 3))
    env = small()
    env.reset(seed=0)
    for bad in ([2.0, 0, 0], [np.nan, 0, 0], [0.0, 0.0]):
        with pytest.raises(ValueError, match="action"):
            env.step(np.array(bad))
    assert env.render() is None
    frame = SaferSACNavEnv(Ch06Params(scale=0.3), render_mode="rgb_array")
    frame.reset(seed=0)
    img = frame.render()
    assert img.ndim == 3 and img.dtype == np.uint8


def test_same_seed_same_episode():
    outs = []
    for _ in range(2):
        env = SaferSACObservation(small())
        obs, _ = env.reset(seed=5)
        seq = [obs]
        for k in range(15):
            obs, r, term, trunc, info = env.step(np.array([0.5, 0.0, 0.3 * math.sin(k)], np.float32))
            seq.append(obs)
            if term or trunc:
                break
        outs.append(np.stack(seq))
    assert np.array_equal(outs[0], outs[1])


def test_observation_wrapper_layout_and_dynamic_rows():
    env = SaferSACObservation(small(level="map3", depth_noise=False))
    L = ObsLayout()
    assert env.observation_space.shape == (L.size,) == (6 + 32 + 5 * 8 + 10 * 7,)
    obs, _ = env.reset(seed=2)
    seen_dyn = seen_stat = 0
    for k in range(40):
        obs, r, term, trunc, info = env.step(np.array([-0.5, 0.0, 0.0], np.float32))
        dyn = obs[L.dyn_slice[0]:L.dyn_slice[1]].reshape(5, 8)
        stat = obs[L.stat_slice[0]:L.stat_slice[1]].reshape(10, 7)
        used_d, used_s = np.abs(dyn).sum(1) > 0, np.abs(stat).sum(1) > 0
        seen_dyn, seen_stat = seen_dyn + used_d.sum(), seen_stat + used_s.sum()
        for rows in (dyn[used_d], stat[used_s]):
            assert np.allclose(np.linalg.norm(rows[:, :3], axis=1), 1, atol=1e-4)  # unit directions
            assert np.all(np.diff(rows[:, 3]) >= -1e-6)  # nearest first
        if term or trunc:
            obs, _ = env.reset(seed=k)
    assert seen_stat > 0
    world = env.unwrapped.world
    tracked_dyn = [t for t in env.tracker.tracks.values() if t.dynamic(0.6, 3)]
    for t in tracked_dyn:  # every track called dynamic is a moving cylinder in the simulator
        assert np.hypot(*world.velocities[t.key - 1]) > 0


def test_set_extractor_is_order_invariant_and_masks_padding():
    L = ObsLayout()
    env = SaferSACObservation(small())
    ex = ObstacleSetExtractor(env.observation_space)
    assert ex.features_dim == 6 + 32 + 16 + 32
    rng = np.random.default_rng(0)
    obs = np.zeros((2, L.size), np.float32)
    obs[:, :38] = rng.random(38)
    stat = rng.uniform(0.1, 1, (4, 7)).astype(np.float32)
    obs[0, L.stat_slice[0]:L.stat_slice[0] + 28] = stat.ravel()
    obs[1, L.stat_slice[0]:L.stat_slice[0] + 28] = stat[::-1].ravel()  # same set, other order
    f = ex(th.as_tensor(obs)).detach().numpy()
    assert np.allclose(f[0], f[1], atol=1e-6)
    empty = ex(th.as_tensor(np.zeros((1, L.size), np.float32))).detach().numpy()
    assert np.allclose(empty[0, 38:], 0.0)
    # a plausible wrong design (flatten + MLP) would not be order-invariant: moving a row changes a linear map
    lin = th.nn.Linear(28, 4)
    a = lin(th.as_tensor(obs[:, L.stat_slice[0]:L.stat_slice[0] + 28])).detach().numpy()
    assert not np.allclose(a[0], a[1])
