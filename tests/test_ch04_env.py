"""USVEnv: Gymnasium API, scenarios of §2.2.4, observations (Eqs. 3-8), fuzzing, rendering."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from navlab.envs.usv import (AllocationParams, DisturbanceParams, RewardConfig, ScenarioConfig, USVEnv, USVParams,
                             buoy_positions, sample_layout, scenario_config)
from navlab.envs.usv.allocation import ThrusterLayout
from navlab.envs.usv.env import HullParams


@pytest.mark.parametrize("scenario", ["CA1", "CA2", "CA3"])
@pytest.mark.parametrize("allocation,disturbance", [("qp", False), ("direct", False), ("slsqp", True)])
def test_check_env(scenario, allocation, disturbance):
    env = gym.make(f"navlab/USV-{scenario}-v0", allocation=allocation, disturbance=disturbance,
                   render_mode="rgb_array")
    assert env.unwrapped.params == USVParams(scenario=scenario, allocation=allocation, disturbance=disturbance)
    check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("scenario", ["CA1", "CA2", "CA3"])
def test_fuzz_random_actions_with_wind_and_waves(scenario):
    """Disturbances on (the contract's 10 000-step fuzz in test_env_contract.py runs without them)."""
    env = USVEnv(USVParams(scenario=scenario, disturbance=True))
    env.action_space.seed(1)
    obs, _ = env.reset(seed=1)
    outcomes = []
    for _ in range(1500):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            assert info["outcome"] in {"target_reached", "collision", "step_limit", "exited_workspace"}
            assert term == (info["outcome"] != "step_limit") and trunc == (info["outcome"] == "step_limit")
            outcomes.append(info["outcome"])
            obs, _ = env.reset()
    assert outcomes, "no episode ended in 1500 steps"


def test_actions_outside_the_space_are_refused():
    env = USVEnv(USVParams(scenario="CA1"))
    env.reset(seed=0)
    for bad in ([3.0, 0.0, 0.0], [0.0, -1.5, 0.0], [np.nan, 0.0, 0.0], [0.0, 0.0, np.inf], [1.0, 1.0],
                [[1.0, 1.0, 0.0]], [1.0, 1.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="action"):
            env.step(np.asarray(bad))
    assert env.steps == 0 and len(env.path) == 1  # nothing moved
    env.step(np.array([1.0, -1.0, 1.0]))  # the bounds themselves are in the space
    env.step([1.0, 1.0, 0.0])  # a list is fine
    assert env.steps == 2


def test_same_seed_same_episode():
    def roll(seed=7):
        env = USVEnv(USVParams(scenario="CA3", disturbance=True))
        env.reset(seed=seed)
        return np.array([env.step(np.array([0.8, 0.6, 0.1]))[0] for _ in range(30)])

    np.testing.assert_array_equal(roll(), roll())
    assert not np.array_equal(roll(7), roll(8))  # the seed does set the layout and the weather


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
    with pytest.raises(RuntimeError, match="reset"):
        env.render()  # nothing to draw yet: the layout is drawn at reset
    env.reset(seed=0)
    first = env.render()
    for _ in range(5):
        env.step(np.array([1.0, 1.0, 0.0]))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 5
    assert img.shape == first.shape and (img != first).any()  # the path and the title changed
    assert USVEnv(USVParams(scenario="CA3")).render() is None  # render_mode None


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
    with pytest.raises(ValueError, match="curriculum_episodes"):
        USVEnv(curriculum_episodes=1.5)
    with pytest.raises(TypeError, match="params"):
        USVEnv(params={"scenario": "CA1"})
    assert USVParams(scenario="ca2").scenario == "CA2"


NAN = float("nan")


@pytest.mark.parametrize("kwargs, field", [
    ({"scenario": "CA9"}, "scenario"), ({"scenario": 1}, "scenario"),
    ({"allocation": "magic"}, "allocation"), ({"disturbance": "yes"}, "disturbance"),
    ({"dt_agent": NAN}, "dt_agent"), ({"dt_agent": 0.0}, "dt_agent"), ({"dt_agent": -1.0}, "dt_agent"),
    ({"n_substeps": 2.5}, "n_substeps"), ({"n_substeps": 0}, "n_substeps"), ({"n_substeps": "5"}, "n_substeps"),
    ({"target_radius": -5.0}, "target_radius"), ({"target_radius": NAN}, "target_radius"),
    ({"buoy_radius": -1.0}, "buoy_radius"), ({"buoy_radius": 0.0}, "buoy_radius"),
    ({"vessel_length": NAN}, "vessel_length"), ({"vessel_beam": -2.4}, "vessel_beam"),
    ({"tau_max": (400.0, 250.0)}, "tau_max"), ({"tau_max": (400.0, 250.0, 400.0, 1.0)}, "tau_max"),
    ({"tau_max": (400.0, NAN, 400.0)}, r"tau_max\[1\]"), ({"tau_max": (400.0, 250.0, -1.0)}, r"tau_max\[2\]"),
    ({"tau_max": 400.0}, "tau_max"),
    ({"reward": {"gamma_oa": 1.0}}, "reward"), ({"hull": None}, "hull"), ({"thrust": 1}, "thrust"),
    ({"disturbance_params": {}}, "disturbance_params"),
])
def test_usv_params_are_validated_by_field(kwargs, field):
    with pytest.raises((ValueError, TypeError), match=field):
        USVParams(**kwargs)


@pytest.mark.parametrize("make, field", [
    (lambda: HullParams(mass=0.0), "mass"), (lambda: HullParams(izz=NAN), "izz"),
    (lambda: HullParams(length=-4.9), "length"), (lambda: HullParams(x_uu=-1.0), "x_uu"),
    (lambda: AllocationParams(u_max=NAN), "u_max"), (lambda: AllocationParams(u_min=50.0), "u_min"),
    (lambda: AllocationParams(q=-1.0), "q"), (lambda: AllocationParams(d_delta_max=0.0), "d_delta_max"),
    (lambda: AllocationParams(delta_max=4.0), "delta_max"), (lambda: AllocationParams(layout=(1, 2, 3)), "layout"),
    (lambda: ThrusterLayout(x=(-2.37, -2.37)), "x"), (lambda: ThrusterLayout(alpha=(0.0, NAN, 1.0)), r"alpha\[1\]"),
    (lambda: DisturbanceParams(wind_mean=-6.0), "wind_mean"), (lambda: DisturbanceParams(wind_variance=NAN), "wind_variance"),
    (lambda: DisturbanceParams(wind_tau_s=0.0), "wind_tau_s"), (lambda: DisturbanceParams(wave_period=-5.0), "wave_period"),
    (lambda: DisturbanceParams(wave_gain=-1.0), "wave_gain"), (lambda: DisturbanceParams(wave_drift=NAN), "wave_drift"),
    (lambda: ScenarioConfig("CA4"), "name"), (lambda: ScenarioConfig("CA1", max_steps=300.5), "max_steps"),
    (lambda: ScenarioConfig("CA1", max_steps=0), "max_steps"), (lambda: ScenarioConfig("CA1", n_buoys=(3, 1)), "n_buoys"),
    (lambda: ScenarioConfig("CA1", n_buoys=(1,)), "n_buoys"), (lambda: ScenarioConfig("CA1", n_buoys=(1, 9)), "n_buoys"),
    (lambda: ScenarioConfig("CA1", workspace_radius=-100.0), "workspace_radius"),
    (lambda: ScenarioConfig("CA1", vessel_speed=(2.0, 1.0)), "vessel_speed"),
    (lambda: ScenarioConfig("CA1", n_slots=0), "n_slots"), (lambda: ScenarioConfig("CA1", start_radius=NAN), "start_radius"),
    (lambda: RewardConfig.from_name("C_1_1_junk"), "C_1_1_junk"),
])
def test_nested_usv_configs_are_validated_by_field(make, field):
    with pytest.raises((ValueError, TypeError), match=field):
        make()


def test_valid_usv_params_keep_their_values():
    p = USVParams(scenario="CA3", tau_max=[300, 200, 100], n_substeps=np.int64(4), disturbance=np.bool_(True))
    assert p.tau_max == (300.0, 200.0, 100.0) and p.n_substeps == 4 and p.disturbance is True
    assert p.as_dict()["tau_max"] == [300.0, 200.0, 100.0] and p.as_dict()["disturbance_params"] is not None


# ----------------------------------------------------------------------------- chi_T at rest (issue 12)
def _course_reward_bow_on(tc_full_speed: float, action: np.ndarray, steps: int = 100) -> tuple[float, float]:
    """Sum of R_TC over ``steps`` steps from rest with the bow on the target (CA1, no obstacles), and
    the final speed."""
    env = USVEnv(USVParams(scenario="CA1", reward=RewardConfig(gamma_tc=0.1, tc_full_speed=tc_full_speed)))
    env.reset(seed=0, options={"with_obstacles": False})
    to_target = env.target - np.array(env.hull.position)
    env.hull.angle = float(np.arctan2(to_target[1], to_target[0]))
    env.hull.velocity, env.hull.angular_velocity = (0.0, 0.0), 0.0
    total = 0.0
    for _ in range(steps):
        _, _, term, trunc, info = env.step(action)
        total += info["reward_terms"].target_course
        assert not (term or trunc)
    return total, env.speed()


def test_a_still_vessel_bow_on_earns_no_course_reward():
    """Issue 12: at rest chi_T fell back to the heading, so sitting still bow-on earned gamma_TC per step."""
    still, speed = _course_reward_bow_on(0.2, np.zeros(3))
    assert speed < 1e-9 and still == 0.0
    old, _ = _course_reward_bow_on(0.0, np.zeros(3))  # the old behaviour is still selectable
    assert old == pytest.approx(100 * 0.1)


def test_a_moving_vessel_still_earns_the_course_reward():
    """Ahead at the target (X = 200 N, > 0.2 m/s after the first second): Eq. 10 in full, gamma_TC a step."""
    moving, speed = _course_reward_bow_on(0.2, np.array([0.5, 0.0, 0.0]), steps=30)
    assert speed > 1.0
    unscaled, _ = _course_reward_bow_on(0.0, np.array([0.5, 0.0, 0.0]), steps=30)
    assert moving == pytest.approx(unscaled) == pytest.approx(30 * 0.1, rel=1e-3)
    creeping, speed = _course_reward_bow_on(0.2, np.array([0.02, 0.0, 0.0]), steps=30)  # X = 8 N: ~0.15 m/s
    assert 0.05 < speed < 0.2 and 0.2 * 30 * 0.1 < creeping < speed / 0.2 * 30 * 0.1 + 1e-9
