"""Optimisation-based Adaptive Action Space Planning (AASP, Eqs. 6-9) and ray mapping (Eqs. 10-12).

Everything here is in the **paper's own variables and signs**: the LiDAR's left zone spans
-90° to 0° and the right zone 0° to +90° (the paper's NED-like frame, where a positive angle is to
the right and a positive yaw rate turns right). A simulator with another convention converts before
calling these functions (see :mod:`navlab.envs.aero.ch06`).

The AASP problem (Eq. 9) over ``x = [v_xy,max, ω_min, ω_max]``::

    max J(x) = (r_v + r_ψ)·φ   if d_min <= θ_obs, else 0                          (Eq. 6)
        φ   = 1 - d_min/θ_obs
        r_v = (v_base,max - v_xy,max) / v_base,max                                (Eq. 7)
        r_ψ = (-ω_base - ω_min)/ω_base  if ρ_left < ρ_right                       (Eq. 8)
              (ω_max - ω_base)/ω_base   otherwise
    s.t. v_xy,max > v_base,min ;  ω_max > ω_min ;  v_xy,max <= (d_min - ε)/Δt
         0.5·v_base,max <= v_xy,max <= v_base,max
         -2·ω_base <= ω_min <= -ω_base ;  ω_base <= ω_max <= 2·ω_base

``J`` is linear in ``x`` with a non-negative weight ``φ``, so the optimum is a fixed rule
(the closed form of :func:`adaptive_bounds`):

* ``d_min > θ_obs`` (``J ≡ 0``): every point is optimal; the base box ``(v_base,max, -ω_base, ω_base)``
  is returned, as the issue specifies (note: the base box may violate the displacement
  constraint when ``Δt`` is large; with ``J ≡ 0`` the paper does not adapt anything, and neither do we).
* ``d_min == θ_obs`` exactly: ``φ = 0`` so ``J ≡ 0`` too: **tie**, base box.
* ``d_min < θ_obs``: ``v_xy,max`` is pushed to its lowest feasible value ``0.5·v_base,max``
  (the displacement constraint is an *upper* bound, so it never binds at the optimum);
  if ``ρ_left < ρ_right`` ``ω_min`` goes to ``-2·ω_base`` and ``ω_max``, which ``J`` does not
  contain, stays at its base value ``ω_base``; otherwise (including the **tie** ``ρ_left == ρ_right``,
  the paper's "otherwise" branch) ``ω_max`` goes to ``2·ω_base`` and ``ω_min`` stays at ``-ω_base``.
* **Infeasible**: when ``(d_min - ε)/Δt < 0.5·v_base,max`` the displacement constraint contradicts
  the lower bound of ``v_xy,max``, and Eq. 9 has no solution (``d_min < ε + 0.5·v_base,max·Δt``,
  e.g. below 2.25 m at Δt = 0.5 s). We return the point that violates the constraint set least
  (``v_xy,max = 0.5·v_base,max``, the slowest box the envelope allows, with ω chosen as above) and
  flag it (:func:`solve_aasp` gives ``feasible=False``); ``strict=True`` raises
  :class:`AASPInfeasibleError` instead. The paper does not say what it does there.

Ray mapping (Eq. 10) maps the policy's action ``a_i`` in the base interval ``A_i`` into the
adapted interval ``A_i^m`` affinely: ``a_i^m = c_i^m + (λ_i^m/λ_i)(a_i - c_i)`` for ``i ∈ {0, 2}``
(v_xy and ω), ``c`` being centres and ``λ`` half-widths. Because the map is a bijection with a
state-dependent but action-independent Jacobian, ``∇θ log π^m = ∇θ log π`` (Eq. 11) and the actor
gradient only needs the critic at the mapped action (Eq. 12), see :mod:`.algorithm`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "AASPInfeasibleError",
    "AASPSolution",
    "adaptive_bounds",
    "solve_aasp",
    "adaptive_bounds_batch",
    "zone_statistics",
    "ray_map",
    "map_action",
]


class AASPInfeasibleError(ValueError):
    """Eq. 9 has no feasible point: ``(d_min - ε)/Δt < 0.5·v_base,max``."""


@dataclass(frozen=True)
class AASPSolution:
    """The AASP optimum and how it was reached.

    ``v_max`` (m/s), ``omega_min``/``omega_max`` (rad/s, paper's sign), ``active`` (``d_min < θ_obs``,
    so ``J`` is not identically zero), ``feasible`` (Eq. 9 has a solution; otherwise the
    least-violating point is returned), ``undetermined`` (names of the bounds ``J`` does not decide,
    left at their base values), ``objective`` (``J`` at the returned point).
    """

    v_max: float
    omega_min: float
    omega_max: float
    active: bool
    feasible: bool
    undetermined: tuple[str, ...]
    objective: float

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.v_max, self.omega_min, self.omega_max)


def _check_params(theta_obs: float, dt: float, v_base: tuple[float, float], omega_base: float, eps: float) -> None:
    if not (theta_obs > 0 and math.isfinite(theta_obs)):
        raise ValueError(f"theta_obs must be a positive distance in metres, got {theta_obs}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive time step in seconds, got {dt}")
    if len(v_base) != 2 or not (0 <= v_base[0] < 0.5 * v_base[1]):
        raise ValueError(
            f"v_base must be (v_min, v_max) with 0 <= v_min < 0.5*v_max (Eq. 9 needs 0.5*v_max > v_min), got {v_base}")
    if not omega_base > 0:
        raise ValueError(f"omega_base must be > 0 rad/s, got {omega_base}")
    if eps < 0:
        raise ValueError(f"eps (safety margin) must be >= 0 m, got {eps}")


def adaptive_bounds_batch(
    d_min: Any,
    rho_left: Any,
    rho_right: Any,
    *,
    theta_obs: float = 8.0,
    dt: float,
    v_base: tuple[float, float] = (0.5, 5.0),
    omega_base: float = math.pi / 6,
    eps: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised closed form of Eq. 9 (see the module docstring for the rules).

    Args:
        d_min, rho_left, rho_right: arrays of the same shape (m, points/m, points/m).
    Returns:
        ``(v_max, omega_min, omega_max, feasible)``, each of that shape.
    """
    _check_params(theta_obs, dt, v_base, omega_base, eps)
    d = np.asarray(d_min, dtype=float)
    rl = np.asarray(rho_left, dtype=float)
    rr = np.asarray(rho_right, dtype=float)
    if np.any(~np.isfinite(d)) or np.any(d < 0):
        raise ValueError("d_min must be finite and >= 0 m")
    if np.any(rl < 0) or np.any(rr < 0):
        raise ValueError("obstacle densities rho_left/rho_right must be >= 0")
    d, rl, rr = np.broadcast_arrays(d, rl, rr)
    active = d < theta_obs  # d_min == θ_obs gives φ = 0, J ≡ 0: the tie keeps the base box
    v_low = 0.5 * v_base[1]
    v_max = np.where(active, v_low, v_base[1])  # Eq. 7: J decreases with v_max
    left_freer = rl < rr  # Eq. 8: steer toward the side with fewer obstacles
    omega_min = np.where(active & left_freer, -2.0 * omega_base, -omega_base)
    omega_max = np.where(active & ~left_freer, 2.0 * omega_base, omega_base)
    feasible = ~active | ((d - eps) / dt >= v_low)
    return v_max, omega_min, omega_max, feasible


