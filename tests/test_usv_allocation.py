"""The cheap thrust allocator (``allocation="qp"``, issue 12) against the paper's SLSQP (Eq. 1, Table A1).

Agreement is measured on J, the cost of Eq. 1 that both minimise (:func:`allocation_cost`): from the
same previous state (thrusts u0, azimuths delta0: the warm start, and delta0 of the rate bound) the
QP's solution must satisfy

    J_qp <= 1.01 * J_slsqp + 0.05                                    (AGREE)

J is in N^2 (Q = 1): 0.05 is a wrench error of 0.22 N, or 500 N^2 of sum u_i^2 at w_u = 1e-4, both
far below anything the hull feels. J is non-convex in delta and both solvers are local, so they can
stop in different local minima; the QP's is the lower one far more often (measured on 2 x 1000
commands: AGREE on 99.5 % and 99.8 %, lower by > 1 % on 13.6 %, at most 7 % higher). Here AGREE must
hold on >= 98 % of 240 random commands, J_qp <= 1.10 J_slsqp + 0.05 on all of them, and the QP must
be lower more often than higher. The same rule rejects a plausible wrong allocator (the
unconstrained pseudo-inverse, clipped to the bounds).
"""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from navlab.envs.usv import USVEnv, USVParams
from navlab.envs.usv.allocation import (ALLOCATION_MODES, AllocationParams, QPAllocator, ThrustAllocator,
                                        allocation_cost, box_least_squares, make_allocator)

P = AllocationParams()
TAU_MAX = np.array(USVParams().tau_max)  # the wrench of action +-1 (400 N, 250 N, 400 N m)
N_CASES = 240


def _agrees(j: float, j_ref: float, rel: float = 1.01, abs_: float = 0.05) -> bool:
    """AGREE of the module docstring."""
    return j <= rel * j_ref + abs_


def _cases(n: int = N_CASES, seed: int = 0, scale: float = 1.0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(delta0, u0, tau): random previous azimuths and thrusts inside Table A1's bounds, random
    commands uniform over the action box (``scale`` > 1: beyond what the thrusters can give)."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-P.delta_max, P.delta_max, 3), rng.uniform(P.u_min, P.u_max, 3),
             scale * rng.uniform(-1, 1, 3) * TAU_MAX) for _ in range(n)]


def _solve(alloc, delta0, u0, tau):
    alloc.u, alloc.delta = u0.copy(), delta0.copy()
    u, delta, s = alloc.allocate(tau)
    return u, delta, s, allocation_cost(alloc.params, u, delta, tau, delta0)


@pytest.fixture(scope="module")
def slsqp_costs() -> list[float]:
    alloc = ThrustAllocator(P)
    return [_solve(alloc, *case)[3] for case in _cases()]


def _check_bounds(u, delta, delta0, p=P):
    assert np.all(u >= p.u_min - 1e-9) and np.all(u <= p.u_max + 1e-9)
    assert np.all(np.abs(delta) <= p.delta_max + 1e-9)
    assert np.all(np.abs(delta - delta0) <= p.d_delta_max + 1e-9)


def test_qp_matches_slsqp_on_random_commands_from_random_azimuths(slsqp_costs):
    qp = QPAllocator(P)
    j_qp = []
    for (delta0, u0, tau), j_ref in zip(_cases(), slsqp_costs):
        u, delta, s, j = _solve(qp, delta0, u0, tau)
        _check_bounds(u, delta, delta0)
        np.testing.assert_allclose(s, tau - P.layout.b_matrix(delta) @ u, atol=1e-9)
        assert j == pytest.approx(allocation_cost(P, u, delta, tau, delta0))
        j_qp.append(j)
    j_qp, j_ref = np.array(j_qp), np.array(slsqp_costs)
    agree = np.array([_agrees(a, b) for a, b in zip(j_qp, j_ref)])
    assert agree.mean() >= 0.98, f"AGREE on {agree.mean():.1%} of {N_CASES} commands"
    assert all(_agrees(a, b, rel=1.10) for a, b in zip(j_qp, j_ref))
    assert np.sum(j_qp < 0.99 * j_ref) > np.sum(j_qp > 1.01 * j_ref)
    # not merely "no worse": on most commands the two find the same minimum
    same = np.abs(j_qp - j_ref) <= 0.01 * j_ref + 0.05
    assert same.mean() >= 0.8


