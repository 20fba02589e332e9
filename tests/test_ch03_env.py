"""The ConnectivityCity env of chapter 03."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from navlab.envs.connectivity_city import (ACTIONS_TABLE_4_1, GOAL, START_POINTS, CityConfig,
                                           ConnectivityCity, default_scene, loiter_vs_enter, release1_scene)
from navlab.envs.radio import BaseStation, Building, RadioParams, Scene, sinr_db


@pytest.mark.parametrize("env_id, mode", [("navlab/ConnectivityCity-v0", "discrete"),
                                          ("navlab/ConnectivityCityContinuous-v0", "continuous")])
def test_check_env_passes(env_id, mode):
    env = gym.make(env_id, render_mode="rgb_array")
    assert env.unwrapped.action_mode == mode
    check_env(env.unwrapped, skip_render_check=False)


def test_scene_matches_table_5_1():
    env = ConnectivityCity()
    sc = env.scene
    assert sc.size == (500.0, 500.0) and sc.uav_height == 100.0
    assert len(sc.buildings) == 3 and all(80 <= b.height <= 110 for b in sc.buildings)
    assert any(b.height > sc.uav_height for b in sc.buildings)  # some block the UAV
    assert len(sc.base_stations) == 3 and all(b.height == 20 for b in sc.base_stations)
    assert START_POINTS == ((0, 0), (70, 0), (200, 0)) and GOAL == (250, 500)
    assert env.config.step_length == 30.0  # 30 m/s, one decision per second


def test_discrete_actions_follow_table_4_1():
    env = ConnectivityCity("discrete", start=2)
    for a, (dx, dy) in enumerate(ACTIONS_TABLE_4_1):
        env.reset(seed=0)
        p0 = env.pos.copy()
        env.step(a)
        move = env.pos - p0  # the UAV moves also on the step that leaves the area (south)
        assert np.linalg.norm(move) == pytest.approx(30.0)
        assert move / 30.0 == pytest.approx(np.array([dx, dy]) / math.hypot(dx, dy))


def test_continuous_heading_option_same_reach_and_heading():
    env = ConnectivityCity("continuous", start=2, config=CityConfig(continuous_action="heading"))
    for a in ([0.1, 0.1], [1.0, 0.0], [-0.3, 0.9], [1.0, 1.0]):
        env.reset(seed=0)
        p0 = env.pos.copy()
        env.step(np.array(a, dtype=np.float32))
        move = env.pos - p0
        assert np.linalg.norm(move) == pytest.approx(30.0)
        assert math.atan2(move[1], move[0]) == pytest.approx(math.atan2(a[1], a[0]))


def test_continuous_default_is_the_thesis_displacement_capped_at_30_m():
    env = ConnectivityCity("continuous", start=2)
    assert env.config.continuous_action == "displacement"
    for a, want in (([0.1, 0.1], [3.0, 3.0]), ([1.0, 0.0], [30.0, 0.0]), ([-0.3, 0.9], [-9.0, 27.0]),
                    ([1.0, 1.0], [30 / math.sqrt(2), 30 / math.sqrt(2)]), ([0.0, 0.0], [0.0, 0.0])):
        env.reset(seed=0)
        p0 = env.pos.copy()
        _, _, _, _, info = env.step(np.array(a, dtype=np.float32))
        assert env.pos - p0 == pytest.approx(np.array(want), abs=1e-5)
        assert info["distance_flown"] == pytest.approx(math.hypot(*want), abs=1e-5)


@pytest.mark.parametrize("variant", ["shifted", "literal"])
def test_reward_is_eq6_progress_plus_sinr(variant):
    env = ConnectivityCity("discrete", start=2, omega=(0.7, 0.3), config=CityConfig(sinr_reward=variant))
    env.reset(seed=0)
    p0 = env.pos.copy()
    _, r, _, _, info = env.step(1)  # north
    d0, d1 = np.linalg.norm(p0 - env.goal), np.linalg.norm(env.pos - env.goal)
    sinr = float(sinr_db(np.array([[*env.pos, 100.0]]), env.scene)[0])
    s = np.clip(sinr / 35.0, 0, 1)  # the degree convention's range, [0, 35] dB
    assert 0 < s < 1
    assert r == pytest.approx(0.7 * (d0 - d1) / 30.0 + 0.3 * (s - 1.0 if variant == "shifted" else s))
    assert info["sinr_db"] == pytest.approx(sinr, abs=1e-9)
    # moving away from the goal gives less
    _, r2, *_ = env.step(6)  # south
    assert r2 < r


def test_literal_eq6_pays_for_loitering_and_the_shifted_default_does_not():
    # next to the goal in good signal (s = 0.7), γ = 0.9 of Tables 5.2/5.3
    lit = loiter_vs_enter(0.7, (0.5, 0.5), 0.9, "literal")
    assert not lit["enter_is_best"] and lit["circle"] > lit["enter"] and lit["hover"] > lit["enter"]
    for s in (0.0, 0.3, 0.7, 1.0):
        assert loiter_vs_enter(s, (0.5, 0.5), 0.9, "shifted")["enter_is_best"]
    # the arithmetic by hand: literal enter = 0.5 + 0.35; hover = 0.35 / 0.1
    assert lit["enter"] == pytest.approx(0.85) and lit["hover"] == pytest.approx(3.5)
    with pytest.raises(ValueError, match="sinr_reward"):
        loiter_vs_enter(0.5, sinr_reward="half")


def test_building_collision_penalty_and_stay():
    # a tall building right north of the start [200, 0]
    scene = Scene(buildings=(Building(200, 30, 100, 20, 110),), base_stations=(BaseStation(400, 400),))
    env = ConnectivityCity("discrete", start=2, scene=scene)
    env.reset(seed=0)
    p0 = env.pos.copy()
    _, r, term, trunc, info = env.step(1)
    assert r == -1.0 and not term and info["collisions"] == 1
    assert np.array_equal(env.pos, p0)
    # a low building is flown over
    low = Scene(buildings=(Building(200, 30, 100, 20, 90),), base_stations=(BaseStation(400, 400),))
    env = ConnectivityCity("discrete", start=2, scene=low)
    env.reset(seed=0)
    _, r, *_ = env.step(1)
    assert r != -1.0 and env.pos[1] == pytest.approx(30.0)


def test_episode_ends_at_goal_out_of_area_and_step_limit():
    env = ConnectivityCity("continuous", start=2)
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.array([0.0, -1.0], dtype=np.float32))  # south: leaves the area
    # the episode ends, with Eq. 6 at the point reached and no extra penalty (the thesis adds none)
    s = min(max(info["sinr_db"] / 35.0, 0.0), 1.0)
    assert term and not trunc and env.config.out_of_area_penalty == 0.0 and not info["reached_goal"]
    assert r == pytest.approx(0.5 * (math.dist((200, 0), GOAL) - math.dist((200, -30), GOAL)) / 30 + 0.5 * (s - 1))
    old = ConnectivityCity("continuous", start=2, config=CityConfig.release1())
    old.reset(seed=0)
    _, r_old, term, trunc, _ = old.step(np.array([0.0, -1.0], dtype=np.float32))
    assert term and not trunc and r_old < r - 9.0  # release 1's −10 is an option
    env.reset(seed=0)
    term = False
    while not term:  # fly straight at the goal from [200, 0]: no tall building on the way
        d = env.goal - env.pos
        _, r, term, trunc, info = env.step(d.astype(np.float32) / np.abs(d).max())
        assert not trunc
    assert info["reached_goal"] and abs(env.pos[0] - 250) <= 50 and abs(env.pos[1] - 500) <= 50
    env = ConnectivityCity("discrete", start=2, config=CityConfig(max_steps=3))
    env.reset(seed=0)
    out = [env.step(3) for _ in range(3)]  # west along the bottom edge... stays inside
    assert out[-1][3] and not out[-1][2]


def test_goal_box_admits_the_thesis_distances_and_the_disc_does_not():
    """Table 5.5: DQN from [70, 0] flew 472.2 m; the box (±50 m) is within reach, the disc is not."""
    from navlab.papers import table

    env = ConnectivityCity("discrete")
    disc = ConnectivityCity("discrete", config=CityConfig(goal_shape="disc"))
    assert env.in_goal(200.0, 450.0) and env.in_goal(300.0, 500.0) and not disc.in_goal(200.0, 450.0)
    for start, name in zip(START_POINTS, ("table5_4", "table5_5", "table5_6")):
        t = table("connectivity_thesis", name)
        shortest_flight = float(t["flight_distance_m"].min())
        to_box = math.dist(start, (min(max(start[0], 200.0), 300.0), 450.0))
        to_disc = math.dist(start, GOAL) - 50.0
        assert to_box <= shortest_flight
        if start == (70.0, 0.0):
            assert to_disc > shortest_flight == 472.2


def test_towers_stand_off_the_direct_routes():
    """No building taller than the UAV crosses a straight line from a start to the goal region;
    in release 1's city two did."""
    def crossings(scene):
        env = ConnectivityCity("discrete", scene=scene)
        n = 0
        for sx, sy in START_POINTS:
            for gx in np.linspace(200, 300, 11):
                for gy in np.linspace(450, 500, 6):
                    n += env._collides(sx, sy, gx, gy)
        return n
    assert crossings(default_scene()) == 0
    assert crossings(release1_scene()) > 0