def solve_aasp(
    d_min: float,
    rho_left: float,
    rho_right: float,
    *,
    theta_obs: float = 8.0,
    dt: float,
    v_base: tuple[float, float] = (0.5, 5.0),
    omega_base: float = math.pi / 6,
    eps: float = 1.0,
    strict: bool = False,
) -> AASPSolution:
    """Solve Eq. 9 for one LiDAR reading and report how (see :class:`AASPSolution`)."""
    v, wmin, wmax, feas = adaptive_bounds_batch(d_min, rho_left, rho_right, theta_obs=theta_obs, dt=dt,
                                                v_base=v_base, omega_base=omega_base, eps=eps)
    v, wmin, wmax, feas = float(v), float(wmin), float(wmax), bool(feas)
    active = bool(d_min < theta_obs)
    if strict and not feas:
        raise AASPInfeasibleError(
            f"AASP (Eq. 9) is infeasible at d_min={d_min} m: (d_min - eps)/dt = {(d_min - eps) / dt:.3f} m/s "
            f"< 0.5*v_base_max = {0.5 * v_base[1]} m/s")
    if not active:
        undetermined: tuple[str, ...] = ("v_max", "omega_min", "omega_max")
        objective = 0.0
    else:
        phi = 1.0 - d_min / theta_obs
        r_v = (v_base[1] - v) / v_base[1]
        if rho_left < rho_right:
            r_psi, undetermined = (-omega_base - wmin) / omega_base, ("omega_max",)
        else:
            r_psi, undetermined = (wmax - omega_base) / omega_base, ("omega_min",)
        objective = (r_v + r_psi) * phi
    return AASPSolution(v, wmin, wmax, active, feas, undetermined, float(objective))