def test_qp_matches_slsqp_along_a_warm_started_command_sequence():
    """The env's use: one allocator, a smooth command stream; SLSQP solves each step from the QP's state."""
    rng = np.random.default_rng(1)
    qp, ref = QPAllocator(P), ThrustAllocator(P)
    tau = np.zeros(3)
    for k in range(200):
        tau = 0.8 * tau + 0.2 * rng.uniform(-1, 1, 3) * TAU_MAX
        delta0, u0 = qp.delta.copy(), qp.u.copy()
        u, delta, _, j = _solve(qp, delta0, u0, tau)
        _check_bounds(u, delta, delta0)
        if k % 2 == 0:
            *_, j_ref = _solve(ref, delta0, u0, tau)
            assert _agrees(j, j_ref, rel=1.10), (k, j, j_ref)
        qp.u, qp.delta = u, delta


def test_clipped_pseudo_inverse_is_rejected_by_the_same_rule(slsqp_costs):
    """A plausible wrong allocator: u = pinv(B(delta0)) tau clipped to the bounds, azimuths kept."""
    bad = 0
    for (delta0, u0, tau), j_ref in zip(_cases(), slsqp_costs):
        u = np.clip(np.linalg.pinv(P.layout.b_matrix(delta0)) @ tau, P.u_min, P.u_max)
        bad += not _agrees(allocation_cost(P, u, delta0, tau, delta0), j_ref)
    assert bad / N_CASES > 0.5  # fails AGREE far more often than the 2 % the QP is allowed (measured: 97 %)
    # and an under-converged QP (two linearisations, measured AGREE 69 %) fails it too
    short = QPAllocator(P, max_iter=2)
    agree = np.mean([_agrees(_solve(short, *case)[3], j_ref) for case, j_ref in zip(_cases(), slsqp_costs)])
    assert agree < 0.98


def test_bounds_hold_for_infeasible_commands_and_slack_is_left():
    qp = QPAllocator(P)
    for delta0, u0, tau in _cases(n=150, seed=2, scale=4.0):  # often far outside what three thrusters can do
        u, delta, s, _ = _solve(qp, delta0, u0, tau)
        _check_bounds(u, delta, delta0)
    _, _, s = QPAllocator(P).allocate(np.array([5000.0, 0.0, 0.0]))
    assert s[0] > 4000  # 3 x 250 N at most


@pytest.mark.parametrize("cls", [QPAllocator, ThrustAllocator])
@pytest.mark.parametrize("tau", [[300.0, 0.0, 0.0], [200.0, 0.0, 150.0], [-100.0, 0.0, 0.0], [100.0, 80.0, 0.0],
                                 [0.0, 200.0, 0.0], [0.0, 0.0, -300.0]])
def test_feasible_commands_are_reproduced(cls, tau):
    alloc = cls(P)
    tau = np.array(tau)
    for _ in range(40):  # the azimuth rate limit may need several calls to turn the thrusters
        delta0 = alloc.delta.copy()
        u, delta, s = alloc.allocate(tau)
        _check_bounds(u, delta, delta0)
    np.testing.assert_allclose(alloc.wrench(u, delta), tau, atol=0.5)
    assert np.linalg.norm(s) < 0.5


def test_pure_surge_is_exact_in_one_call_and_zero_is_zero():
    u, delta, s = QPAllocator(P).allocate(np.array([300.0, 0.0, 0.0]))
    np.testing.assert_allclose(u, [150.0, 150.0, 0.0], atol=0.5)
    np.testing.assert_allclose(delta, 0.0, atol=1e-6)
    assert np.linalg.norm(s) < 0.5
    u, delta, s = QPAllocator(P).allocate(np.zeros(3))
    np.testing.assert_allclose(u, 0.0, atol=1e-9)
    np.testing.assert_allclose(s, 0.0, atol=1e-9)


