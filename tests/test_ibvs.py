"""Classic IBVS (ch05): interaction matrix against finite differences, the control law, convergence."""

import numpy as np
import pytest

from navlab.agents.ibvs import VehicleIBVS, classic_ibvs, desired_corners, interaction_matrix
from navlab.envs.servo import ServoParams, pixels_to_normalised, project_corners, roi_error, zoh_step


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _fd_matrix(points_cam, h=1e-6):
    """Central finite difference of the projection of static points under each unit camera twist."""
    cols = []
    for k in range(6):
        tw = np.zeros(6)
        tw[k] = 1.0
        v, w = tw[:3], tw[3:]

        def proj(t):
            # a camera moving with twist (v, w) sees a static point as P' = P - t (v + w x P) (first order),
            # exact to O(t^2) which the central difference cancels
            p = points_cam - t * (v + points_cam @ _skew(w).T)
            return (p[:, :2] / p[:, 2:3]).reshape(-1)

        cols.append((proj(h) - proj(-h)) / (2 * h))
    return np.stack(cols, axis=1)


def _points(seed=0, n=4):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-0.5, 0.5, n), rng.uniform(0.5, 2.0, n)])


def test_interaction_matrix_matches_finite_difference():
    for seed in range(5):
        pc = _points(seed)
        xy, z = pc[:, :2] / pc[:, 2:3], pc[:, 2]
        L = interaction_matrix(xy, z)
        assert L.shape == (8, 6)
        np.testing.assert_allclose(L, _fd_matrix(pc), atol=1e-6)


def test_finite_difference_check_rejects_plausible_wrong_matrices():
    pc = _points(1)
    xy, z = pc[:, :2] / pc[:, 2:3], pc[:, 2]
    fd = _fd_matrix(pc)
    good = interaction_matrix(xy, z)
    wrong_sign = good.copy()
    wrong_sign[:, 3:] *= -1  # rotation columns with the opposite convention
    swapped = good.copy()
    swapped[0::2], swapped[1::2] = good[1::2].copy(), good[0::2].copy()  # rows of x and y swapped
    for bad in (wrong_sign, swapped):
        assert np.max(np.abs(bad - fd)) > 1e-2


def test_classic_ibvs_modes_and_paper_formula_quarters_gain():
    pc = _points(2)
    s, z = pc[:, :2] / pc[:, 2:3], pc[:, 2]
    s_star = s + 0.05
    v_mean = classic_ibvs(s, s_star, z, gain=0.75, mode="MEAN")
    l_cur, l_des = interaction_matrix(s, z), interaction_matrix(s_star, z)
    np.testing.assert_allclose(v_mean, -0.75 * np.linalg.pinv(0.5 * (l_cur + l_des)) @ (s - s_star).ravel())
    literal = -0.75 * 0.5 * np.linalg.pinv(l_cur + l_des) @ (s - s_star).ravel()  # ½ (L + L*)⁺ read literally
    np.testing.assert_allclose(literal, v_mean / 4)
    np.testing.assert_allclose(classic_ibvs(s, s_star, z, mode="current"), -0.75 * np.linalg.pinv(l_cur) @ (s - s_star).ravel())
    np.testing.assert_allclose(classic_ibvs(s, s_star, z, mode="desired"), -0.75 * np.linalg.pinv(l_des) @ (s - s_star).ravel())
    assert np.allclose(classic_ibvs(s, s, z), 0)


def test_classic_ibvs_six_dof_gives_exponential_decay_rate():
    pc = _points(3)
    s, z = pc[:, :2] / pc[:, 2:3], pc[:, 2]
    L = interaction_matrix(s, z)
    e = L @ np.array([0.1, -0.05, 0.02, 0.01, 0.03, -0.02])  # an error the camera can produce
    v = classic_ibvs(s, s - e.reshape(4, 2), z, gain=0.75, mode="current")
    np.testing.assert_allclose(L @ v, -0.75 * e, atol=1e-10)  # ė = L v = -λ e


def test_classic_ibvs_rejects_bad_input():
    s = np.zeros((4, 2))
    with pytest.raises(ValueError, match="mode"):
        classic_ibvs(s, s, np.ones(4), mode="average")
    with pytest.raises(ValueError, match="depths"):
        classic_ibvs(s, s, -np.ones(4))
    with pytest.raises(ValueError, match="shape"):
        interaction_matrix(np.zeros((4, 3)), np.ones(4))
    with pytest.raises(ValueError, match="gain"):
        classic_ibvs(s, s, np.ones(4), gain=0)
    with pytest.raises(ValueError, match="dofs"):
        classic_ibvs(s, s, np.ones(4), dofs=(0, 7))


def test_noiseless_vehicle_ibvs_converges_exponentially():
    """Without lag and noise, e_k = e_0 (1 - λ dt)^k exactly (translation-only, current L)."""
    p = ServoParams(tau=1e-9)
    ctl = VehicleIBVS(p, gain=0.75, mode="current")
    pos, vel = np.array([[0.3, -0.2]]), np.zeros((1, 2))
    e0 = roi_error(project_corners(pos, np.zeros((1, 2)), p), p.camera)[0]
    errs = []
    for _ in range(60):
        u = ctl(project_corners(pos, np.zeros((1, 2)), p))
        assert np.all(np.abs(u) <= p.v_max)  # small start: no saturation
        pos, vel = zoh_step(pos, vel, u, p.dt, p.tau)
        errs.append(roi_error(project_corners(pos, np.zeros((1, 2)), p), p.camera)[0])
    k = np.arange(1, 61)[:, None]
    np.testing.assert_allclose(np.array(errs), e0 * (1 - 0.75 * p.dt) ** k, rtol=1e-6, atol=1e-12)
    # a controller with the camera's y axis not flipped to the world would diverge instead
    assert np.abs(errs[-1]).max() < 0.2 * np.abs(e0).max()


def test_vehicle_ibvs_moves_towards_the_bucket():
    p = ServoParams()
    ctl = VehicleIBVS(p)
    u = ctl(project_corners(np.array([[-0.4, 0.3]]), np.zeros((1, 2)), p))[0]
    assert u[0] > 0 and u[1] < 0  # bucket at +x, -y relative to the vehicle
    np.testing.assert_allclose(pixels_to_normalised(desired_corners(p), p.camera).mean(0), 0, atol=1e-12)
