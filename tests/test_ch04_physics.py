"""Thrust allocation (Eq. 1, Table A1) and the pymunk hull."""

import numpy as np
import pytest

from navlab.envs.usv import AllocationParams, ThrustAllocator, USVEnv, USVParams


def _check_bounds(alloc, u, delta, delta0):
    p = alloc.params
    assert np.all(u >= p.u_min - 1e-9) and np.all(u <= p.u_max + 1e-9)
    assert np.all(np.abs(delta) <= p.delta_max + 1e-9)
    assert np.all(np.abs(delta - delta0) <= p.d_delta_max + 1e-9)


@pytest.mark.parametrize("tau", [[300.0, 0.0, 0.0], [200.0, 0.0, 150.0], [-100.0, 0.0, 0.0], [100.0, 80.0, 0.0]])
def test_feasible_tau_is_reproduced(tau):
    alloc = ThrustAllocator()
    tau = np.array(tau)
    for _ in range(40):  # the azimuth rate limit may need several calls to turn the thrusters
        u, delta, s = alloc.allocate(tau)
    np.testing.assert_allclose(alloc.wrench(u, delta), tau, atol=1.0)
    assert np.linalg.norm(s) < 1.0


def test_pure_surge_is_exact_in_one_call():
    alloc = ThrustAllocator()
    u, delta, s = alloc.allocate(np.array([300.0, 0.0, 0.0]))
    np.testing.assert_allclose(u[:2], [150.0, 150.0], atol=0.5)
    assert np.linalg.norm(s) < 0.5


def test_bounds_hold_for_random_and_infeasible_tau():
    rng = np.random.default_rng(0)
    alloc = ThrustAllocator()
    for _ in range(60):
        delta0 = alloc.delta.copy()
        tau = rng.uniform(-1500, 1500, size=3)  # often far outside what three thrusters can do
        u, delta, s = alloc.allocate(tau)
        _check_bounds(alloc, u, delta, delta0)
        np.testing.assert_allclose(s, tau - alloc.wrench(u, delta), atol=1e-6)


def test_infeasible_tau_leaves_a_slack():
    alloc = ThrustAllocator()
    _, _, s = alloc.allocate(np.array([5000.0, 0.0, 0.0]))
    assert s[0] > 4000  # 3 x 250 N at most


def test_allocator_rejects_nan():
    with pytest.raises(ValueError, match="finite"):
        ThrustAllocator().allocate(np.array([np.nan, 0, 0]))


def test_table_a1_defaults():
    p = AllocationParams()
    assert (p.q, p.omega, p.u_max, p.u_min, p.d_delta_max) == (1.0, 0.001, 250.0, -100.0, 0.05)
    assert p.delta_max == pytest.approx(np.pi / 4)
    from navlab.papers import table

    a1 = table("maritime_reward_tradeoffs", "tableA1").set_index("parameter")["value"]
    assert (a1["Q_ii"], a1["Omega_ii"], a1["u_max"], a1["u_min"]) == (p.q, p.omega, p.u_max, p.u_min)
    assert a1["delta_max_min"] == pytest.approx(p.delta_max) and a1["d_delta_max_min"] == p.d_delta_max


def test_full_ahead_reaches_the_damping_speed_and_goes_straight():
    env = USVEnv(USVParams(scenario="CA2"))
    env.reset(seed=0, options={"with_obstacles": False})
    heading = env.hull.angle
    for _ in range(80):
        env.step(np.array([1.0, 1.0, 0.0]))
    v = np.array(env.hull.velocity)
    speed = np.hypot(*v)
    # 500 N against X = -(51.3 u + 72.4 u^2): u = 2.3 m/s
    assert speed == pytest.approx(2.30, abs=0.05)
    assert abs((np.arctan2(v[1], v[0]) - heading + np.pi) % (2 * np.pi) - np.pi) < 0.05


def test_differential_thrust_turns_to_port():
    env = USVEnv(USVParams(scenario="CA2"))
    env.reset(seed=0, options={"with_obstacles": False})
    a0 = env.hull.angle
    for _ in range(5):
        env.step(np.array([0.0, 1.0, 0.0]))  # starboard aft thruster only -> turn to port (CCW)
    assert env.hull.angle > a0 + 0.1


def test_pymunk_detects_a_collision_with_a_buoy():
    env = USVEnv(USVParams(scenario="CA1"))
    env.reset(seed=0)
    # place a buoy straight ahead of the hull, 10 m away, and drive into it
    env.hull.velocity = (0.0, 0.0)
    ahead = np.array(env.hull.position) + 10 * np.array([np.cos(env.hull.angle), np.sin(env.hull.angle)])
    import pymunk

    from navlab.envs.usv.env import OBSTACLE_TYPE

    shape = pymunk.Circle(env.space.static_body, 1.0, offset=tuple(ahead))
    shape.collision_type = OBSTACLE_TYPE
    env.space.add(shape)
    env.buoy_pos = np.vstack([env.buoy_pos, ahead])
    outcome = None
    for _ in range(30):
        _, r, term, trunc, info = env.step(np.array([1.0, 1.0, 0.0]))
        if term or trunc:
            outcome = info["outcome"]
            break
    assert outcome == "collision"
    assert r <= -20 + 1e-9  # Eq. 12 failure penalty (plus the negative OA term)


def test_slsqp_env_moves_like_direct_for_pure_surge():
    speeds = {}
    for alloc in ("direct", "slsqp"):
        env = USVEnv(USVParams(scenario="CA2", allocation=alloc))
        env.reset(seed=0, options={"with_obstacles": False})
        a = np.array([1.0, 1.0, 0.0]) if alloc == "direct" else np.array([1.0, 0.0, 0.0])
        for _ in range(40):
            env.step(a)
        speeds[alloc] = np.hypot(*env.hull.velocity)
    # direct: 2 x 250 N; slsqp: tau_X = 400 N
    assert speeds["direct"] > speeds["slsqp"] > 1.5