def test_rate_bound_binds_across_calls():
    """Pure sway needs the aft thrusters turned; at 0.05 rad a call they get there over many calls."""
    alloc = QPAllocator(P)
    turned = []
    for _ in range(25):
        delta0 = alloc.delta.copy()
        _, delta, _ = alloc.allocate(np.array([0.0, 350.0, 0.0]))
        turned.append(np.abs(delta - delta0).max())
    assert max(turned) == pytest.approx(P.d_delta_max)  # it does use the whole rate
    assert np.abs(alloc.delta[:2]).max() > 0.3  # and has turned well beyond one call's 0.05 rad


def test_box_least_squares_matches_scipy_bvls_and_a_clipped_solve_does_not():
    rng = np.random.default_rng(3)
    worst, clipped_bad = 0.0, 0
    for _ in range(300):
        A = rng.normal(size=(9, 6)) * rng.uniform(0.01, 300.0, 6)
        b = rng.normal(size=9) * 300.0
        lo = -rng.uniform(0.0, 2.0, 6)
        hi = lo + rng.uniform(0.01, 3.0, 6)
        x, ok = box_least_squares(A, b, lo, hi, rng.uniform(lo, hi))
        assert ok and np.all(x >= lo) and np.all(x <= hi)
        y = lsq_linear(A, b, bounds=(lo, hi), method="bvls", max_iter=100).x
        f = lambda z: float(np.sum((A @ z - b) ** 2))  # noqa: E731
        worst = max(worst, (f(x) - f(y)) / (1.0 + f(y)))
        c = np.clip(np.linalg.lstsq(A, b, rcond=None)[0], lo, hi)  # the wrong answer the check must catch
        clipped_bad += (f(c) - f(y)) / (1.0 + f(y)) > 1e-6
    assert worst < 1e-9
    assert clipped_bad > 100


def test_inner_bvls_gives_the_same_allocation():
    for delta0, u0, tau in _cases(n=30, seed=4):
        *_, j_fast = _solve(QPAllocator(P), delta0, u0, tau)
        *_, j_bvls = _solve(QPAllocator(P, inner="bvls"), delta0, u0, tau)
        assert j_fast == pytest.approx(j_bvls, rel=1e-6, abs=1e-6)
    # with w_u = 0 the least-squares problem may be rank deficient: scipy's BVLS is used
    assert QPAllocator(AllocationParams(w_u=0.0)).inner == "bvls"
    u, delta, s = QPAllocator(AllocationParams(w_u=0.0)).allocate(np.array([300.0, 0.0, 0.0]))
    assert np.linalg.norm(s) < 1.0


def test_modes_and_errors():
    assert ALLOCATION_MODES == ("qp", "slsqp", "direct")
    assert USVParams().allocation == "qp"  # the reproduction default: the paper's action meaning (Eq. 2)
    assert isinstance(make_allocator("qp"), QPAllocator)
    assert isinstance(make_allocator("slsqp"), ThrustAllocator)
    assert make_allocator("direct") is None
    with pytest.raises(ValueError, match="allocation"):
        make_allocator("pinv")
    with pytest.raises(ValueError, match="allocation"):
        USVParams(allocation="pinv")
    with pytest.raises(ValueError, match="finite"):
        QPAllocator().allocate(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="max_iter"):
        QPAllocator(max_iter=0)
    with pytest.raises(ValueError, match="inner"):
        QPAllocator(inner="magic")
    with pytest.raises(TypeError, match="AllocationParams"):
        QPAllocator({"q": 1.0})


def test_env_action_is_the_allocated_wrench():
    """With "qp" the env applies B(delta) u of the allocation: the command when it is feasible."""
    env = USVEnv(USVParams(scenario="CA1"))
    env.reset(seed=0)
    for a in ([0.5, 0.0, 0.0], [0.5, 0.2, -0.1], [-0.2, 0.0, 0.3]):
        for _ in range(20):  # let the azimuths settle (rate bound)
            _, _, term, trunc, info = env.step(np.array(a))
            assert not (term or trunc)
        np.testing.assert_allclose(env.last_thrust, np.array(a) * TAU_MAX, atol=1.0)
        np.testing.assert_allclose(P.layout.b_matrix(info["azimuth"]) @ info["thrust"], env.last_thrust)


