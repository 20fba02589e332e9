"""AASP closed form (Eqs. 6-9) against scipy's LP solver, its tie/infeasible cases, ray mapping, SPL."""

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from navlab.agents.safersac import adaptive_bounds
from navlab.agents.safersac.aasp import (AASPInfeasibleError, adaptive_bounds_batch, map_action, ray_map,
                                         solve_aasp, zone_statistics)
from navlab.metrics import spl

WB = math.pi / 6


def lp_solve(d, rl, rr, theta=8.0, dt=0.5, vb=(0.5, 5.0), wb=WB, eps=1.0):
    """Eq. 9 written as an LP for scipy (strict inequalities hold at every vertex of this box)."""
    phi = 1.0 - d / theta if d <= theta else 0.0
    left = rl < rr
    c = np.array([phi / vb[1], phi / wb if left else 0.0, 0.0 if left else -phi / wb])  # minimise -J
    bounds = [(0.5 * vb[1], vb[1]), (-2 * wb, -wb), (wb, 2 * wb)]
    res = linprog(c, A_ub=[[1.0, 0, 0]], b_ub=[(d - eps) / dt], bounds=bounds, method="highs")
    return res, phi, left


def objective(x, d, rl, rr, theta=8.0, vb=5.0, wb=WB):
    if d > theta:
        return 0.0
    phi = 1 - d / theta
    r_psi = (-wb - x[1]) / wb if rl < rr else (x[2] - wb) / wb
    return ((vb - x[0]) / vb + r_psi) * phi


@pytest.mark.parametrize("seed", range(3))
def test_closed_form_matches_linprog_on_random_inputs(seed):
    rng = np.random.default_rng(seed)
    n_feasible = n_infeasible = 0
    for _ in range(150):
        d = float(rng.uniform(0.0, 12.0))
        rl, rr = (float(x) for x in rng.choice([0.0, 0.5, 1.0, 2.0, 3.7], size=2))
        theta = float(rng.uniform(5, 10))
        dt = float(rng.choice([0.1, 0.25, 0.5, 1.0]))
        sol = solve_aasp(d, rl, rr, theta_obs=theta, dt=dt)
        res, phi, left = lp_solve(d, rl, rr, theta=theta, dt=dt)
        if res.status == 2:  # infeasible LP
            n_infeasible += 1
            assert not sol.feasible
            continue
        n_feasible += 1
        assert res.status == 0
        # objective values agree (the LP optimum value is unique even where the argmax is not)
        assert objective(sol.as_tuple(), d, rl, rr, theta) == pytest.approx(objective(res.x, d, rl, rr, theta), abs=1e-9)
        if d < theta:
            assert sol.feasible
            # the bounds J determines agree with the LP's; the undetermined one stays at base
            assert sol.v_max == pytest.approx(res.x[0], abs=1e-9)
            if left:
                assert sol.omega_min == pytest.approx(res.x[1], abs=1e-9)
                assert sol.omega_max == pytest.approx(WB) and sol.undetermined == ("omega_max",)
            else:
                assert sol.omega_max == pytest.approx(res.x[2], abs=1e-9)
                assert sol.omega_min == pytest.approx(-WB) and sol.undetermined == ("omega_min",)
    assert n_feasible > 50 and n_infeasible > 3  # both regimes were exercised


def test_base_box_beyond_threshold_and_at_the_tie():
    assert adaptive_bounds(9.0, 1.0, 2.0, dt=0.5) == pytest.approx((5.0, -WB, WB))
    # d_min == θ_obs: φ = 0, J ≡ 0 -> every point ties, base box
    sol = solve_aasp(8.0, 1.0, 2.0, dt=0.5)
    assert sol.as_tuple() == pytest.approx((5.0, -WB, WB)) and not sol.active and sol.objective == 0.0
    assert set(sol.undetermined) == {"v_max", "omega_min", "omega_max"}


def test_fixed_rule_inside_threshold_and_density_tie():
    assert adaptive_bounds(4.0, 1.0, 2.0, dt=0.5) == pytest.approx((2.5, -2 * WB, WB))  # left freer -> ω_min
    assert adaptive_bounds(4.0, 2.0, 1.0, dt=0.5) == pytest.approx((2.5, -WB, 2 * WB))  # right freer -> ω_max
    # ρ_left == ρ_right is the paper's "otherwise" branch: ω_max is extended
    assert adaptive_bounds(4.0, 1.0, 1.0, dt=0.5) == pytest.approx((2.5, -WB, 2 * WB))
    # a plausible wrong answer (turn toward the denser side) is rejected by this rule
    assert adaptive_bounds(4.0, 1.0, 2.0, dt=0.5) != pytest.approx((2.5, -WB, 2 * WB))


