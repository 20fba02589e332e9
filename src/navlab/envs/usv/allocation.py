"""Thrust allocation of the WAM-V in T1 configuration (§2.1, Eq. 1, Table A1).

The agent asks for a body-frame wrench tau = [X, Y, N] (N, N, N·m). Three azimuth thrusters
K1, K2 (aft, port and starboard) and K3 (a lateral thruster ahead of midships) produce it. Thruster
``i`` sits at ``(x_i, y_i)`` in the body frame (x forward, y to port), points at
``alpha_i + delta_i`` and pushes with ``u_i`` newtons, so

    B(delta) u = sum_i u_i [cos(a_i), sin(a_i), x_i sin(a_i) - y_i cos(a_i)],  a_i = alpha_i + delta_i.

Eq. 1 minimises  sum_i W_i(u_i) + s^T Q s + (delta - delta0)^T Omega (delta - delta0)
subject to s = tau - B(delta) u and the bounds of Table A1 on u, delta and delta - delta0.
We substitute the equality constraint into the cost (s is eliminated, the problem is the same) and
intersect the two box constraints on delta, so SLSQP sees a smooth cost with analytic gradient and
box bounds only. The power cost W_i(u_i) = w_u u_i^2 is our choice (the paper does not give W_i).
Each call is warm-started from the previous solution.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import minimize

from navlab.envs import _validate as check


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


class ThrustAllocator:
    """Solve Eq. 1 with SciPy's SLSQP, warm-started from the last solution.

    >>> alloc = ThrustAllocator()
    >>> u, delta, s = alloc.allocate(np.array([300.0, 0.0, 0.0]))
    """

    def __init__(self, params: AllocationParams | None = None) -> None:
        self.params = params or AllocationParams()
        self.reset()

    def reset(self) -> None:
        """Thrusters at rest and straight (delta = 0)."""
        self.u = np.zeros(3)
        self.delta = np.zeros(3)
        self.last_success = True

    def _cost(self, z: np.ndarray, tau: np.ndarray, delta0: np.ndarray) -> tuple[float, np.ndarray]:
        p, lay = self.params, self.params.layout
        u, d = z[:3], z[3:]
        a = np.asarray(lay.alpha) + d
        c, sn = np.cos(a), np.sin(a)
        x, y = np.asarray(lay.x), np.asarray(lay.y)
        B = np.stack([c, sn, x * sn - y * c])
        s = tau - B @ u  # slack of Eq. 1
        dd = d - delta0
        cost = p.w_u * u @ u + p.q * s @ s + p.omega * dd @ dd
        # gradients: d s / d u = -B ; d s / d delta_i = -u_i dB[:, i]/d delta_i
        dB = np.stack([-sn, c, x * c + y * sn])
        g_u = 2 * p.w_u * u - 2 * p.q * (B.T @ s)
        g_d = -2 * p.q * u * (dB.T @ s) + 2 * p.omega * dd
        return float(cost), np.concatenate([g_u, g_d])

    def bounds(self) -> list[tuple[float, float]]:
        """SLSQP bounds: Table A1's u limits and delta limits intersected with the rate limit."""
        p = self.params
        lo = np.maximum(-p.delta_max, self.delta - p.d_delta_max)
        hi = np.minimum(p.delta_max, self.delta + p.d_delta_max)
        return [(p.u_min, p.u_max)] * 3 + list(zip(lo.tolist(), hi.tolist()))

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Thrust ``u`` (N, shape 3), azimuths ``delta`` (rad, shape 3) and slack ``s`` for ``tau``.

        Args:
            tau: desired body-frame wrench [X (N), Y (N), N (N·m)], shape (3,).
        """
        tau = np.asarray(tau, dtype=float).reshape(3)
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"tau must be finite, got {tau}")
        delta0 = self.delta.copy()
        bounds = self.bounds()
        z0 = np.concatenate([np.clip(self.u, self.params.u_min, self.params.u_max), delta0])
        res = minimize(self._cost, z0, args=(tau, delta0), jac=True, method="SLSQP", bounds=bounds,
                       options={"maxiter": 50, "ftol": 1e-9})
        z = res.x
        lo = np.array([b[0] for b in bounds])
        hi = np.array([b[1] for b in bounds])
        z = np.clip(z, lo, hi)  # SLSQP may overshoot a bound by rounding; the bounds are hard
        self.u, self.delta = z[:3].copy(), z[3:].copy()
        self.last_success = bool(res.success)
        s = tau - self.params.layout.b_matrix(self.delta) @ self.u
        return self.u.copy(), self.delta.copy(), s

    def wrench(self, u: np.ndarray | None = None, delta: np.ndarray | None = None) -> np.ndarray:
        """B(delta) u: the wrench the thrusters actually produce."""
        u = self.u if u is None else np.asarray(u, dtype=float)
        delta = self.delta if delta is None else np.asarray(delta, dtype=float)
        return self.params.layout.b_matrix(delta) @ u