def test_start_jitter_and_free_starts():
    env = ConnectivityCity("discrete", config=CityConfig(start_jitter_m=20.0))
    xs = [env.reset(seed=s)[1]["position"] for s in range(30)]
    assert all(p[1] == 0.0 for p in xs)
    assert any(min(abs(p[0] - s[0]) for s in START_POINTS) > 1.0 for p in xs)
    assert all(min(abs(p[0] - s[0]) for s in START_POINTS) <= 20.0 for p in xs)
    free = ConnectivityCity("discrete", start=(15.0, 0.0))
    assert free.reset(seed=0)[1]["position"].tolist() == [15.0, 0.0]
    assert free.reset(seed=0, options={"start": 1})[1]["position"].tolist() == [70.0, 0.0]
    with pytest.raises(ValueError, match="outside"):
        ConnectivityCity(start=(600.0, 0.0))
    with pytest.raises(ValueError, match="inside a building"):
        ConnectivityCity(start=(60.0, 420.0))


def test_state_layout_and_normalisation():
    env = ConnectivityCity("discrete", start=1)
    obs, info = env.reset(seed=0)
    assert obs.shape == (20,) and obs.dtype == np.float32
    assert obs[0] == pytest.approx(70 / 500) and obs[1] == 0 and obs[2] == 0.5 and obs[3] == 1.0
    b0 = env.scene.buildings[0]
    assert obs[4:9] == pytest.approx([(b0.x - b0.width / 2) / 500, (b0.x + b0.width / 2) / 500,
                                      (b0.y - b0.depth / 2) / 500, (b0.y + b0.depth / 2) / 500,
                                      b0.height / 150], abs=1e-6)
    assert obs[-1] == pytest.approx(np.clip(info["sinr_db"] / 35, 0, 1), abs=1e-6)


