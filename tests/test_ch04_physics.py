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
    env = USVEnv(USVParams(scenario="CA2", allocation="direct"))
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
    env = USVEnv(USVParams(scenario="CA2", allocation="direct"))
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
        _, r, term, trunc, info = env.step(np.array([1.0, 0.0, 0.0]))  # default "qp": pure surge ahead
        if term or trunc:
            outcome = info["outcome"]
            break
    assert outcome == "collision"
    assert r <= -20 + 1e-9  # Eq. 12 failure penalty (plus the negative OA term)


@pytest.mark.parametrize("alloc", ["qp", "slsqp"])
def test_wrench_surge_reaches_its_damping_speed_and_goes_straight(alloc):
    """Eq. 2 action [1, 0, 0] = X of tau_max[0] = 400 N: 400 = 51.3 u + 72.4 u^2 gives u = 2.02 m/s."""
    env = USVEnv(USVParams(scenario="CA2", allocation=alloc))
    env.reset(seed=0, options={"with_obstacles": False})
    heading = env.hull.angle
    for _ in range(60):
        _, _, _, _, info = env.step(np.array([1.0, 0.0, 0.0]))
    v = np.array(env.hull.velocity)
    assert np.hypot(*v) == pytest.approx(2.02, abs=0.03)
    assert abs((np.arctan2(v[1], v[0]) - heading + np.pi) % (2 * np.pi) - np.pi) < 0.02
    np.testing.assert_allclose(env.last_thrust, [400.0, 0.0, 0.0], atol=0.5)


@pytest.mark.parametrize("alloc", ["qp", "slsqp"])
def test_wrench_yaw_moment_turns_to_port_and_sway_moves_sideways(alloc):
    env = USVEnv(USVParams(scenario="CA2", allocation=alloc))
    env.reset(seed=0, options={"with_obstacles": False})
    a0 = env.hull.angle
    for _ in range(5):
        env.step(np.array([0.0, 0.0, 0.5]))  # N = +200 N m: counter-clockwise (to port)
    assert env.hull.angle > a0 + 0.1
    env = USVEnv(USVParams(scenario="CA2", allocation=alloc))
    env.reset(seed=0, options={"with_obstacles": False})
    for _ in range(30):
        env.step(np.array([0.0, 0.6, 0.0]))  # Y = +150 N: to port, no turn
    v = np.array(env.hull.velocity)
    c, s = np.cos(env.hull.angle), np.sin(env.hull.angle)
    assert -s * v[0] + c * v[1] > 0.5  # body-frame sway speed
    assert abs(env.hull.angle - a0) < 0.05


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


# ----------------------------------------------------------------------------- disturbances (§2.2.4)
from navlab.envs.usv import Disturbance, DisturbanceParams  # noqa: E402


