"""Image-based visual servoing simulator of Sampedro et al. (ch05): a downward camera on a multirotor above a bucket.

RotorS/Gazebo is replaced by a small numpy model (all functions work on a batch of ``B`` vehicles):

* **camera** — pinhole, 640 × 480 px, looking straight down, square pixels. The paper gives no
  intrinsics; §6 says the bottom camera "allows the detection of the target within an area of
  4 m × 4 m at the flight altitude of 1.2 m". We read that as 4 m of floor across the image
  *width* at 1.2 m: ``f = (640 / 2) / (2 m / 1.2 m) = 192 px`` (horizontal field of view 118°;
  with square pixels the height then covers 3 m). Principal point at the image centre.
* **frames** — world ``x, y`` horizontal, ``z`` up. Camera frame (ViSP / Chaumette convention):
  ``x_c`` to the image right, ``y_c`` to the image bottom, ``z_c`` along the optical axis (down).
  With zero yaw the camera's ``x_c`` is the world ``x`` and ``y_c`` is world ``-y``.
* **vehicle** — kinematic at a constant altitude of 1.2 m with a first-order velocity lag
  ``dv/dt = (u - v) / tau`` (``tau = 0.3 s``, our choice: the paper's Hummingbird is not modelled),
  discretised exactly with a zero-order hold at 20 Hz (``dt = 0.05 s``, the paper's RL-IBVS rate).
  Commands saturate at ±0.5 m/s per axis (the actor's range in §5.3.1; applied to both controllers).
* **target** — the bucket, a cylinder of radius 0.25 m and height 0.3 m standing on the floor. Its
  features are the four corners ``p0..p3`` of the square circumscribed to its top rim (Fig. 3),
  ordered ``(+r,+r), (-r,+r), (-r,-r), (+r,-r)`` in world ``(x, y)`` about the bucket's axis, projected
  with optional Gaussian pixel noise; the ROI centre is their mean. The rim is 0.9 m below the camera.
* **state** (§4.4.2) — ``(e_x, e_y, de_x, de_y)``: the ROI centre minus the reference (the image
  centre, where the ROI centre lies when the vehicle is right above the bucket), divided by the
  image width and height; ``de`` is the finite difference of ``e`` per second passed through a
  first-order low-pass filter with time constant 0.1 s (``de_k = de_{k-1} + a (diff_k - de_{k-1})``,
  ``a = dt / (dt + 0.1 s) = 1/3``; the paper says only "filtered using a low-pass filter").

:func:`stabilise_points` is Eq. 8 (roll/pitch de-rotation ``p' = K R K⁻¹ p``) and
:func:`rotate_state` is Eq. 9 (yaw rotation of the state). Training uses the ground-truth
projection of the target (§4.4.2), which is what :class:`ServoEnv` observes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.envs._validate import box_action

__all__ = [
    "CameraParams", "ServoParams", "ServoEnv", "ServoState", "ErrorFilter", "camera_matrix", "bucket_corners",
    "project_points", "project_corners", "stabilise_points", "rotate_state", "attitude_matrix",
    "zoh_step", "roi_error", "shaping", "rhomboid_path", "TrackingRun", "rollout_tracking", "ENV_ID",
    "pixels_to_normalised", "FIRST_SHAPING",
]

ENV_ID = "navlab/RLIBVS-v0"

FIRST_SHAPING = ("reset_state", "zero")
"""The values of :attr:`ServoParams.first_shaping`: what ``shaping_{t-1}`` of Eq. 7 is at an episode's first step."""


@dataclass(frozen=True)
class CameraParams:
    """Pinhole camera looking down.

    Attributes:
        width, height: image size in pixels.
        footprint_width_m: floor width seen across the image at ``footprint_altitude_m`` (§6: 4 m at 1.2 m).
        footprint_altitude_m: the altitude of that statement (m).
    """

    width: int = 640
    height: int = 480
    footprint_width_m: float = 4.0
    footprint_altitude_m: float = 1.2

    @property
    def focal_px(self) -> float:
        """Focal length in pixels: ``(width / 2) / ((footprint / 2) / altitude)`` = 192 px by default."""
        return (self.width / 2.0) / ((self.footprint_width_m / 2.0) / self.footprint_altitude_m)

    @property
    def principal_point(self) -> tuple[float, float]:
        return (self.width / 2.0, self.height / 2.0)