def adaptive_bounds(
    d_min: float,
    rho_left: float,
    rho_right: float,
    *,
    theta_obs: float = 8.0,
    dt: float,
    v_base: tuple[float, float] = (0.5, 5.0),
    omega_base: float = math.pi / 6,
    eps: float = 1.0,
    strict: bool = False,
) -> tuple[float, float, float]:
    """The AASP solution (Eqs. 6-9), in the paper's variables and signs.

    Args:
        d_min: minimum LiDAR distance over both zones (m, >= 0).
        rho_left, rho_right: obstacle densities of the left (-90°..0°) and right (0°..90°) zones
            (:func:`zone_statistics`).
        theta_obs: obstacle distance threshold θ_obs (m); the paper uses 8.
        dt: decision period Δt (s) of the displacement constraint.
        v_base: base horizontal speed interval (m/s).
        omega_base: base yaw-rate half-range ω_base,max (rad/s).
        eps: safety margin ε (m); the paper uses 1.
        strict: raise :class:`AASPInfeasibleError` where Eq. 9 is infeasible instead of returning the
            least-violating point.

    Returns:
        ``(v_max, omega_min, omega_max)``: with the defaults, ``(5.0, -π/6, π/6)`` where
        ``d_min >= θ_obs``; otherwise ``v_max = 2.5`` and either ``ω_min = -π/3`` (if
        ``ρ_left < ρ_right``) or ``ω_max = π/3``, the other yaw bound at its base value.
    """
    return solve_aasp(d_min, rho_left, rho_right, theta_obs=theta_obs, dt=dt, v_base=v_base,
                      omega_base=omega_base, eps=eps, strict=strict).as_tuple()


def zone_statistics(distances: Any, angles: Any, *, threshold: float) -> tuple[float, float, float]:
    """``(d_min, ρ_left, ρ_right)`` of a horizontal LiDAR scan (the inputs of Eqs. 6-8).

    The paper: "density = number of laser points ``P_thr`` within the distance threshold, weighted by the
    inverse of the average distance ``d_avg``": ``ρ = P_thr / d_avg``. Its threshold is not named; we use
    ``threshold`` (the chapter passes θ_obs) and average only over those points (``ρ = 0`` without any).
    ``d_min`` is the minimum over both zones (Eq. 6 has a single ``d_min``).

    Args:
        distances: ranges (m), shape ``(n,)`` or ``(batch, n)``.
        angles: ray angles (rad, paper's sign: negative = left), shape ``(n,)``; 0 counts as right.
        threshold: distance threshold (m).
    Returns:
        floats for a 1-D scan; arrays of shape ``(batch,)`` for a batch.
    """
    d = np.asarray(distances, dtype=float)
    a = np.asarray(angles, dtype=float)
    if d.shape[-1] != a.shape[-1] or a.ndim != 1:
        raise ValueError(f"angles must have shape ({d.shape[-1]},), got {a.shape}")
    if np.any(np.abs(a) > math.pi / 2 + 1e-9):
        raise ValueError("LiDAR angles must lie in [-pi/2, pi/2] (the 180° forward fan)")
    left = a < 0
    near = d < threshold

    def rho(mask: np.ndarray) -> np.ndarray:
        sel = near & mask
        count = sel.sum(axis=-1)
        total = np.where(sel, d, 0.0).sum(axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            avg = np.where(count > 0, total / np.maximum(count, 1), np.inf)
            out = np.where(count > 0, count / np.maximum(avg, 1e-6), 0.0)
        return out

    d_min = d.min(axis=-1)
    r_l, r_r = rho(left), rho(~left)
    if d.ndim == 1:
        return float(d_min), float(r_l), float(r_r)
    return d_min, r_l, r_r


def ray_map(a: Any, low: Any, high: Any, low_m: Any, high_m: Any) -> Any:
    """Eq. 10, one dimension: ``a^m = c^m + (λ^m/λ)(a - c)``. Works on floats, numpy arrays and torch tensors.

    ``c = (low + high)/2``, ``λ = (high - low)/2`` (base interval), ``c^m``, ``λ^m`` the same for the
    adapted interval. A bijection from ``[low, high]`` onto ``[low_m, high_m]``.
    """
    c, lam = (low + high) / 2, (high - low) / 2
    c_m, lam_m = (low_m + high_m) / 2, (high_m - low_m) / 2
    return c_m + lam_m / lam * (a - c)


def map_action(action: Any, bounds: Any, *, v_base: tuple[float, float] = (0.5, 5.0),
               omega_base: float = math.pi / 6) -> Any:
    """Ray-map physical actions ``(v_xy, v_z, ω)`` into the AASP box (Eq. 10, dims 0 and 2 only).

    Args:
        action: shape ``(..., 3)`` in the base box (m/s, m/s, rad/s); numpy or torch.
        bounds: shape ``(..., 3)`` = ``(v_max, ω_min, ω_max)`` from :func:`adaptive_bounds`.
    Returns:
        the mapped command ``a^m`` of the same shape and type; ``v_z`` passes through.
    """
    v = ray_map(action[..., 0], v_base[0], v_base[1], v_base[0], bounds[..., 0])
    w = ray_map(action[..., 2], -omega_base, omega_base, bounds[..., 1], bounds[..., 2])
    try:  # torch
        import torch

        if isinstance(action, torch.Tensor):
            return torch.stack([v, action[..., 1], w], dim=-1)
    except ImportError:  # pragma: no cover
        pass
    return np.stack([v, np.asarray(action)[..., 1], w], axis=-1)