def test_random_start_is_seeded():
    env = ConnectivityCity(start="random")
    a = [env.reset(seed=s)[1]["position"].tolist() for s in range(8)]
    b = [env.reset(seed=s)[1]["position"].tolist() for s in range(8)]
    assert a == b and len({tuple(p) for p in a}) > 1


def test_render_draws_heatmap_and_path():
    env = ConnectivityCity("discrete", start=0, render_mode="rgb_array")
    before = env.render()  # before reset(): the scene without a path
    env.reset(seed=0)
    img0 = env.render()
    assert before.shape == img0.shape and (before != img0).any()  # the start point of the path shows
    for _ in range(4):
        env.step(1)
    img1 = env.render()
    assert img0.shape == img1.shape and img0.shape[2] == 3 and img0.dtype == np.uint8
    assert (img0 != img1).any()  # the path shows


def test_bad_inputs_are_clear():
    with pytest.raises(ValueError, match="unknown start point"):
        ConnectivityCity(start=5)
    with pytest.raises(ValueError, match="unknown start point"):
        ConnectivityCity(start=(10, 10, 10))
    with pytest.raises(ValueError, match="valid starts"):
        ConnectivityCity(start="north")
    with pytest.raises(ValueError, match=r"omega1 .* \(0, 1\]"):
        ConnectivityCity(omega=(0.0, 0.5))
    with pytest.raises(ValueError, match=r"omega2 .* \[0, 1\]"):
        ConnectivityCity(omega=(0.5, 1.5))
    with pytest.raises(ValueError, match="overlaps building"):
        default_scene().with_base_stations([(60, 420), (420, 110), (330, 440)])
    with pytest.raises(ValueError, match="action_mode"):
        ConnectivityCity("hybrid")
    env = ConnectivityCity("discrete")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0..7"):
        env.step(8)


