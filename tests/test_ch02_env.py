"""AeroForest-v0: Gymnasium contract, spaces, the action grid, reward, episode end, render."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import navlab.envs  # noqa: F401  (registers navlab/AeroForest-v0)
from navlab.envs.aero import AeroForestEnv, World
from navlab.envs.aero.forest_flight import angles_corrected, angles_printed, cell_free_share


def test_check_env_and_gym_make():
    check_env(AeroForestEnv())
    env = gym.make("navlab/AeroForest-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (1, 36, 64) and obs.dtype == np.uint8
    assert env.action_space.n == 25
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8


def test_fixed_starts_are_reproducible_and_differ():
    env = AeroForestEnv()
    a, _ = env.reset(options={"start": 3})
    w = env.world.cylinders.copy()
    b, _ = env.reset(options={"start": 3})
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(w, env.world.cylinders)
    env.reset(options={"start": 4})
    assert not np.array_equal(w, env.world.cylinders)


def test_corrected_and_printed_angles():
    th, ph = angles_corrected(90.0, 60.0, 5)
    np.testing.assert_allclose(th, [-36, -18, 0, 18, 36])
    np.testing.assert_allclose(ph, [-24, -12, 0, 12, 24])
    pth, _ = angles_printed(90.0, 60.0, 5)
    assert np.all(pth <= 0) and len(pth) == 13  # the garbled print: only negative angles


def test_action_grid_heads_for_its_cell():
    w = World(cylinders=[], boxes=[], bounds=(-100, 100, -100, 100))
    env = AeroForestEnv(world=w)
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    env.step(4)  # top row, right column: turn right (clockwise) and climb
    assert env.vehicle.yaw < 0 and env.vehicle.z > env.params.altitude
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    env.step(20)  # bottom row, left column: turn left and descend
    assert env.vehicle.yaw > 0 and env.vehicle.z < env.params.altitude
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    env.step(12)
    assert abs(env.vehicle.yaw) < 1e-9 and env.vehicle.x == pytest.approx(1.0, abs=0.01)


def test_reward_is_the_free_share_of_the_chosen_cell_and_collision_ends():
    w = World(cylinders=[(4.0, 0.0, 1.0, 15.0)], bounds=(-50, 50, -50, 50))
    env = AeroForestEnv(world=w)
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    cells = env.cell_rewards()
    assert cells[2, 2] == 0.0 and cells[2, 0] > 0.9  # tree ahead, free on the left
    _, r, term, _, _ = env.step(10)  # middle row, left column
    assert r == pytest.approx(cells[2, 0]) and not term
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    done, rewards = False, []
    while not done:
        _, r, term, trunc, info = env.step(12)
        rewards.append(r)
        done = term or trunc
    assert term and info["collided"] and info["hit"] == "tree" and rewards[-1] == env.params.collision_penalty
    assert info["distance"] < 4.0


def test_truncation_at_max_steps():
    env = AeroForestEnv(world=World(bounds=(-500, 500, -500, 500)), max_steps=7)
    env.reset(options={"xy": (0, 0), "yaw": 0.0})
    for k in range(7):
        _, _, term, trunc, _ = env.step(12)
    assert trunc and not term


def test_cell_free_share_counts_pixels():
    d = np.zeros((10, 10))
    d[:2, :2] = 9.0
    s = cell_free_share(d, 6.0, 5)
    assert s[0, 0] == 1.0 and s.sum() == 1.0


def test_bad_actions_and_params_are_named():
    env = AeroForestEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(25)
    with pytest.raises(ValueError, match="far_m"):
        AeroForestEnv(far_m=100.0)
