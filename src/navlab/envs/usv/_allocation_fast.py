"""Compiled (numba) step of :class:`~navlab.envs.usv.allocation.QPAllocator`: the same algorithm, one call.

:meth:`QPAllocator._solve` with ``inner="active_set"`` is the reference: Gauss-Newton in delta with
backtracking, each step a 9 x 6 bounded least-squares problem solved by
:func:`~navlab.envs.usv.allocation.box_least_squares`. In Python that is ~40 small NumPy calls per linear
solve, and most of a ch04 env step. :func:`qp_solve` runs the identical loop (the same iterate, step,
backtracking, stopping rule and active-set moves) compiled, with the 6 x 6 normal equations of the free
variables solved by a Cholesky factorisation instead of LAPACK's LU (``numpy.linalg.solve``).

It is therefore a different *float path*, not a different method: the minimiser is the same to rounding
(measured on 3 x 1000 random commands from random previous azimuths and thrusts: within 1.4e-8 N and 3e-10 rad
of the reference, with the same number of linearisation steps on every call; tests/test_usv_allocation.py holds
2 x 500 of them to 1e-6 N and 1e-8 rad), and like
a CPU with other kernels its last bits can grow along an episode near an obstacle. docs/ch04.md gives the
measured spread against the shipped evaluation cache (within ``ch04.CACHE_TOLERANCE``).

Where the active set does not converge in ``max_inner`` moves (the degenerate case), :func:`qp_solve` says so
and :class:`QPAllocator` reruns the call with the reference (which then asks SciPy's BVLS), so no answer
differs in kind. No ``fastmath`` (no fused multiply-add, no reassociation). Imported lazily (numba's import
and first compilation on first use; compiled code is cached in ``__pycache__``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_JIT = dict(cache=True, error_model="numpy", nogil=True)


@njit(**_JIT)
def _model(z, tau, delta0, alpha, x, y, q, w_u, omega, B, dB):
    """J at z = (u, delta); writes B(delta) and dB/d delta (3 x 3) into ``B`` and ``dB``."""
    cost_u = 0.0
    cost_d = 0.0
    for i in range(3):
        a = alpha[i] + z[3 + i]
        c = np.cos(a)
        s = np.sin(a)
        B[0, i] = c
        B[1, i] = s
        B[2, i] = x[i] * s - y[i] * c
        dB[0, i] = -s
        dB[1, i] = c
        dB[2, i] = x[i] * c + y[i] * s
        cost_u += z[i] * z[i]
        dd = z[3 + i] - delta0[i]
        cost_d += dd * dd
    cost_r = 0.0
    for k in range(3):
        r = tau[k] - (B[k, 0] * z[0] + B[k, 1] * z[1] + B[k, 2] * z[2])
        cost_r += r * r
    return w_u * cost_u + q * cost_r + omega * cost_d


@njit(**_JIT)
def _solve_free(H, c, z, free, out):
    """out[free] = H[free, free]^-1 (c[free] - H[free, fixed] z[fixed]) by Cholesky (H is SPD here)."""
    n = H.shape[0]
    idx = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if free[i]:
            idx[m] = i
            m += 1
    rhs = np.empty(m)
    L = np.zeros((m, m))
    for a in range(m):
        i = idx[a]
        v = c[i]
        for j in range(n):
            if not free[j]:
                v -= H[i, j] * z[j]
        rhs[a] = v
    for a in range(m):
        for b in range(a + 1):
            s = H[idx[a], idx[b]]
            for k in range(b):
                s -= L[a, k] * L[b, k]
            if a == b:
                if s <= 0.0:
                    return False
                L[a, a] = np.sqrt(s)
            else:
                L[a, b] = s / L[b, b]
    for a in range(m):  # L y = rhs
        s = rhs[a]
        for k in range(a):
            s -= L[a, k] * rhs[k]
        rhs[a] = s / L[a, a]
    for a in range(m - 1, -1, -1):  # L^T x = y
        s = rhs[a]
        for k in range(a + 1, m):
            s -= L[k, a] * rhs[k]
        rhs[a] = s / L[a, a]
    for a in range(m):
        out[idx[a]] = rhs[a]
    return True


@njit(**_JIT)
def _box_least_squares(A, b, lo, hi, z0, max_iter):
    """:func:`navlab.envs.usv.allocation.box_least_squares`, step for step. Returns (z, converged)."""
    n = A.shape[1]
    H = A.T @ A
    c = A.T @ b
    z = np.minimum(np.maximum(z0, lo), hi)
    fixed = (z <= lo) | (z >= hi)
    scale = 1e-10 * (1.0 + np.abs(c).max())
    zt = np.empty(n)
    for _ in range(max_iter):
        free = ~fixed
        zt[:] = z
        if free.any():
            if not _solve_free(H, c, z, free, zt):
                return z, False
        k_best = -1
        room_best = np.inf
        d_best = 0.0
        for i in range(n):  # the first variable outside the box along z -> zt (lowest index on a tie)
            if zt[i] < lo[i] or zt[i] > hi[i]:
                d = zt[i] - z[i]
                room = ((lo[i] - z[i]) if d < 0 else (hi[i] - z[i])) / d
                if room < room_best:
                    room_best, k_best, d_best = room, i, d
        if k_best >= 0:  # step towards zt as far as the box allows, hold the variable that hits a bound
            t = min(1.0, max(0.0, room_best))
            for i in range(n):
                z[i] = min(max(z[i] + t * (zt[i] - z[i]), lo[i]), hi[i])
            z[k_best] = lo[k_best] if d_best < 0 else hi[k_best]
            fixed[k_best] = True
            continue
        z[:] = zt
        g = H @ z - c
        j_best = 0
        w_best = -np.inf
        for i in range(n):
            if free[i]:
                w = 0.0
            elif z[i] <= lo[i]:
                w = -g[i]
            elif z[i] >= hi[i]:
                w = g[i]
            else:
                w = 0.0
            if w > w_best:
                w_best, j_best = w, i
        if w_best <= scale:
            return z, True
        fixed[j_best] = False
    return z, False


@njit(**_JIT)
def qp_solve(tau, z, lo, hi, delta0, alpha, x, y, q, w_u, omega, max_iter, tol, atol, max_inner):
    """:meth:`QPAllocator._solve` (inner ``"active_set"``) compiled.

    Args:
        tau: wrench (3,); z: warm start [u, delta] (6,); lo, hi: box (6,); delta0: previous azimuths (3,);
        alpha, x, y: the thruster layout (3,) each; q, w_u, omega: the weights of J; max_iter, tol, atol: the
        outer loop's limits; max_inner: the active-set limit.

    Returns:
        ``(z, success, iterations, ok)``: ``ok`` is False where an inner solve did not converge (the caller
        reruns the reference, which asks SciPy's BVLS there).
    """
    sq, sw, so = np.sqrt(q), np.sqrt(w_u), np.sqrt(omega)
    A = np.zeros((9, 6))
    b = np.zeros(9)
    for i in range(3):
        A[3 + i, i] = sw
        A[6 + i, 3 + i] = so
        b[6 + i] = so * delta0[i]
    B = np.empty((3, 3))
    dB = np.empty((3, 3))
    Bc = np.empty((3, 3))
    dBc = np.empty((3, 3))
    G = np.empty((3, 3))
    z = z.copy()
    cost = _model(z, tau, delta0, alpha, x, y, q, w_u, omega, B, dB)
    it = 0
    for it in range(1, max_iter + 1):
        for k in range(3):
            for i in range(3):
                G[k, i] = dB[k, i] * z[i]
                A[k, i] = sq * B[k, i]
                A[k, 3 + i] = sq * G[k, i]
        for k in range(3):
            b[k] = sq * (tau[k] + (G[k, 0] * z[3] + G[k, 1] * z[4] + G[k, 2] * z[5]))
        sol, converged = _box_least_squares(A, b, lo, hi, z, max_inner)
        if not converged:
            return z, False, it, False
        step = np.minimum(np.maximum(sol, lo), hi) - z
        t = 1.0
        while True:  # backtracking: J never rises
            cand = z + t * step
            new_cost = _model(cand, tau, delta0, alpha, x, y, q, w_u, omega, Bc, dBc)
            if new_cost <= cost:
                break
            t *= 0.5
            if t < 1e-3:  # no descent along the step: a stationary point
                return z, True, it, True
        drop = cost - new_cost
        moved = np.abs(t * step).max()
        z = cand
        cost = new_cost
        B[:, :] = Bc
        dB[:, :] = dBc
        if drop <= max(tol * cost, atol) or moved <= 1e-9:
            return z, True, it, True
    return z, False, it, True


@njit(**_JIT)
def qp_allocate(tau, u_prev, delta_prev, alpha, x, y, q, w_u, omega, u_min, u_max, delta_max, d_delta_max,
                max_iter, tol, atol, max_inner):
    """:meth:`QPAllocator.allocate` compiled: the box of ``_Allocator._box``, the warm start, :func:`qp_solve`,
    the hard clip and the slack. Returns ``(u, delta, s, success, iterations, ok)``; the inputs are not changed,
    so a call that is not ``ok`` can be rerun by the reference from the same state."""
    lo = np.empty(6)
    hi = np.empty(6)
    z0 = np.empty(6)
    for i in range(3):
        lo[i] = u_min
        hi[i] = u_max
        lo[3 + i] = max(-delta_max, delta_prev[i] - d_delta_max)
        hi[3 + i] = min(delta_max, delta_prev[i] + d_delta_max)
        z0[i] = min(max(u_prev[i], u_min), u_max)
        z0[3 + i] = delta_prev[i]
    z, success, iterations, ok = qp_solve(tau, z0, lo, hi, delta_prev, alpha, x, y, q, w_u, omega, max_iter, tol,
                                          atol, max_inner)
    z = np.minimum(np.maximum(z, lo), hi)  # the bounds are hard
    u = z[:3].copy()
    delta = z[3:].copy()
    s = np.empty(3)
    for k in range(3):
        s[k] = tau[k]
    for i in range(3):
        a = alpha[i] + delta[i]
        c = np.cos(a)
        sn = np.sin(a)
        s[0] -= c * u[i]
        s[1] -= sn * u[i]
        s[2] -= (x[i] * sn - y[i] * c) * u[i]
    return u, delta, s, success, iterations, ok