def test_bad_actions_are_refused_before_anything_moves():
    env = ConnectivityCity("continuous", start=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))
    obs0, _ = env.reset(seed=0)
    for bad in ([np.nan, 0.0], [0.0, np.inf], [1.5, 0.0], [-1.01, 0.0], [0.5], [[0.5, 0.5]], [0.1, 0.2, 0.3], "ab"):
        with pytest.raises(ValueError, match="action"):
            env.step(np.asarray(bad) if not isinstance(bad, str) else bad)
    assert np.array_equal(env.pos, START_POINTS[2]) and env._steps == 0 and len(env.path) == 1
    obs, *_ = env.step(np.array([1.0, 1.0], np.float32))  # the bounds themselves are fine
    assert env.observation_space.contains(obs) and np.isfinite(obs).all()
    disc = ConnectivityCity("discrete", start=2)
    disc.reset(seed=0)
    for bad in (8, -1, 2.0, np.nan, np.array([1, 2]), True):
        with pytest.raises(ValueError, match="action"):
            disc.step(bad)
    assert disc.step(np.array(1))[0] in disc.observation_space  # SB3's 0-d integer array


@pytest.mark.parametrize("kwargs, field", [
    ({"step_length": float("nan")}, "step_length"), ({"step_length": -30.0}, "step_length"),
    ({"max_steps": 60.5}, "max_steps"), ({"max_steps": 0}, "max_steps"), ({"max_steps": "60"}, "max_steps"),
    ({"collision_penalty": float("nan")}, "collision_penalty"),
    ({"out_of_area_penalty": float("inf")}, "out_of_area_penalty"),
    ({"sinr_lo_db": float("nan")}, "sinr_lo_db"), ({"sinr_hi_db": -5.0}, "sinr_hi_db"),
    ({"sinr_reward": "half"}, "sinr_reward"), ({"goal_shape": "ring"}, "goal_shape"),
    ({"continuous_action": "polar"}, "continuous_action"), ({"start_jitter_m": -1.0}, "start_jitter_m"),
    ({"omega1": float("nan")}, "omega1"), ({"omega2": float("nan")}, "omega2"),
])
def test_city_config_is_validated_by_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CityConfig(**kwargs)


@pytest.mark.parametrize("make, field", [
    (lambda: ConnectivityCity(omega=(0.5,)), "omega"),
    (lambda: ConnectivityCity(omega=(0.5, 0.5, 0.5)), "omega"),
    (lambda: ConnectivityCity(omega=(float("nan"), 0.5)), "omega1"),
    (lambda: ConnectivityCity(config={"omega1": 0.5}), "config"),
    (lambda: Building(float("nan"), 0, 10, 10, 50), "x"),
    (lambda: Building(10, 10, -5, 10, 50), "width"),
    (lambda: Building(10, 10, 5, 10, float("nan")), "height"),
    (lambda: BaseStation(float("nan"), 10), "x"),
    (lambda: BaseStation(10, 10, -1.0), "height"),
    (lambda: RadioParams(los_exponent=float("nan")), "los_exponent"),
    (lambda: RadioParams(nlos_exponent=-4.0), "nlos_exponent"),
    (lambda: RadioParams(near_field_db=float("inf")), "near_field_db"),
    (lambda: RadioParams(sector_azimuth_deg=(0.0, 120.0)), "sector_azimuth_deg"),
    (lambda: RadioParams(bs_elements=8.5), "bs_elements"),
    (lambda: RadioParams(gain_theta_unit="grad"), "gain_theta_unit"),
    (lambda: RadioParams(interference_sector="yes"), "interference_sector"),
    (lambda: Scene((), (BaseStation(10, 10),), size=(500.0,)), "size"),
    (lambda: Scene((), (BaseStation(10, 10),), uav_height=float("nan")), "uav_height"),
    (lambda: Scene(((10, 10, 5, 5, 50),), (BaseStation(100, 100),)), "buildings"),
])
def test_scene_and_env_arguments_are_validated_by_field(make, field):
    with pytest.raises((ValueError, TypeError), match=field):
        make()