# ------------------------------------------------------------------------- the compiled copy (envs/usv/_allocation_fast.py)
#: how far the compiled allocator may be from the NumPy reference in one call. Measured on 3 x 1000 random
#: commands (two in the action box, one at 1.5x it, random previous states; 2-core AMD EPYC, 22 Dec 2026): at most
#: 1.4e-8 N and 3.0e-10 rad, the same number of linearisation steps on every call, 449 of them bit-equal. The bound
#: is 70x / 30x that; a solver that stops one linearisation early misses it by orders of magnitude (below).
COMPILED_ATOL_U, COMPILED_ATOL_DELTA = 1e-6, 1e-8


def _compiled_vs_reference(fast: QPAllocator, n: int = 500):
    ref = QPAllocator(P, compiled=False)
    du, dd, ds, steps_differ = [], [], [], 0
    for seed, scale in ((10, 1.0), (11, 1.5)):
        for delta0, u0, tau in _cases(n=n, seed=seed, scale=scale):
            u_f, d_f, s_f, _ = _solve(fast, delta0, u0, tau)
            u_r, d_r, s_r, _ = _solve(ref, delta0, u0, tau)
            _check_bounds(u_f, d_f, delta0)
            ds.append(np.abs(s_f - s_r).max())
            du.append(np.abs(u_f - u_r).max())
            dd.append(np.abs(d_f - d_r).max())
            steps_differ += fast.last_iterations != ref.last_iterations or fast.last_success != ref.last_success
    return np.array(du), np.array(dd), np.array(ds), steps_differ


def test_compiled_allocator_is_the_reference_to_rounding():
    """The env's allocator (compiled, the default) against the NumPy loop it copies, on 2 x 500 commands."""
    fast = QPAllocator(P)
    assert fast.compiled
    du, dd, ds, steps_differ = _compiled_vs_reference(fast)
    assert du.max() <= COMPILED_ATOL_U and dd.max() <= COMPILED_ATOL_DELTA, (du.max(), dd.max())
    assert ds.max() <= 1e-5  # the slack s = tau - B(delta) u left to the hull
    assert steps_differ <= 5  # a stopping test on the edge may flip on another CPU; none did here
    assert fast.fallbacks == 0


def test_compiled_comparison_rejects_a_solver_that_stops_early():
    """A plausible wrong copy: one linearisation step per call (max_iter=1) instead of iterating to the tolerance."""
    du, dd, ds, _ = _compiled_vs_reference(QPAllocator(P, max_iter=1), n=100)
    assert (du > COMPILED_ATOL_U).mean() > 0.2 and du.max() > 1000 * COMPILED_ATOL_U, (du > COMPILED_ATOL_U).mean()
    assert ds.max() > 1.0  # a wrench error the hull feels


def test_compiled_call_that_does_not_converge_is_rerun_by_the_reference(monkeypatch):
    from navlab.envs.usv import _allocation_fast

    real = _allocation_fast.qp_allocate
    monkeypatch.setattr(_allocation_fast, "qp_allocate", lambda *a: (*real(*a)[:5], False))
    fast, ref = QPAllocator(P), QPAllocator(P, compiled=False)
    delta0, u0, tau = _cases(n=1, seed=12)[0]
    u_f, d_f, _, j_f = _solve(fast, delta0, u0, tau)
    u_r, d_r, _, j_r = _solve(ref, delta0, u0, tau)
    assert fast.fallbacks == 1 and np.array_equal(u_f, u_r) and np.array_equal(d_f, d_r)


def test_env_episode_with_the_compiled_allocator_follows_the_reference():
    """Along 300 env steps (wind on) the two float paths stay together: the pose to 1e-6 m and rad."""
    poses = []
    for compiled in (True, False):
        env = USVEnv(USVParams(scenario="CA1", disturbance=True))
        env.allocator.compiled = compiled
        env.reset(seed=3)
        rng = np.random.default_rng(3)
        for _ in range(300):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 3))
            if term or trunc:
                break
        poses.append(np.array([*env.hull.position, env.hull.angle]))
    np.testing.assert_allclose(poses[0], poses[1], atol=1e-6)