def _autocorr(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


def test_gust_starts_in_its_stationary_distribution():
    """20 000 episodes' first gust: mean 0 and variance ``wind_variance`` (= 6 (m/s)^2, §2.2.4).
    Tolerances: 4 standard errors (SE of the mean sqrt(6/n) = 0.017, of the variance 6 sqrt(2/n) = 0.06)."""
    p = DisturbanceParams()
    rng = np.random.default_rng(0)
    g = np.array([Disturbance(p, rng).gust for _ in range(20_000)])
    assert abs(g.mean()) < 0.07
    assert g.var() == pytest.approx(p.wind_variance, abs=0.25)


def test_gust_long_run_mean_variance_and_time_constant():
    """One long run of the OU gust (100 000 steps of 2 s = 20 000 time constants).

    Wind speed mean = ``wind_mean`` (6 m/s) within 0.12 m/s and variance = ``wind_variance``
    (6 (m/s)^2) within 0.45, about 5 standard errors each for the effective sample size of a
    correlated series (~10 000 for the mean, ~20 000 for the variance); autocorrelation
    exp(-lag / tau) (tau = 10 s) within 0.01 at lag 2 s and 0.03 at lag 10 s. A wrong
    discretisation fails: Euler noise sqrt(var dt / tau) gives variance 3.6, noise sqrt(var)
    without (1 - a^2) gives 18, a = 1 - dt/tau gives lag-2 s autocorrelation 0.80 instead of 0.82.
    """
    p = DisturbanceParams()
    d = Disturbance(p, np.random.default_rng(1))
    dt, n = 2.0, 100_000
    speed = np.empty(n)
    gust = np.empty(n)
    for k in range(n):
        d.advance(dt)
        gust[k] = d.gust
        speed[k] = d.wind_speed()
    assert speed.mean() == pytest.approx(p.wind_mean, abs=0.12)  # the floor at 0 shifts it by < 0.01
    assert speed.var() == pytest.approx(p.wind_variance, abs=0.45)
    assert abs(gust.mean()) < 0.12
    assert _autocorr(gust, 1) == pytest.approx(np.exp(-dt / p.wind_tau_s), abs=0.01)
    assert _autocorr(gust, 5) == pytest.approx(np.exp(-5 * dt / p.wind_tau_s), abs=0.03)
    assert speed.min() >= 0.0


def test_gust_variance_and_time_constant_follow_the_parameters():
    p = DisturbanceParams(wind_mean=3.0, wind_variance=1.5, wind_tau_s=4.0)
    d = Disturbance(p, np.random.default_rng(2))
    g = np.empty(60_000)
    for k in range(len(g)):
        d.advance(1.0)
        g[k] = d.gust
    assert g.var() == pytest.approx(1.5, rel=0.08)
    assert _autocorr(g, 1) == pytest.approx(np.exp(-1.0 / 4.0), abs=0.015)
    calm = Disturbance(DisturbanceParams(wind_variance=0.0), np.random.default_rng(0))
    for _ in range(10):
        calm.advance(0.2)
    assert calm.gust == 0.0 and calm.wind_speed() == 6.0
    with pytest.raises(ValueError, match="dt"):
        calm.advance(0.0)


def _wave_samples(gain: float, seed: int = 3, t_end: float = 2000.0, dt: float = 0.1):
    """World-frame force of the waves alone (no wind), hull at rest with heading 0."""
    d = Disturbance(DisturbanceParams(wind_mean=0.0, wind_variance=0.0, wave_gain=gain), np.random.default_rng(seed))
    t = np.arange(0.0, t_end, dt)
    f = np.array([d.force(tk, 0.0, np.zeros(2)) for tk in t])
    return d, t, f


def test_wave_force_has_the_drift_and_the_three_periods():
    """Waves: a mean drift ``wave_drift`` (10 N) along the wave direction plus three sinusoids of
    ``wave_force`` (40 N) at 0.8 T, T, 1.25 T (T = 5 s), nothing across the wave direction.
    Each amplitude is a least-squares fit over 2000 s (tolerance 0.5 N)."""
    d, t, f = _wave_samples(gain=1.0)
    p = d.p
    u = np.array([np.cos(d.wave_dir), np.sin(d.wave_dir)])
    along = f[:, :2] @ u
    across = f[:, :2] @ np.array([-u[1], u[0]])
    assert np.abs(across).max() < 1e-9
    assert along.mean() == pytest.approx(p.wave_drift, abs=0.5)

    def amplitude(period):
        w = 2 * np.pi / period
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        coef, *_ = np.linalg.lstsq(basis, along, rcond=None)
        return float(np.hypot(coef[0], coef[1]))

    for factor in (0.8, 1.0, 1.25):
        assert amplitude(factor * p.wave_period) == pytest.approx(p.wave_force, abs=0.5)
    assert amplitude(2.0 * p.wave_period) < 1.0  # no energy at a period the model does not have
    # the gain scales the whole wave force; 0 switches it off
    _, _, f2 = _wave_samples(gain=2.0)
    np.testing.assert_allclose(f2, 2.0 * f, atol=1e-9)
    _, _, f0 = _wave_samples(gain=0.0)
    assert np.abs(f0).max() == 0.0


def test_wind_force_is_quadratic_in_the_relative_wind():
    p = DisturbanceParams(wind_variance=0.0, wave_gain=0.0)  # steady 6 m/s, no waves
    d = Disturbance(p, np.random.default_rng(4))
    X, Y, N = d.force(0.0, d.wind_dir, np.zeros(2))  # wind from astern pushes the bow forward
    assert X == pytest.approx(0.5 * p.rho_air * p.cx_ax * 36.0) and Y == pytest.approx(0.0, abs=1e-9)
    X, Y, N = d.force(0.0, d.wind_dir + np.pi / 2, np.zeros(2))  # wind onto the starboard side
    assert X == pytest.approx(0.0, abs=1e-9) and Y == pytest.approx(-0.5 * p.rho_air * p.cy_ay * 36.0)
    assert N == pytest.approx(p.cn_l * Y)
    drifting = 6.0 * np.array([np.cos(d.wind_dir), np.sin(d.wind_dir)])  # moving with the wind: no force
    np.testing.assert_allclose(d.force(0.0, 0.3, drifting), 0.0, atol=1e-9)
    X2, *_ = d.force(0.0, d.wind_dir, -drifting / 2)  # 3 m/s against the wind: 9 m/s relative, (9/6)^2 the force
    assert X2 == pytest.approx(2.25 * 0.5 * p.rho_air * p.cx_ax * 36.0)


def test_wind_and_waves_push_an_idle_hull_downwind():
    moved = {}
    for disturbance in (False, True):
        env = USVEnv(USVParams(scenario="CA2", disturbance=disturbance))
        env.reset(seed=5, options={"with_obstacles": False})
        env.hull.velocity = (0.0, 0.0)
        p0 = np.array(env.hull.position)
        for _ in range(60):
            env.step(np.zeros(3))
        moved[disturbance] = np.array(env.hull.position) - p0
    assert np.hypot(*moved[False]) < 1e-6
    shift = moved[True]
    assert np.hypot(*shift) > 3.0
    wind = np.array([np.cos(env.disturbance.wind_dir), np.sin(env.disturbance.wind_dir)])
    assert shift @ wind / np.hypot(*shift) > 0.5  # within 60° of the wind direction
