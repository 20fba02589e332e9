"""Classic image-based visual servoing (Chaumette & Hutchinson 2006; Malis 2004) for ch05.

* :func:`interaction_matrix` — the point-feature interaction matrix ``L`` with ``ṡ = L v_c``
  (camera frame, twist ordered ``(v_x, v_y, v_z, ω_x, ω_y, ω_z)``; normalised image coordinates);
* :func:`classic_ibvs` — the control law ``v_c = -λ L̂⁺ (s - s*)`` with ``L̂`` from the current
  features, the desired ones, or their mean.

About the paper's formula. Sampedro et al. (§5.3.2) print ``L̂⁺ = ½ (L_s + L_s*)⁺``, citing Malis.
Read literally (half of the pseudo-inverse of the *sum*) that is ``¼ (½(L_s + L_s*))⁺``, a quarter of
the gain of Malis' law. Malis' law, and ViSP's ``vpServo::MEAN`` that the paper says it used, take
the pseudo-inverse of the mean matrix, ``L̂⁺ = (½ (L_s + L_s*))⁺``; that is what ``mode="mean"`` does.

Restricted to the vehicle. The multirotor holds its altitude, attitude and yaw, so only the camera's
``v_x, v_y`` can be commanded: ``dofs=(0, 1)`` keeps those columns of ``L̂`` (the least-squares
velocity in that subspace) and returns zeros for the others. :class:`VehicleIBVS` wraps that for
the simulator in :mod:`navlab.envs.servo` (camera ``x_c`` = world ``x``, ``y_c`` = world ``-y``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from navlab.envs.servo import ServoParams, pixels_to_normalised, project_corners

__all__ = ["IBVS_MODES", "interaction_matrix", "classic_ibvs", "VehicleIBVS", "desired_corners"]

IBVS_MODES = ("current", "desired", "mean")


def _check_points(points: np.ndarray, name: str) -> np.ndarray:
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) (normalised image coordinates), got {p.shape}")
    return p


def _check_depths(depths: np.ndarray | float, n: int, name: str) -> np.ndarray:
    z = np.broadcast_to(np.asarray(depths, float), (n,)) if np.ndim(depths) == 0 else np.asarray(depths, float)
    if z.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) to match the points, got {z.shape}")
    if np.any(z <= 0) or not np.all(np.isfinite(z)):
        raise ValueError(f"{name} must be positive and finite (m), got {z}")
    return z


def interaction_matrix(points: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """Interaction matrix of N image points (Chaumette & Hutchinson 2006, Eq. 11).

    For a point ``(x, y)`` at depth ``Z``::

        L_x = [-1/Z,    0, x/Z,   x y, -(1 + x²),  y]
        L_y = [   0, -1/Z, y/Z, 1 + y²,     -x y, -x]

    Args:
        points: (N, 2) normalised image coordinates ``x = X/Z, y = Y/Z``.
        depths: (N,) depths ``Z`` in metres (> 0).
    Returns:
        (2N, 6): rows ``x_0, y_0, x_1, ...``; columns ``(v_x, v_y, v_z, ω_x, ω_y, ω_z)`` of the camera
        twist in the camera frame, so that ``ṡ = L v_c`` for static points.
    """
    p = _check_points(points, "points")
    z = _check_depths(depths, len(p), "depths")
    x, y = p[:, 0], p[:, 1]
    lx = np.stack([-1 / z, np.zeros_like(x), x / z, x * y, -(1 + x ** 2), y], axis=1)
    ly = np.stack([np.zeros_like(x), -1 / z, y / z, 1 + y ** 2, -x * y, -x], axis=1)
    out = np.empty((2 * len(p), 6))
    out[0::2], out[1::2] = lx, ly
    return out


def classic_ibvs(points: np.ndarray, desired: np.ndarray, depths: np.ndarray, gain: float = 0.75,
                 mode: str = "mean", desired_depths: np.ndarray | None = None,
                 dofs: Sequence[int] | None = None) -> np.ndarray:
    """Camera twist ``v_c = -λ L̂⁺ (s - s*)`` (§5.3.2; λ = 0.75 in the paper).

    Args:
        points: (N, 2) current normalised features ``s``.
        desired: (N, 2) desired features ``s*``.
        depths: (N,) current depths, m; ``desired_depths`` (N,) those at the goal (default: ``depths``).
        gain: λ > 0 (1/s).
        mode: ``"current"`` (``L̂ = L_s``), ``"desired"`` (``L̂ = L_s*``) or ``"mean"``
            (``L̂ = ½ (L_s + L_s*)``, Malis / ViSP ``MEAN``); case-insensitive.
        dofs: the twist components the robot can actuate (indices into the 6); the law uses only
            those columns of ``L̂`` and returns zeros elsewhere. ``None`` = all six.
    Returns:
        (6,) twist ``(v_x, v_y, v_z, ω_x, ω_y, ω_z)`` in m/s and rad/s.
    """
    s = _check_points(points, "points")
    s_star = _check_points(desired, "desired")
    if s.shape != s_star.shape:
        raise ValueError(f"points {s.shape} and desired {s_star.shape} must have the same shape")
    if not gain > 0:
        raise ValueError(f"gain must be positive, got {gain}")
    m = str(mode).lower()
    if m not in IBVS_MODES:
        raise ValueError(f"mode must be one of {', '.join(IBVS_MODES)} (any case), got {mode!r}")
    z = _check_depths(depths, len(s), "depths")
    z_star = z if desired_depths is None else _check_depths(desired_depths, len(s), "desired_depths")
    if m == "current":
        l_hat = interaction_matrix(s, z)
    elif m == "desired":
        l_hat = interaction_matrix(s_star, z_star)
    else:
        l_hat = 0.5 * (interaction_matrix(s, z) + interaction_matrix(s_star, z_star))
    cols = list(range(6)) if dofs is None else [int(d) for d in dofs]
    if not cols or any(c < 0 or c > 5 for c in cols) or len(set(cols)) != len(cols):
        raise ValueError(f"dofs must be distinct indices in 0..5, got {dofs!r}")
    e = (s - s_star).reshape(-1)
    twist = np.zeros(6)
    twist[cols] = -gain * np.linalg.pinv(l_hat[:, cols]) @ e
    return twist


def desired_corners(params: ServoParams) -> np.ndarray:
    """Pixels (4, 2) of p0..p3 when the vehicle is right above the bucket (the reference of Fig. 9)."""
    return project_corners(np.zeros((1, 2)), np.zeros((1, 2)), params, noise=0.0)[0]


class VehicleIBVS:
    """Classic IBVS on the simulator's vehicle: camera ``(v_x, v_y)`` only, mapped to world velocity.

    The depth of the rim is taken as known (``params.depth``: altitude minus bucket height, as a
    PnP estimate or the altimeter would give). Callable as a :func:`navlab.envs.servo.rollout_tracking`
    controller: ``(corners_px (B, 4, 2), state) -> (B, 2)`` world command (m/s, before saturation).
    """

    def __init__(self, params: ServoParams, gain: float = 0.75, mode: str = "mean"):
        if not gain > 0:
            raise ValueError(f"gain must be positive, got {gain}")
        m = str(mode).lower()
        if m not in IBVS_MODES:
            raise ValueError(f"mode must be one of {', '.join(IBVS_MODES)}, got {mode!r}")
        self.params, self.gain, self.mode = params, float(gain), m
        self.desired = pixels_to_normalised(desired_corners(params), params.camera)

    def camera_twist(self, corners_px: np.ndarray) -> np.ndarray:
        """(6,) camera twist for one set of (4, 2) corner pixels."""
        s = pixels_to_normalised(corners_px, self.params.camera)
        z = np.full(len(s), self.params.depth)
        return classic_ibvs(s, self.desired, z, gain=self.gain, mode=self.mode, dofs=(0, 1))

    def __call__(self, corners_px: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        c = np.asarray(corners_px, float)
        single = c.ndim == 2
        c = c[None] if single else c
        tw = np.stack([self.camera_twist(ci) for ci in c])
        world = np.stack([tw[:, 0], -tw[:, 1]], axis=1)  # camera x_c = world x, y_c = world -y
        return world[0] if single else world