def test_infeasible_case_returns_least_violating_point_or_raises():
    # (d - eps)/dt = (2 - 1)/0.5 = 2 < 2.5 = 0.5 v_base_max: no feasible point
    sol = solve_aasp(2.0, 1.0, 2.0, dt=0.5)
    assert not sol.feasible and sol.v_max == pytest.approx(2.5)
    res, _, _ = lp_solve(2.0, 1.0, 2.0, dt=0.5)
    assert res.status == 2
    with pytest.raises(AASPInfeasibleError, match="infeasible"):
        adaptive_bounds(2.0, 1.0, 2.0, dt=0.5, strict=True)
    # the boundary d = eps + 2.5 dt is feasible
    assert solve_aasp(1.0 + 2.5 * 0.5, 1.0, 2.0, dt=0.5).feasible


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="d_min"):
        adaptive_bounds(-1.0, 0, 0, dt=0.5)
    with pytest.raises(ValueError, match="dt"):
        adaptive_bounds(3.0, 0, 0, dt=0.0)
    with pytest.raises(ValueError, match="theta_obs"):
        adaptive_bounds(3.0, 0, 0, dt=0.5, theta_obs=-2)
    with pytest.raises(ValueError, match="rho"):
        adaptive_bounds(3.0, -1, 0, dt=0.5)


def test_batch_equals_scalar():
    rng = np.random.default_rng(3)
    d, rl, rr = rng.uniform(0, 12, 40), rng.integers(0, 3, 40).astype(float), rng.integers(0, 3, 40).astype(float)
    v, wmin, wmax, feas = adaptive_bounds_batch(d, rl, rr, dt=0.25)
    for i in range(40):
        assert (v[i], wmin[i], wmax[i]) == pytest.approx(adaptive_bounds(d[i], rl[i], rr[i], dt=0.25))


def test_zone_statistics():
    angles = np.linspace(-np.pi / 2, np.pi / 2, 8, endpoint=False) + np.pi / 16
    d = np.array([20, 4, 6, 20, 20, 20, 3, 20], float)  # left: 4, 6 ; right: 3
    dmin, rl, rr = zone_statistics(d, angles, threshold=8.0)
    assert dmin == 3.0
    assert rl == pytest.approx(2 / 5.0) and rr == pytest.approx(1 / 3.0)
    b = zone_statistics(np.stack([d, d[::-1]]), angles, threshold=8.0)
    assert b[1][1] == pytest.approx(rr) and b[2][1] == pytest.approx(rl)


def test_ray_map_is_the_affine_bijection_of_eq10():
    a = np.linspace(0.5, 5.0, 11)
    m = ray_map(a, 0.5, 5.0, 0.5, 2.5)
    assert m[0] == pytest.approx(0.5) and m[-1] == pytest.approx(2.5)
    assert np.allclose(np.diff(m), np.diff(m)[0])  # affine
    assert ray_map(0.0, -WB, WB, -2 * WB, WB) == pytest.approx(-WB / 2)  # centre -> centre
    assert ray_map(m, 0.5, 2.5, 0.5, 5.0) == pytest.approx(a)  # inverse map recovers a
    act = np.array([[5.0, 1.3, WB], [0.5, -2.0, -WB]])
    out = map_action(act, np.array([[2.5, -2 * WB, WB], [2.5, -WB, 2 * WB]]))
    assert out == pytest.approx(np.array([[2.5, 1.3, WB], [0.5, -2.0, -WB]]))
    torch = pytest.importorskip("torch")
    tout = map_action(torch.tensor(act), torch.tensor([[2.5, -2 * WB, WB], [2.5, -WB, 2 * WB]]))
    assert np.allclose(tout.numpy(), out)


def test_spl():
    assert spl([1, 0, 1], [10, 10, 10], [10, 5, 20]) == pytest.approx((1 + 0 + 0.5) / 3)
    assert spl([1], [10], [8]) == pytest.approx(1.0)  # p < l is capped at 1
    assert math.isnan(spl([], [], []))
    with pytest.raises(ValueError, match="equal lengths"):
        spl([1, 0], [1], [1])
    with pytest.raises(ValueError, match="0/1"):
        spl([0.5], [1], [1])
    with pytest.raises(ValueError, match="shortest"):
        spl([1], [0], [1])
