"""Thrust allocation of the WAM-V in T1 configuration (§2.1, Eq. 1, Table A1).

The agent asks for a body-frame wrench tau = [X, Y, N] (N, N, N·m; Eq. 2). Three azimuth thrusters
K1, K2 (aft, port and starboard) and K3 (a lateral thruster ahead of midships) produce it. Thruster
``i`` sits at ``(x_i, y_i)`` in the body frame (x forward, y to port), points at
``alpha_i + delta_i`` and pushes with ``u_i`` newtons, so

    B(delta) u = sum_i u_i [cos(a_i), sin(a_i), x_i sin(a_i) - y_i cos(a_i)],  a_i = alpha_i + delta_i.

Eq. 1 minimises  J = sum_i W_i(u_i) + s^T Q s + (delta - delta0)^T Omega (delta - delta0)
subject to s = tau - B(delta) u and the bounds of Table A1 on u, delta and delta - delta0.
We substitute the equality constraint into the cost (s is eliminated, the problem is the same) and
intersect the two box constraints on delta, so the problem has box bounds only. The power cost
W_i(u_i) = w_u u_i^2 is our choice (the paper does not give W_i). :func:`allocation_cost` is J.

Two solvers of this same problem, both warm-started from the previous call's solution:

* :class:`ThrustAllocator` (``USVParams(allocation="slsqp")``): SciPy's SLSQP, as the paper solves
  it; ~2.6 ms a call, so the env steps ~10x slower than with direct thruster commands.
* :class:`QPAllocator` (``allocation="qp"``, the env's default): sequential linearisation in delta
  (Gauss-Newton with backtracking). Every term of J is a squared residual, r(u, delta) =
  [sqrt(Q)(tau - B(delta)u); sqrt(w_u) u; sqrt(Omega)(delta - delta0)]. Around the iterate
  (u_k, delta_k) the wrench is linearised, B(delta)u ~ B(delta_k)u + dB/d delta(delta_k) diag(u_k)
  (delta - delta_k) (exact in u), which makes each step a 9 x 6 *bounded linear least-squares*
  problem with the same box bounds, a strictly convex QP (w_u, Omega > 0) solved exactly by
  :func:`box_least_squares`, a small primal active-set method. A step that does not lower the true
  J is halved, so J never rises; it stops when J falls by less than max(1e-4 J, 1e-3 N^2) in a step
  (about 4 steps per call on average, at most ``max_iter`` = 30).

Why this design. The rate bound |delta - delta0| <= 0.05 rad keeps the linearisation error small
(about u 0.05^2 / 2 < 0.4 N), so a few linear solves from the warm start reach SLSQP's minimum
(tests/test_usv_allocation.py: on 2 x 1000 random commands from random previous azimuths and
thrusts, J_qp <= 1.01 J_slsqp + 0.05 N^2 on 99.5 % and 99.8 %; both are local methods on a
non-convex J, and where their minima differ the QP's is the lower one far more often: lower by
> 1 % on 13.6 %, higher by > 1 % on 0.6 % and 0.2 %, at most 7 % higher). The inner QP is
hand-written rather than ``scipy.optimize.lsq_linear``: at 9 x 6, lsq_linear's BVLS spends ~0.2 ms
a solve on input handling (with it a call cost about twice as much, measured on this machine), and
with its default ``max_iter`` (= the number of variables) it stops early on some of these problems
at a worse point (status 0). :func:`box_least_squares` is checked against
lsq_linear (BVLS with ``max_iter=100``) in the tests, and ``inner="bvls"`` (also the fallback when
w_u or Omega is 0 and the problem may be rank deficient) uses SciPy's.

Compiled. The NumPy loop of :meth:`QPAllocator._solve` reads as the method; the env runs its compiled copy
(:mod:`navlab.envs.usv._allocation_fast`, numba: the same iterate, backtracking, stopping rule and
active-set moves, one call per allocation; ``compiled=True``, the default). A call costs ~15 µs instead of
~1 ms, and a ch04 env step about a third of what it did (bench_ch04.py prints both). It is a float path of
its own, as another CPU is: tests/test_usv_allocation.py holds it to the reference within 1e-6 N and 1e-8 rad
per call, and docs/ch04.md gives its spread against the shipped evaluation cache (smaller than MKL's).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import lsq_linear, minimize

from navlab.envs import _validate as check

#: The allocation modes of ``USVParams.allocation``: Eq. 1 solved by the QP (default) or SLSQP, or none.
ALLOCATION_MODES: tuple[str, ...] = ("qp", "slsqp", "direct")


@dataclass(frozen=True)
class ThrusterLayout:
    """Where the three thrusters sit and point (body frame, metres and radians).

    The positions follow VRX's WAM-V (aft thrusters 2.37 m behind the centre, 1.03 m either side);
    the lateral K3 at x = +0.5 m is our choice for the T1 configuration of Fig. 2.
    """

    x: tuple[float, float, float] = (-2.37, -2.37, 0.5)
    y: tuple[float, float, float] = (1.03, -1.03, 0.0)
    alpha: tuple[float, float, float] = (0.0, 0.0, np.pi / 2)

    def __post_init__(self) -> None:
        for name in ("x", "y", "alpha"):
            check.set_field(self, name, check.numbers("ThrusterLayout", name, getattr(self, name), 3))

    def b_matrix(self, delta: np.ndarray) -> np.ndarray:
        """B(delta), shape (3, 3): column i is the wrench of one newton from thruster i."""
        a = np.asarray(self.alpha) + np.asarray(delta, dtype=float)
        c, s = np.cos(a), np.sin(a)
        x, y = np.asarray(self.x), np.asarray(self.y)
        return np.stack([c, s, x * s - y * c])

    def b_and_db(self, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """B(delta) and dB/d delta (column i differentiated by delta_i), each shape (3, 3)."""
        a = np.asarray(self.alpha) + np.asarray(delta, dtype=float)
        c, s = np.cos(a), np.sin(a)
        x, y = np.asarray(self.x), np.asarray(self.y)
        return np.stack([c, s, x * s - y * c]), np.stack([-s, c, x * c + y * s])


@dataclass(frozen=True)
class AllocationParams:
    """Table A1 (Q, Omega, u and delta bounds) plus the power weight w_u we chose."""

    q: float = 1.0  # Q_ii
    omega: float = 0.001  # Omega_ii
    u_max: float = 250.0  # N
    u_min: float = -100.0  # N
    delta_max: float = np.pi / 4  # rad, |delta| <= delta_max
    d_delta_max: float = 0.05  # rad per allocation call, |delta - delta0| <= d_delta_max
    w_u: float = 1e-4  # W_i(u) = w_u u^2 (not given in the paper)
    layout: ThrusterLayout = field(default_factory=ThrusterLayout)

    def __post_init__(self) -> None:
        o = "AllocationParams"
        for name in ("q", "omega", "w_u"):
            check.number(o, name, getattr(self, name), low=0.0)
        check.number(o, "u_max", self.u_max, low=0.0, low_open=True)
        check.number(o, "u_min", self.u_min, high=0.0)
        check.number(o, "delta_max", self.delta_max, low=0.0, high=np.pi)
        check.number(o, "d_delta_max", self.d_delta_max, low=0.0, low_open=True)
        if not isinstance(self.layout, ThrusterLayout):
            raise TypeError(f"{o}.layout must be a ThrusterLayout, got {type(self.layout).__name__}")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["layout"] = {k: list(v) for k, v in d["layout"].items()}
        return d


def allocation_cost(params: AllocationParams, u: np.ndarray, delta: np.ndarray, tau: np.ndarray,
                    delta0: np.ndarray) -> float:
    """J of Eq. 1 with s = tau - B(delta) u substituted: w_u |u|^2 + Q |s|^2 + Omega |delta - delta0|^2.

    Args:
        params: the allocation parameters (Table A1 and w_u).
        u: thrusts (N), shape (3,); delta: azimuths (rad), shape (3,); tau: wrench [X, Y, N], shape (3,);
        delta0: the previous call's azimuths (rad), shape (3,).
    """
    u, delta = np.asarray(u, dtype=float), np.asarray(delta, dtype=float)
    s = np.asarray(tau, dtype=float) - params.layout.b_matrix(delta) @ u
    dd = delta - np.asarray(delta0, dtype=float)
    return float(params.w_u * u @ u + params.q * s @ s + params.omega * dd @ dd)


class _Allocator(ABC):
    """State (last u, delta) and bounds shared by the two solvers of Eq. 1."""

    def __init__(self, params: AllocationParams | None = None) -> None:
        if params is not None and not isinstance(params, AllocationParams):
            raise TypeError(f"params must be an AllocationParams, got {type(params).__name__}")
        self.params = params or AllocationParams()
        self.reset()

    def reset(self) -> None:
        """Thrusters at rest and straight (delta = 0)."""
        self.u = np.zeros(3)
        self.delta = np.zeros(3)
        self.last_success = True
        self.last_iterations = 0

    def bounds(self) -> list[tuple[float, float]]:
        """Box bounds on (u, delta): Table A1's u limits; delta limits intersected with the rate limit."""
        lo, hi = self._box()
        return list(zip(lo.tolist(), hi.tolist()))

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        lo_d = np.maximum(-p.delta_max, self.delta - p.d_delta_max)
        hi_d = np.minimum(p.delta_max, self.delta + p.d_delta_max)
        return np.concatenate([np.full(3, p.u_min), lo_d]), np.concatenate([np.full(3, p.u_max), hi_d])

    def cost(self, u: np.ndarray, delta: np.ndarray, tau: np.ndarray, delta0: np.ndarray) -> float:
        """J of Eq. 1 (:func:`allocation_cost`) with this allocator's parameters."""
        return allocation_cost(self.params, u, delta, tau, delta0)

    @staticmethod
    def _check_tau(tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, dtype=float).reshape(3)
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"tau must be finite, got {tau}")
        return tau

    @abstractmethod
    def _solve(self, tau: np.ndarray, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               delta0: np.ndarray) -> np.ndarray:
        """The solver's step: z = [u, delta] (6,) for ``tau`` from the warm start ``z0`` within [lo, hi]."""

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Thrust ``u`` (N, shape 3), azimuths ``delta`` (rad, shape 3) and slack ``s`` for ``tau``.

        Args:
            tau: desired body-frame wrench [X (N), Y (N), N (N·m)], shape (3,).

        The solution becomes the warm start and ``delta0`` of the next call.
        """
        tau = self._check_tau(tau)
        delta0 = self.delta.copy()
        lo, hi = self._box()
        z0 = np.concatenate([np.clip(self.u, self.params.u_min, self.params.u_max), delta0])
        z = np.clip(self._solve(tau, z0, lo, hi, delta0), lo, hi)  # the bounds are hard
        self.u, self.delta = z[:3].copy(), z[3:].copy()
        s = tau - self.params.layout.b_matrix(self.delta) @ self.u
        return self.u.copy(), self.delta.copy(), s

    def wrench(self, u: np.ndarray | None = None, delta: np.ndarray | None = None) -> np.ndarray:
        """B(delta) u: the wrench the thrusters actually produce."""
        u = self.u if u is None else np.asarray(u, dtype=float)
        delta = self.delta if delta is None else np.asarray(delta, dtype=float)
        return self.params.layout.b_matrix(delta) @ u


class ThrustAllocator(_Allocator):
    """Solve Eq. 1 with SciPy's SLSQP (the paper's solver), warm-started from the last solution.

    >>> alloc = ThrustAllocator()
    >>> u, delta, s = alloc.allocate(np.array([300.0, 0.0, 0.0]))
    """

    def _cost(self, z: np.ndarray, tau: np.ndarray, delta0: np.ndarray) -> tuple[float, np.ndarray]:
        p = self.params
        u, d = z[:3], z[3:]
        B, dB = p.layout.b_and_db(d)
        s = tau - B @ u  # slack of Eq. 1
        dd = d - delta0
        cost = p.w_u * u @ u + p.q * s @ s + p.omega * dd @ dd
        # gradients: d s / d u = -B ; d s / d delta_i = -u_i dB[:, i]/d delta_i
        g_u = 2 * p.w_u * u - 2 * p.q * (B.T @ s)
        g_d = -2 * p.q * u * (dB.T @ s) + 2 * p.omega * dd
        return float(cost), np.concatenate([g_u, g_d])

    def _solve(self, tau, z0, lo, hi, delta0):
        res = minimize(self._cost, z0, args=(tau, delta0), jac=True, method="SLSQP",
                       bounds=list(zip(lo.tolist(), hi.tolist())), options={"maxiter": 50, "ftol": 1e-9})
        self.last_success = bool(res.success)
        self.last_iterations = int(res.nit)
        return res.x


def box_least_squares(A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                      z0: np.ndarray | None = None, max_iter: int = 50) -> tuple[np.ndarray, bool]:
    """min |A z - b|^2 subject to lo <= z <= hi, by a primal active-set method on the normal equations.

    For the small, well-posed problems of :class:`QPAllocator` (A of full column rank, n = 6); it
    gives the same minimiser as ``scipy.optimize.lsq_linear(A, b, (lo, hi), method="bvls",
    max_iter=100)`` (the tests check it) at a fraction of the cost per call. Variables start at the clipped ``z0`` (warm
    start); those sitting on a bound are held there; the free ones are solved for; a solve that
    leaves the box steps to the first bound it meets and holds that variable; at a solution inside
    the box the held variable whose gradient points most into the box is released. The cost never
    rises, and in the non-degenerate case strictly falls, so active sets do not repeat; ``max_iter``
    guards the degenerate case (``converged=False``, and :class:`QPAllocator` then asks SciPy's BVLS).

    Args:
        A: (m, n) with full column rank; b: (m,); lo, hi: (n,) with lo <= hi; z0: (n,) start.

    Returns:
        ``(z, converged)``: the minimiser, shape (n,), and whether the KKT conditions were met
        within ``max_iter`` steps.
    """
    H = A.T @ A
    c = A.T @ b
    z = np.clip(lo if z0 is None else z0, lo, hi)
    fixed = (z <= lo) | (z >= hi)
    scale = 1e-10 * (1.0 + np.abs(c).max())
    for _ in range(max_iter):
        free = ~fixed
        zt = z.copy()
        if free.any():
            Hf = H[free]
            zt[free] = np.linalg.solve(Hf[:, free], c[free] - Hf[:, fixed] @ z[fixed])
        out = np.flatnonzero((zt < lo) | (zt > hi))  # only free variables can be outside
        if out.size:  # step towards zt as far as the box allows, hold the variable that hits a bound
            d = zt - z
            dk = d[out]
            room = np.where(dk < 0, lo[out] - z[out], hi[out] - z[out]) / dk
            k = int(np.argmin(room))
            j = int(out[k])
            z = np.clip(z + min(1.0, max(0.0, float(room[k]))) * d, lo, hi)
            z[j] = lo[j] if dk[k] < 0 else hi[j]
            fixed[j] = True
            continue
        z = zt
        g = H @ z - c  # KKT: g >= 0 where held at lo, g <= 0 where held at hi
        wrong = np.where(z <= lo, -g, np.where(z >= hi, g, 0.0))
        wrong[free] = 0.0
        j = int(np.argmax(wrong))
        if wrong[j] <= scale:
            return z, True
        fixed[j] = False
    return z, False


class QPAllocator(_Allocator):
    """Solve Eq. 1 by sequential bounded least squares (see the module docstring), warm-started.

    Args:
        params: Table A1 and w_u (:class:`AllocationParams`).
        max_iter: most linearisation steps per call (each one bounded least-squares solve of 9 x 6).
        tol, atol: stop when J falls by less than ``max(tol * J, atol)`` in a step (J is in N^2: atol =
            1e-3 is a wrench error of ~0.03 N), or when a step moves nothing by more than 1e-9.
        inner: the bounded least-squares solver: ``"active_set"`` (:func:`box_least_squares`, fast)
            or ``"bvls"`` (``scipy.optimize.lsq_linear``; used anyway when w_u or Omega is 0, where
            the problem may be rank deficient).
        compiled: with ``inner="active_set"``, run each call through the compiled copy of this loop
            (:func:`navlab.envs.usv._allocation_fast.qp_allocate`, numba: the same steps, ~15 µs a call instead of ~1 ms)
            instead of the NumPy reference below; ``False`` keeps the reference (tests, benchmarks).

    >>> alloc = QPAllocator()
    >>> u, delta, s = alloc.allocate(np.array([300.0, 0.0, 0.0]))
    """

    def __init__(self, params: AllocationParams | None = None, *, max_iter: int = 30, tol: float = 1e-4,
                 atol: float = 1e-3, inner: str = "active_set", compiled: bool = True) -> None:
        check.integer("QPAllocator", "max_iter", max_iter, low=1)
        check.number("QPAllocator", "tol", tol, low=0.0)
        check.number("QPAllocator", "atol", atol, low=0.0)
        check.choice("QPAllocator", "inner", inner, ("active_set", "bvls"))
        self.max_iter, self.tol, self.atol = int(max_iter), float(tol), float(atol)
        super().__init__(params)
        p = self.params
        self.inner = inner if (p.w_u > 0 and p.omega > 0) else "bvls"
        self.compiled = bool(compiled)
        self.fallbacks = 0  # compiled calls rerun by the reference (an inner solve that did not converge)
        self._sq, self._sw, self._so = np.sqrt(p.q), np.sqrt(p.w_u), np.sqrt(p.omega)
        self._A = np.zeros((9, 6))  # rows: sqrt(Q) s (3), sqrt(w_u) u (3), sqrt(Omega)(delta - delta0) (3)
        self._A[3:6, 0:3] = self._sw * np.eye(3)
        self._A[6:9, 3:6] = self._so * np.eye(3)
        self._b = np.zeros(9)
        lay = p.layout
        self._alpha, self._x, self._y = np.asarray(lay.alpha), np.asarray(lay.x), np.asarray(lay.y)

    def _lsq(self, lo: np.ndarray, hi: np.ndarray, z: np.ndarray) -> np.ndarray:
        if self.inner == "active_set":
            x, ok = box_least_squares(self._A, self._b, lo, hi, z)
            if ok:
                return x
        return lsq_linear(self._A, self._b, bounds=(lo, hi), method="bvls", max_iter=100).x

    def _model(self, z: np.ndarray, tau: np.ndarray, delta0: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """J at z = (u, delta), with B(delta) and dB/d delta (reused by the next linearisation)."""
        u, d = z[:3], z[3:]
        a = self._alpha + d
        c, sn = np.cos(a), np.sin(a)
        B = np.array([c, sn, self._x * sn - self._y * c])
        dB = np.array([-sn, c, self._x * c + self._y * sn])
        r = tau - B @ u
        dd = d - delta0
        p = self.params
        return float(p.w_u * (u @ u) + p.q * (r @ r) + p.omega * (dd @ dd)), B, dB

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_Allocator.allocate`; with ``compiled``, the whole call in one compiled function."""
        if not (self.compiled and self.inner == "active_set"):
            return super().allocate(tau)
        from navlab.envs.usv._allocation_fast import qp_allocate

        tau = self._check_tau(tau)
        p = self.params
        u, delta, s, success, iterations, ok = qp_allocate(
            tau, self.u, self.delta, self._alpha, self._x, self._y, p.q, p.w_u, p.omega, p.u_min, p.u_max,
            p.delta_max, p.d_delta_max, self.max_iter, self.tol, self.atol, 50)
        if not ok:  # an inner solve did not converge: the reference, from the same state, asks SciPy's BVLS
            self.fallbacks += 1
            return super().allocate(tau)
        self.u, self.delta = u, delta
        self.last_success, self.last_iterations = bool(success), int(iterations)
        return u.copy(), delta.copy(), s

    def _solve(self, tau, z, lo, hi, delta0):
        """The NumPy loop of the module docstring (the reference of the compiled copy)."""
        A, b = self._A, self._b
        cost, B, dB = self._model(z, tau, delta0)
        b[6:9] = self._so * delta0
        self.last_success = False
        for it in range(1, self.max_iter + 1):
            G = dB * z[:3]  # d(B(delta) u)/d delta at the iterate: column i is u_i dB[:, i]
            A[0:3, 0:3] = self._sq * B
            A[0:3, 3:6] = self._sq * G
            b[0:3] = self._sq * (tau + G @ z[3:])  # B(delta)u ~ B(d_k) u + G (delta - d_k): exact in u
            step = np.clip(self._lsq(lo, hi, z), lo, hi) - z
            t = 1.0
            while True:  # backtracking: J never rises
                cand = z + t * step
                new_cost, Bc, dBc = self._model(cand, tau, delta0)
                if new_cost <= cost:
                    break
                t *= 0.5
                if t < 1e-3:  # no descent along the step: a stationary point
                    self.last_success, self.last_iterations = True, it
                    return z
            drop = cost - new_cost
            moved = float(np.abs(t * step).max())
            z, cost, B, dB = cand, new_cost, Bc, dBc
            tol = max(self.tol * cost, self.atol)
            if drop <= tol or moved <= 1e-9:
                self.last_success = True
                break
        self.last_iterations = it
        return z


def make_allocator(mode: str, params: AllocationParams | None = None) -> _Allocator | None:
    """The allocator of ``USVParams.allocation``: ``"qp"`` -> :class:`QPAllocator`, ``"slsqp"`` ->
    :class:`ThrustAllocator`, ``"direct"`` -> ``None`` (the action commands the thrusters)."""
    if mode == "qp":
        return QPAllocator(params)
    if mode == "slsqp":
        return ThrustAllocator(params)
    if mode == "direct":
        return None
    raise ValueError(f"allocation must be one of {ALLOCATION_MODES}, got {mode!r}")