@dataclass(frozen=True)
class ServoParams:
    """Everything that defines the RL-IBVS problem (recorded with every pretrained agent).

    Attributes:
        camera: the camera.
        altitude: vehicle (camera) altitude above the floor, m (§5.3.1: 1.2 m).
        bucket_radius, bucket_height: the target cylinder, m (issue: r = 0.25, h = 0.3).
        dt: control period, s (20 Hz, §4.4.2).
        tau: first-order velocity lag time constant, s (our choice).
        v_max: command saturation per axis, m/s (§5.3.1: actions in [-0.5, 0.5]).
        start_half_width: the vehicle starts uniformly in a square of this half-width around the
            bucket, m (§5.3.1: a 2 m × 2 m area).
        max_steps: episode truncation (§5.3.1: 400 steps).
        alpha, beta, epsilon: shaping gains of Eq. 6 (100, 10, 1).
        out_penalty: reward when the ROI centre leaves the image (§5.3.1: -100, terminal).
        de_filter_tau: time constant of the low-pass filter on the error derivative, s.
        de_max: bound of ``|de|`` in the observation (normalised units per second; values are clipped).
        pixel_noise: standard deviation of Gaussian noise on each projected corner, px (0 in training:
            the ground-truth projection of §4.4.2).
        first_shaping: ``shaping_{-1}``, the term Eq. 7 subtracts at an episode's first step, which the paper
            does not state. ``"reset_state"`` (default, what the shipped agents were trained with): Eq. 6 of
            the reset state with a zero action, so an episode's return is ``shaping_T - shaping_0``;
            ``"zero"``: ``shaping_{-1} = 0``, so the first reward is the whole ``shaping_0`` and the
            return is ``shaping_T``. Only the first reward of an episode differs (by ``shaping_0``).
            Left out of :meth:`to_dict` at its default, so the records of agents trained before the
            option existed still match the current parameters exactly.
    """

    camera: CameraParams = field(default_factory=CameraParams)
    altitude: float = 1.2
    bucket_radius: float = 0.25
    bucket_height: float = 0.3
    dt: float = 0.05
    tau: float = 0.3
    v_max: float = 0.5
    start_half_width: float = 1.0
    max_steps: int = 400
    alpha: float = 100.0
    beta: float = 10.0
    epsilon: float = 1.0
    out_penalty: float = -100.0
    de_filter_tau: float = 0.1
    de_max: float = 3.0
    pixel_noise: float = 0.0
    first_shaping: str = "reset_state"

    def __post_init__(self) -> None:
        if self.first_shaping not in FIRST_SHAPING:
            raise ValueError(f"invalid ServoParams: first_shaping={self.first_shaping!r}; it must be one of "
                             f"{', '.join(map(repr, FIRST_SHAPING))} (shaping_{{-1}} of Eq. 7 from the reset state "
                             "with a zero action, or 0)")
        checks = {
            "altitude": self.altitude > self.bucket_height,
            "bucket_radius": self.bucket_radius > 0,
            "bucket_height": self.bucket_height >= 0,
            "dt": self.dt > 0,
            "tau": self.tau > 0,
            "v_max": self.v_max > 0,
            "start_half_width": self.start_half_width >= 0,
            "max_steps": self.max_steps >= 1,
            "de_filter_tau": self.de_filter_tau >= 0,
            "de_max": self.de_max > 0,
            "pixel_noise": self.pixel_noise >= 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(
                "invalid ServoParams: " + ", ".join(f"{k}={getattr(self, k)!r}" for k in bad)
                + " (altitude must exceed bucket_height; dt, tau, v_max, de_max, bucket_radius > 0; "
                "max_steps >= 1; the rest >= 0)"
            )

    @property
    def depth(self) -> float:
        """Depth of the bucket's rim below the camera, m (0.9 m by default)."""
        return self.altitude - self.bucket_height

    @property
    def px_per_m(self) -> float:
        """Pixels per metre of horizontal offset at the rim depth (213 px/m by default)."""
        return self.camera.focal_px / self.depth

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain values, for the records of pretrained agents and training runs.

        ``first_shaping`` is left out at its default ``"reset_state"``: the records compare parameter dicts
        exactly (:func:`navlab.pretrained.diff_params`), and the agents shipped before the field existed were
        trained under that convention, so their records stay equal to the current parameters; any other
        value is recorded (and then differs from theirs, as it should).
        """
        d = asdict(self)
        if d["first_shaping"] == FIRST_SHAPING[0]:
            del d["first_shaping"]
        return d


# --------------------------------------------------------------------------------------- geometry
def camera_matrix(camera: CameraParams) -> np.ndarray:
    """The 3 × 3 intrinsic matrix ``K`` (pixels)."""
    f = camera.focal_px
    cx, cy = camera.principal_point
    return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])


_R_BODY_CAM = np.diag([1.0, -1.0, -1.0])  # camera axes in the body frame (x right, y = -body y, z down)


def attitude_matrix(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Body-to-world rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (rad), shape (3, 3)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def bucket_corners(target_xy: np.ndarray, params: ServoParams) -> np.ndarray:
    """World coordinates of p0..p3, the corners of the square circumscribed to the top rim.

    Args:
        target_xy: (B, 2) bucket axis positions, m.
    Returns:
        (B, 4, 3) points, m.
    """
    t = np.atleast_2d(np.asarray(target_xy, dtype=float))
    r = params.bucket_radius
    offs = np.array([[r, r], [-r, r], [-r, -r], [r, -r]])
    xy = t[:, None, :] + offs[None]
    z = np.full(xy.shape[:2] + (1,), params.bucket_height)
    return np.concatenate([xy, z], axis=2)


def project_points(points_world: np.ndarray, camera_xyz: np.ndarray, camera: CameraParams,
                   attitude: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of world points into pixels.

    Args:
        points_world: (B, N, 3) points, m.
        camera_xyz: (B, 3) camera positions, m.
        attitude: optional (3, 3) or (B, 3, 3) body-to-world rotation (:func:`attitude_matrix`); level if None.
    Returns:
        ``(pixels (B, N, 2), depths (B, N))`` with depths along the optical axis, m.
    """
    rel = np.asarray(points_world, float) - np.asarray(camera_xyz, float)[:, None, :]
    if attitude is None:
        cam = rel @ _R_BODY_CAM.T  # R_bc^T = R_bc
    else:
        att = np.asarray(attitude, float)
        r_wc = att @ _R_BODY_CAM  # camera-to-world
        cam = np.einsum("...ji,...nj->...ni", r_wc if att.ndim == 3 else r_wc[None], rel)
    k = camera_matrix(camera)
    z = cam[..., 2]
    uv = np.stack([k[0, 0] * cam[..., 0] / z + k[0, 2], k[1, 1] * cam[..., 1] / z + k[1, 2]], axis=-1)
    return uv, z


def project_corners(vehicle_xy: np.ndarray, target_xy: np.ndarray, params: ServoParams,
                    rng: np.random.Generator | None = None, noise: float | None = None) -> np.ndarray:
    """Pixel coordinates (B, 4, 2) of p0..p3 seen from vehicles at ``vehicle_xy`` (B, 2), level camera.

    ``noise`` (px, default ``params.pixel_noise``) adds Gaussian noise drawn from ``rng``.
    """
    v = np.atleast_2d(np.asarray(vehicle_xy, float))
    cam = np.concatenate([v, np.full((v.shape[0], 1), params.altitude)], axis=1)
    uv, _ = project_points(bucket_corners(target_xy, params), cam, params.camera)
    sigma = params.pixel_noise if noise is None else noise
    if sigma > 0:
        if rng is None:
            raise ValueError("pixel noise > 0 needs an rng (np.random.Generator)")
        uv = uv + rng.normal(0.0, sigma, size=uv.shape)
    return uv


def pixels_to_normalised(uv: np.ndarray, camera: CameraParams) -> np.ndarray:
    """Pixels (..., 2) to normalised image coordinates ``x = (u - c_x) / f`` (..., 2)."""
    cx, cy = camera.principal_point
    return (np.asarray(uv, float) - np.array([cx, cy])) / camera.focal_px


def stabilise_points(uv: np.ndarray, camera: CameraParams, roll: float, pitch: float) -> np.ndarray:
    """Eq. 8: ``p' = K R K⁻¹ p`` — pixels seen by a tilted camera mapped to the level ("stabilised") image.

    ``R`` is the roll/pitch rotation of the vehicle expressed in the camera frame
    (``R_bc^T Ry(pitch) Rx(roll) R_bc``); the result is what a camera with zero roll and pitch at the
    same place would see (exact for a pure rotation, whatever the depth).

    Args:
        uv: (..., 2) pixels; roll, pitch: rad.
    Returns:
        (..., 2) stabilised pixels.
    """
    k = camera_matrix(camera)
    r = _R_BODY_CAM.T @ attitude_matrix(roll, pitch, 0.0) @ _R_BODY_CAM
    h = np.concatenate([np.asarray(uv, float), np.ones(np.shape(uv)[:-1] + (1,))], axis=-1)
    m = k @ r @ np.linalg.inv(k)
    p = h @ m.T
    return p[..., :2] / p[..., 2:3]


def rotate_state(state: np.ndarray, yaw: float) -> np.ndarray:
    """Eq. 9: ``s' = [[cos ψ, sin ψ], [-sin ψ, cos ψ]] s``, applied to each (x, y) pair of ``state``.

    ``state`` (..., 2k) holds pairs ``(e_x, e_y, de_x, de_y, ...)`` ordered as in the env. With this
    simulator's frames it maps the error seen at yaw ``ψ`` to the error the same relative position
    gives at yaw 0 (the frame the actor was trained in), provided both axes are in the same unit
    (pixels; with the env's width/height normalisation the two axes differ by 640/480).
    """
    s = np.asarray(state, float)
    if s.shape[-1] % 2:
        raise ValueError(f"rotate_state needs (x, y) pairs, got a last dimension of {s.shape[-1]}")
    c, sn = math.cos(yaw), math.sin(yaw)
    pairs = s.reshape(s.shape[:-1] + (-1, 2))
    out = np.stack([c * pairs[..., 0] + sn * pairs[..., 1], -sn * pairs[..., 0] + c * pairs[..., 1]], axis=-1)
    return out.reshape(s.shape)


# --------------------------------------------------------------------------------------- dynamics
def zoh_step(pos: np.ndarray, vel: np.ndarray, cmd: np.ndarray, dt: float, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold step of ``dp/dt = v``, ``dv/dt = (u - v) / tau`` over ``dt``.

    ``v' = u + (v - u) e^{-dt/tau}``, ``p' = p + u dt + (v - u) tau (1 - e^{-dt/tau})``.
    Arrays (B, 2) in m and m/s.
    """
    a = math.exp(-dt / tau)
    new_vel = cmd + (vel - cmd) * a
    new_pos = pos + cmd * dt + (vel - cmd) * tau * (1.0 - a)
    return new_pos, new_vel


def roi_error(corners_px: np.ndarray, camera: CameraParams) -> np.ndarray:
    """Normalised error (B, 2): ROI centre minus the reference (image centre), over (width, height)."""
    centre = np.asarray(corners_px, float).mean(axis=-2)
    cx, cy = camera.principal_point
    return (centre - np.array([cx, cy])) / np.array([camera.width, camera.height], float)


def shaping(e: np.ndarray, de: np.ndarray, a: np.ndarray, params: ServoParams) -> np.ndarray:
    """Eq. 6: ``-alpha |e| - beta |de| - epsilon |a|`` (norms over the last axis)."""
    return (-params.alpha * np.linalg.norm(e, axis=-1) - params.beta * np.linalg.norm(de, axis=-1)
            - params.epsilon * np.linalg.norm(a, axis=-1))


class ErrorFilter:
    """The low-pass filtered derivative of the error (batch): ``de_k = de_{k-1} + a (Δe/dt - de_{k-1})``."""

    def __init__(self, params: ServoParams):
        self.dt = params.dt
        self.a = params.dt / (params.dt + params.de_filter_tau)
        self.prev: np.ndarray | None = None
        self.de: np.ndarray | None = None

    def reset(self, e: np.ndarray) -> np.ndarray:
        self.prev = np.array(e, float)
        self.de = np.zeros_like(self.prev)
        return self.de.copy()

    def update(self, e: np.ndarray) -> np.ndarray:
        if self.prev is None or self.de is None:
            raise RuntimeError("ErrorFilter.update called before reset")
        raw = (np.asarray(e, float) - self.prev) / self.dt
        self.de = self.de + self.a * (raw - self.de)
        self.prev = np.array(e, float)
        return self.de.copy()


def _in_image(corners_px: np.ndarray, camera: CameraParams) -> np.ndarray:
    c = np.asarray(corners_px).mean(axis=-2)
    return (c[..., 0] >= 0) & (c[..., 0] <= camera.width) & (c[..., 1] >= 0) & (c[..., 1] <= camera.height)


# --------------------------------------------------------------------------------------- the env
@dataclass
class ServoState:
    """The simulator's state for one vehicle (world frame, m and m/s)."""

    vehicle: np.ndarray
    velocity: np.ndarray
    target: np.ndarray


class ServoEnv(gym.Env):
    """RL-IBVS (§4.4.2, §5.3.1): centre a downward camera over a static bucket by commanding horizontal velocity.

    Observation space:
        ``Box(4,)`` float32 ``(e_x, e_y, de_x, de_y)``: ROI-centre error over image width / height
        (in [-0.5, 0.5] while the target is in view) and its low-pass filtered derivative per second
        (clipped to ±``de_max``). Computed from the ground-truth projection of p0..p3 (plus
        ``pixel_noise`` if set).
    Action space:
        ``Box(2,)`` float32 ``(a_x, a_y)`` in [-0.5, 0.5] m/s: the commanded velocity in world (global)
        coordinates (§5.3.1). An action outside the box, NaN or of the wrong shape raises ``ValueError``
        (saturate a controller's command before stepping; :func:`rollout_tracking` does).
    Reward:
        Eq. 7, ``r_t = shaping_t - shaping_{t-1}`` with Eq. 6's shaping (alpha 100, beta 10, epsilon 1,
        ``|a|`` of the action just applied; ``shaping_{-1}`` is set by ``first_shaping``: by default the
        reset state with a zero action, or 0);
        ``out_penalty`` (-100) instead when the ROI centre leaves the image.
    Episode end:
        terminated when the ROI centre leaves the image; truncated after ``max_steps`` (400) steps.
    Start:
        vehicle at rest, uniformly in a 2 m × 2 m square around the bucket (at the origin).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, params: ServoParams | None = None, render_mode: str | None = None):
        if params is not None and not isinstance(params, ServoParams):
            raise TypeError(f"params must be a ServoParams, got {type(params).__name__}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.params = params or ServoParams()
        self.render_mode = render_mode
        p = self.params
        hi = np.array([0.5, 0.5, p.de_max, p.de_max], dtype=np.float32)
        self.observation_space = spaces.Box(-hi, hi, dtype=np.float32)
        self.action_space = spaces.Box(-p.v_max, p.v_max, shape=(2,), dtype=np.float32)
        self._filter = ErrorFilter(p)
        self.state: ServoState | None = None
        self._steps = 0
        self._prev_shaping = 0.0
        self._corners = np.zeros((1, 4, 2))

    def _observe(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        assert self.state is not None
        corners = project_corners(self.state.vehicle[None], self.state.target[None], self.params, self.np_random)
        return corners, roi_error(corners, self.params.camera)[0], corners

    def _obs(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        o = np.concatenate([e, de]).astype(np.float32)
        return np.clip(o, self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        p = self.params
        start = None if options is None else options.get("start")
        if start is None:
            start = self.np_random.uniform(-p.start_half_width, p.start_half_width, size=2)
        start = np.asarray(start, float).reshape(2)
        self.state = ServoState(vehicle=start.copy(), velocity=np.zeros(2), target=np.zeros(2))
        self._steps = 0
        corners, e, _ = self._observe()
        self._corners = corners
        de = self._filter.reset(e)
        # shaping_{-1} of Eq. 7 (the paper does not say): the reset state's own shaping makes the first reward
        # measure only the first step's progress; 0 makes it the whole shaping_0 (see ServoParams.first_shaping)
        self._prev_shaping = float(shaping(e, de, np.zeros(2), p)) if p.first_shaping == "reset_state" else 0.0
        return self._obs(e, de), {"error_px": e * np.array([p.camera.width, p.camera.height])}

    def step(self, action):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        p = self.params
        a = box_action(self.action_space, action)  # ValueError on NaN, wrong shape or out of [-v_max, v_max]
        pos, vel = zoh_step(self.state.vehicle[None], self.state.velocity[None], a[None], p.dt, p.tau)
        self.state.vehicle, self.state.velocity = pos[0], vel[0]
        self._steps += 1
        corners, e, _ = self._observe()
        self._corners = corners
        de = self._filter.update(e)
        terminated = not bool(_in_image(corners, p.camera)[0])
        s = float(shaping(e, de, a, p))
        reward = p.out_penalty if terminated else s - self._prev_shaping  # Eq. 7
        self._prev_shaping = s
        truncated = (not terminated) and self._steps >= p.max_steps
        info = {"error_px": e * np.array([p.camera.width, p.camera.height]), "shaping": s}
        return self._obs(e, de), float(reward), terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return render_frame(self.params, self._corners[0])


def render_frame(params: ServoParams, corners_px: np.ndarray, scale: int = 2) -> np.ndarray:
    """The camera image (height/scale, width/scale, 3) uint8: floor, the rim's square p0..p3, the reference."""
    cam = params.camera
    h, w = cam.height // scale, cam.width // scale
    img = np.full((h, w, 3), 200, dtype=np.uint8)
    yy, xx = np.mgrid[0:h, 0:w]
    c = np.asarray(corners_px, float) / scale
    centre = c.mean(axis=0)
    rad = 0.5 * np.abs(c[0] - c[2]).mean()
    disc = (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= rad ** 2
    img[disc] = (200, 40, 40)
    for (u, v) in c:
        img[max(0, int(v) - 2):int(v) + 3, max(0, int(u) - 2):int(u) + 3] = (0, 180, 255)
    ry, rx = h // 2, w // 2
    img[ry, max(0, rx - 8):rx + 9] = (0, 0, 255)
    img[max(0, ry - 8):ry + 9, rx] = (0, 0, 255)
    return img


# --------------------------------------------------------------------------------------- tracking runs
def rhomboid_path(params: ServoParams, half_diagonals: tuple[float, float] = (1.5, 1.0), speed: float = 0.5,
                  stop_s: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """The §5.3.2 target path: a rhombus walked at ``speed`` m/s with a stop of ``stop_s`` s at each corner.

    The paper gives neither the size nor the stop length; we choose half-diagonals 1.5 m (x) and
    1.0 m (y), i.e. edges of 1.80 m, and 5 s stops. The target waits ``stop_s`` at corner 1, walks to
    corners 2, 3, 4 and back to 1, waiting ``stop_s`` at each: five stops, the five approaches of
    Table 5's e_ss and PO.

    Returns:
        ``(target_xy (T, 2), stop_mask (T,) int)`` where ``stop_mask`` is the stop index 0..4 while the
        target stands still and -1 while it moves.
    """
    a, b = half_diagonals
    corners = np.array([[a, 0.0], [0.0, b], [-a, 0.0], [0.0, -b], [a, 0.0]])
    n_stop = int(round(stop_s / params.dt))
    xs, stops = [np.repeat(corners[:1], n_stop, axis=0)], [np.zeros(n_stop, int)]
    for i in range(4):
        p0, p1 = corners[i], corners[i + 1]
        n = int(math.ceil(np.linalg.norm(p1 - p0) / (speed * params.dt)))
        frac = np.arange(1, n + 1)[:, None] / n
        xs.append(p0 + frac * (p1 - p0))
        stops.append(np.full(n, -1))
        xs.append(np.repeat(p1[None], n_stop, axis=0))
        stops.append(np.full(n_stop, i + 1))
    return np.concatenate(xs), np.concatenate(stops)


@dataclass
class TrackingRun:
    """A batch of closed-loop runs (arrays indexed ``[t, b, ...]``; t = 0..T-1 after each command).

    Attributes:
        error_px: (T, B, 2) true ROI-centre error (noise-free projection), px.
        measured_px: (T, B, 2) the error the controller saw (with pixel noise), px.
        commands: (T, B, 2) saturated world-velocity commands, m/s.
        vehicle, target: (T, B, 2) positions, m.
        lost: (B,) whether the ROI centre left the image at some step.
        stop_mask: (T,) stop index or -1 (see :func:`rhomboid_path`).
    """

    error_px: np.ndarray
    measured_px: np.ndarray
    commands: np.ndarray
    vehicle: np.ndarray
    target: np.ndarray
    lost: np.ndarray
    stop_mask: np.ndarray


Controller = Callable[[np.ndarray, np.ndarray], np.ndarray]


def rollout_tracking(controller: Controller, target_path: np.ndarray, vehicle0: np.ndarray, params: ServoParams,
                     noise_px: float, rngs: list[np.random.Generator], stop_mask: np.ndarray | None = None) -> TrackingRun:
    """Run ``controller`` on a batch of B vehicles following a moving bucket; same lag and saturation for all.

    Args:
        controller: ``(corners_px (B, 4, 2), state (B, 4)) -> (B, 2)`` world velocity command (m/s),
            where ``state`` is the env's normalised ``(e, de)`` from the noisy corners.
        target_path: (T, 2) bucket positions per step, m.
        vehicle0: (B, 2) start positions, m.
        noise_px: pixel noise on each corner.
        rngs: one generator per batch member (the same seeds give the same noise to every controller).
    """
    v = np.atleast_2d(np.asarray(vehicle0, float)).copy()
    b = v.shape[0]
    if len(rngs) != b:
        raise ValueError(f"need one rng per vehicle: {b} vehicles, {len(rngs)} rngs")
    vel = np.zeros_like(v)
    cam = params.camera
    size = np.array([cam.width, cam.height], float)
    filt = ErrorFilter(params)
    t_total = len(target_path)

    def detect(pos: np.ndarray, tgt: np.ndarray) -> np.ndarray:
        clean = project_corners(pos, np.repeat(tgt[None], b, axis=0), params, noise=0.0)
        noise = np.stack([r.normal(0.0, noise_px, size=(4, 2)) for r in rngs]) if noise_px > 0 else 0.0
        return clean, clean + noise

    clean, noisy = detect(v, target_path[0])
    filt.reset(roi_error(noisy, cam))
    e_true, e_meas, cmds, vs, ts = [], [], [], [], []
    lost = np.zeros(b, bool)
    de = np.zeros((b, 2))
    for t in range(t_total):
        e = roi_error(noisy, cam)
        state = np.concatenate([e, de], axis=1)
        u = np.clip(np.asarray(controller(noisy, state), float).reshape(b, 2), -params.v_max, params.v_max)
        v, vel = zoh_step(v, vel, u, params.dt, params.tau)
        tgt = target_path[t]
        clean, noisy = detect(v, tgt)
        lost |= ~_in_image(clean, cam)
        de = filt.update(roi_error(noisy, cam))
        e_true.append(roi_error(clean, cam) * size)
        e_meas.append(roi_error(noisy, cam) * size)
        cmds.append(u)
        vs.append(v.copy())
        ts.append(np.repeat(tgt[None], b, axis=0))
    return TrackingRun(np.array(e_true), np.array(e_meas), np.array(cmds), np.array(vs), np.array(ts), lost,
                       np.full(t_total, -1) if stop_mask is None else np.asarray(stop_mask))


def _register() -> None:
    from navlab.envs import register

    register(ENV_ID, "navlab.envs.servo:ServoEnv")


_register()
