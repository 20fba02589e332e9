"""USVEnv: Gymnasium API, scenarios of §2.2.4, observations (Eqs. 3-8), fuzzing, rendering."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from navlab.envs.usv import USVEnv, USVParams, buoy_positions, sample_layout, scenario_config


@pytest.mark.parametrize("scenario", ["CA1", "CA2", "CA3"])
@pytest.mark.parametrize("allocation,disturbance", [("direct", False), ("slsqp", True)])
def test_check_env(scenario, allocation, disturbance):
    env = USVEnv(USVParams(scenario=scenario, allocation=allocation, disturbance=disturbance))
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("scenario", ["CA1", "CA2", "CA3"])
def test_fuzz_random_actions(scenario):
    env = USVEnv(USVParams(scenario=scenario, disturbance=True))
    env.action_space.seed(1)
    obs, _ = env.reset(seed=1)
    outcomes = set()
    for _ in range(1500):
        action = env.action_space.sample() * 3.0  # also out-of-range actions (clipped)
        obs, r, term, trunc, info = env.step(action)
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            outcomes.add(info["outcome"])
            obs, _ = env.reset()
    assert outcomes <= {"target_reached", "collision", "step_limit", "exited_workspace"} and outcomes


def test_same_seed_same_episode():
    def roll():
        env = USVEnv(USVParams(scenario="CA3", disturbance=True))
        env.reset(seed=7)
        return [env.step(np.array([0.8, 0.6, 0.1]))[0] for _ in range(30)]

    np.testing.assert_array_equal(np.array(roll()), np.array(roll()))


def test_ca1_layout_rules():
    cfg = scenario_config("CA1")
    pos = buoy_positions(cfg)
    assert pos.shape == (5, 2)
    np.testing.assert_allclose(np.hypot(*pos[1:].T), 30.0)
    rng = np.random.default_rng(0)
    counts = set()
    for _ in range(200):
        lay = sample_layout(cfg, rng)
        counts.add(len(lay.buoys))
        assert np.hypot(*lay.start) == pytest.approx(60.0)
        np.testing.assert_allclose(lay.target, -lay.start)
        assert all(any(np.allclose(b, p) for p in pos) for b in lay.buoys)
    assert counts == {1, 2, 3}
    assert (cfg.workspace_radius, cfg.max_steps) == (100.0, 300)


def test_ca2_vessel_sector_and_speed():
    cfg = scenario_config("CA2")
    rng = np.random.default_rng(0)
    for _ in range(200):
        lay = sample_layout(cfg, rng)
        (p,), (v,) = lay.vessel_pos, lay.vessel_vel
        assert np.hypot(*p) == pytest.approx(60.0)
        assert 0.25 <= np.hypot(*v) <= 2.25
        np.testing.assert_allclose(v / np.hypot(*v), -p / np.hypot(*p), atol=1e-9)  # towards the centre
        goal = np.arctan2(lay.target[1], lay.target[0])
        phi = np.rad2deg((goal - np.arctan2(p[1], p[0]) + np.pi) % (2 * np.pi) - np.pi)
        assert -5.0 - 1e-9 <= phi <= 112.5 + 1e-9  # starboard-positive sector


def test_ca3_rules():
    cfg = scenario_config("CA3")
    assert (cfg.workspace_radius, cfg.max_steps) == (280.0, 600)
    rng = np.random.default_rng(1)
    for _ in range(100):
        lay = sample_layout(cfg, rng)
        assert len(lay.buoys) == 1 and len(lay.vessel_pos) == 2
        assert np.hypot(*lay.vessel_pos[1]) == pytest.approx(100.0)
        inward = -lay.vessel_pos[1] / 100.0
        cos = inward @ lay.vessel_vel[1] / np.hypot(*lay.vessel_vel[1])
        assert cos >= np.cos(np.deg2rad(20.0)) - 1e-9


def test_ca3_obstacles_stop_within_8m():
    env = USVEnv(USVParams(scenario="CA3"))
    env.reset(seed=0)
    env.vessels[0].position = tuple(env.buoy_pos[0] + np.array([5.0, 0.0]))
    env.step(np.zeros(3))
    assert env.stopped and all(np.hypot(*b.velocity) == 0 for b in env.vessels)


def test_observation_eqs_3_to_8():
    env = USVEnv(USVParams(scenario="CA2"))
    env.reset(seed=3)
    env.hull.position, env.hull.angle, env.hull.velocity = (0.0, 0.0), 0.0, (1.0, 0.0)
    env.target = np.array([0.0, 50.0])
    env.vessels[0].position, env.vessels[0].velocity = (30.0, 0.0), (-1.0, 0.0)
    obs = env._observe()
    assert obs[0] == pytest.approx(0.5)  # d_T / 100 m
    assert obs[1] == pytest.approx(0.5)  # psi_T = +90° / pi
    assert obs[2] == pytest.approx(0.3)  # d_O / 100 m
    assert obs[3] == pytest.approx(0.0)  # dead ahead
    assert obs[4] == pytest.approx(2.0 / 5.0)  # |v_O - v_WAMV| = 2 m/s
    assert obs[5] == pytest.approx(0.0)  # chi_O: heading straight at us
    assert abs(obs[6]) == pytest.approx(1.0)  # zeta_O: opposite courses (head-on)


def test_absent_obstacles_are_far_and_curriculum_is_empty():
    env = USVEnv(USVParams(scenario="CA1"), curriculum_episodes=2)
    for k in range(3):
        obs, info = env.reset(seed=k)
        assert info["with_obstacles"] == (k >= 2)
    env.reset(seed=0, options={"with_obstacles": False})
    obs = env._observe()
    np.testing.assert_allclose(obs[2::5], 2.0)  # 2 x workspace radius / 100 m


def test_render_draws_the_scene():
    env = USVEnv(USVParams(scenario="CA3"), render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([1.0, 1.0, 0.0]))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 5


def test_bad_parameters():
    with pytest.raises(ValueError, match="scenario"):
        USVParams(scenario="CA9")
    with pytest.raises(ValueError, match="allocation"):
        USVParams(allocation="magic")
    with pytest.raises(ValueError, match="render_mode"):
        USVEnv(render_mode="human")
    env = USVEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
