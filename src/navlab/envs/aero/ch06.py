"""Chapter 06's env: SaferSAC's UAV navigation task on the shared 2.5D world.

A multirotor (:class:`~navlab.envs.aero.vehicle.Vehicle`) starts at ``(0, 0, 5)`` with a random yaw and
must reach a goal drawn on the boundary of ``[-120, 120]²`` (scaled by ``scale``) through a field of tall
cylinders, some of which move (the paper's validation maps 1-3 and training levels). The env gives the
**raw sensors**; SaferSAC's perception (depth-semantic detection, Kalman tracking), which turns them into
the paper's state vector, lives with the agent (``navlab.agents.safersac.SaferSACObservation``), so the
simulator knows no algorithm.

Spaces
------
Action ``Box(-1, 1, (3,))``, normalised, standing linearly for the command ``(v_xy, v_z, ω)``: forward
speed (m/s), climb rate (m/s, up positive) and yaw rate (rad/s) in **the paper's sign: positive ω turns
right** (clockwise seen from above; the vehicle's own yaw is counter-clockwise, so it receives ``-ω``).
``action_box="base"`` (default): -1 ... 1 spans the paper's fixed box ``[0.5, 5] × [-2, 2] × [-π/6, π/6]``;
``"envelope"``: the AASP envelope, the same but ``ω ∈ [-π/3, π/3]`` (what a ray-mapped SaferSAC command may
use). :meth:`SaferSACNavEnv.command` converts; ``info["command"]`` holds the physical command.
Out-of-space actions raise ``ValueError``.

Observation (``Dict``):

* ``self`` (6,): ``[d_goal/D_total (clipped to 2), sin ψ, cos ψ, (z - z_goal)/z_max, v_xy/v_max, v_z/v_z,max]``
  with ψ the heading error to the goal (paper's sign, positive = goal to the right); the paper lists no
  self state, this is our choice;
* ``lidar`` (32,): sector minima / LiDAR range in [0, 1], 180° ahead, ordered **left to right** in the
  paper's angles (-90° ... +90°);
* ``planar``, ``perspective`` (H, W): depth images in metres (0 ... camera range, 30 m);
* ``segmentation`` (H, W) int32: instance ids (obstacles ≥ 1, ground 0, nothing -1);
* ``pose`` (7,): ``[x, y, z, yaw, vx, vy, vz]`` world frame (odometry, for the tracker; not a policy input).

Reward (Eqs. 1-2): +10 goal (within ``goal_radius``), -20 crash, -10 leaving the workspace, otherwise
``R_c = α1·R_goal - α2·R_col - α3·R_pose - α4·R_vel - α5·R_yaw`` (:func:`reward_terms`). The weights are
not in the paper; ours ``α = (300, 1, 0.2, 0.1, 0.2)`` make the progress term (which sums to ≈ 1 over an
episode) outweigh the per-step penalties of a 100-step flight.

Episode end: terminated on goal, collision (vehicle safety radius 0.4 m: the paper's ``d_crash``) or leaving
the map square; truncated after ``max_steps`` decisions (``Δt = dt`` s each).

Maps (:data:`LEVELS`; obstacle counts at ``scale = 1``; the paper gives only the validation totals):
``elementary`` 60 static, ``intermediate`` 90 + 8 moving, ``advanced`` 100 + 13 moving, ``map1`` 100 static,
``map2`` 100 + 13 moving (113), ``map3`` 150 + 25 moving (175), in a 264 m square. ``scale < 1`` shrinks the
square and the goal boundary by ``scale`` and the counts by ``scale²`` (same density). Each level has one
fixed layout (its own seed); goals and start yaw are random per episode.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.envs.aero.sensors import DepthCamera, DepthNoise, Lidar
from navlab.envs.aero.vehicle import Vehicle, VehicleParams, clip_scalar
from navlab.envs.aero.world import CLASS_MOVING, CLASS_TREE, World

__all__ = ["LEVELS", "Ch06Params", "SaferSACNavEnv", "reward_terms", "make_world", "lidar_paper_angles"]

#: level -> (static, moving, layout seed), at scale 1 (264 m square)
LEVELS: dict[str, tuple[int, int, int]] = {
    "elementary": (60, 0, 11),
    "intermediate": (90, 8, 12),
    "advanced": (100, 13, 13),
    "map1": (100, 0, 21),
    "map2": (100, 13, 22),
    "map3": (150, 25, 23),
}
CURRICULUM = ("elementary", "intermediate", "advanced")
VALIDATION = ("map1", "map2", "map3")


@dataclass
class Ch06Params:
    """Every parameter of the task (recorded with pretrained agents)."""

    level: str = "map2"
    scale: float = 1.0
    dt: float = 0.5
    max_steps: int = 400
    action_box: str = "base"
    alphas: tuple[float, float, float, float, float] = (300.0, 1.0, 0.2, 0.1, 0.2)
    goal_radius: float = 3.0
    z_start: float = 5.0
    z_max: float = 15.0
    v_base: tuple[float, float] = (0.5, 5.0)
    vz_max: float = 2.0
    omega_base: float = math.pi / 6
    radius_range: tuple[float, float] = (1.0, 3.0)
    height_range: tuple[float, float] = (18.0, 25.0)
    moving_speed_range: tuple[float, float] = (1.0, 3.0)
    camera_size: tuple[int, int] = (64, 36)
    camera_fov_deg: float = 90.0
    camera_range: float = 30.0
    depth_noise: bool = True
    lidar_rays: int = 128
    lidar_sectors: int = 32
    lidar_range: float = 20.0
    safety_radius: float = 0.4
    d_col: float = 10.0  # R_col acts below this distance (Eq. 2's "d_obs < 10")

    def __post_init__(self) -> None:
        if self.level not in LEVELS:
            raise ValueError(f"unknown level {self.level!r}; valid levels: {', '.join(LEVELS)}")
        if not 0.1 <= self.scale <= 1.0:
            raise ValueError(f"scale must lie in [0.1, 1], got {self.scale}")
        if self.action_box not in ("base", "envelope"):
            raise ValueError(f"action_box must be 'base' or 'envelope', got {self.action_box!r}")
        if len(self.alphas) != 5 or any(a < 0 for a in self.alphas):
            raise ValueError(f"alphas must be 5 non-negative weights (α1..α5), got {self.alphas}")
        if self.dt <= 0 or self.max_steps < 1:
            raise ValueError(f"need dt > 0 and max_steps >= 1, got dt={self.dt}, max_steps={self.max_steps}")
        self.alphas = tuple(float(a) for a in self.alphas)

    @property
    def map_half(self) -> float:
        return 132.0 * self.scale

    @property
    def goal_half(self) -> float:
        return 120.0 * self.scale

    def counts(self) -> tuple[int, int]:
        n_s, n_d, _ = LEVELS[self.level]
        k = self.scale ** 2
        return int(round(n_s * k)), int(round(n_d * k))

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def lidar_paper_angles(n_sectors: int = 32, fov_deg: float = 180.0) -> np.ndarray:
    """Sector-centre angles (rad) of the ``lidar`` observation, paper's sign (negative = left), left to right."""
    fov = math.radians(fov_deg)
    return -fov / 2 + (np.arange(n_sectors) + 0.5) * fov / n_sectors


def make_world(params: Ch06Params, seed: int | None = None) -> World:
    """The level's layout: non-overlapping tall cylinders (gap ≥ 2 m), none within 10 m of the start."""
    n_s, n_d = params.counts()
    rng = np.random.default_rng(LEVELS[params.level][2] if seed is None else seed)
    half = params.map_half
    rows: list[tuple[float, float, float, float]] = []
    tries = 0
    while len(rows) < n_s + n_d and tries < 200_000:
        tries += 1
        r = float(rng.uniform(*params.radius_range))
        x, y = rng.uniform(-half + r + 1, half - r - 1, size=2)
        if math.hypot(x, y) < 10.0 + r:
            continue
        if any(math.hypot(x - a, y - b) < r + c + 2.0 for a, b, c, _ in rows):
            continue
        rows.append((float(x), float(y), r, float(rng.uniform(*params.height_range))))
    vel = np.zeros((len(rows), 2))
    classes = np.full(len(rows), CLASS_TREE)
    moving = rng.choice(len(rows), size=min(n_d, len(rows)), replace=False) if n_d else np.zeros(0, int)
    ang = rng.uniform(0, 2 * math.pi, size=len(moving))
    speed = rng.uniform(*params.moving_speed_range, size=len(moving))
    vel[moving] = np.column_stack([np.cos(ang), np.sin(ang)]) * speed[:, None]
    classes[moving] = CLASS_MOVING
    return World(rows, None, cylinder_classes=classes, velocities=vel, bounds=(-half, half, -half, half))


def _line_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12))
    return float(np.linalg.norm(p - (a + t * ab)))


def reward_terms(*, d_prev: float, d_now: float, d_total: float, d_obs: float, dist_line: float, z: float,
                 z_goal: float, z_max: float, v_z: float, vz_max: float, omega: float, omega_max: float,
                 psi_deg: float, d_crash: float = 0.4, d_col: float = 10.0) -> dict[str, float]:
    """The five continuous terms of Eq. 2, literally (distances m, speeds m/s, ω rad/s, ψ degrees)."""
    r_goal = (d_prev - d_now) / d_total
    r_col = 1.0 - clip_scalar((d_obs - d_crash) / 5.0, 0.0, 1.0) if d_obs < d_col else 0.0
    r_pose = (clip_scalar(dist_line / 10.0, 0.0, 1.0) + 0.5 * clip_scalar((z - z_goal) / 5.0, 0.0, 1.0)
              + (abs(z) / z_max) ** 2)
    r_vel = (abs(v_z) / vz_max) ** 2 + abs(omega) / omega_max
    r_yaw = abs(psi_deg) / 90.0
    return {"R_goal": r_goal, "R_col": r_col, "R_pose": r_pose, "R_vel": r_vel, "R_yaw": r_yaw}


class SaferSACNavEnv(gym.Env):
    """SaferSAC's navigation task (see the module docstring for spaces, reward and episode end)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, params: Ch06Params | None = None, render_mode: str | None = None, **overrides: Any):
        if params is not None and overrides:
            raise ValueError("give either params or keyword overrides, not both")
        self.params = params if params is not None else Ch06Params(**overrides)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        p = self.params
        self.world_template = make_world(p)
        self.n_obstacles = len(self.world_template)
        W, H = p.camera_size
        self.camera = DepthCamera(W, H, p.camera_fov_deg, p.camera_range,
                                  noise=DepthNoise() if p.depth_noise else None)
        self.lidar = Lidar(p.lidar_rays, 180.0, p.lidar_range, p.lidar_sectors)
        w_lim = p.omega_base * (2.0 if p.action_box == "envelope" else 1.0)
        self.command_low = np.array([p.v_base[0], -p.vz_max, -w_lim])
        self.command_high = np.array([p.v_base[1], p.vz_max, w_lim])
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        big = np.float32(1e6)
        self.observation_space = spaces.Dict({
            "self": spaces.Box(np.array([0, -1, -1, -1, 0, -1], np.float32), np.array([2, 1, 1, 1, 1, 1], np.float32)),
            "lidar": spaces.Box(0.0, 1.0, (p.lidar_sectors,), np.float32),
            "planar": spaces.Box(0.0, p.camera_range, (H, W), np.float32),
            "perspective": spaces.Box(0.0, p.camera_range, (H, W), np.float32),
            "segmentation": spaces.Box(-1, self.n_obstacles, (H, W), np.int32),
            "pose": spaces.Box(-big, big, (7,), np.float32),
        })
        self.lidar_angles = lidar_paper_angles(p.lidar_sectors)
        self.world: World | None = None
        self.vehicle: Vehicle | None = None
        self._last_scan: np.ndarray | None = None
        self.path: list[np.ndarray] = []

    # ------------------------------------------------------------------ helpers
    def _goal_point(self) -> np.ndarray:
        g = self.params.goal_half
        for _ in range(1000):
            side, t = int(self.np_random.integers(4)), float(self.np_random.uniform(-g, g))
            xy = [(t, g), (t, -g), (g, t), (-g, t)][side]
            if self.world.surface_distance(xy[0], xy[1], self.params.z_start)[0] > self.params.goal_radius + 1.0:
                return np.array([xy[0], xy[1], self.params.z_start])
        raise RuntimeError("could not place a goal clear of obstacles")  # pragma: no cover

    def _heading_error(self) -> float:
        """ψ (rad), paper's sign: positive when the goal is to the right of the heading."""
        v = self.vehicle
        bearing = math.atan2(self.goal[1] - v.y, self.goal[0] - v.x)
        return -((bearing - v.yaw + math.pi) % (2 * math.pi) - math.pi)

    def _obs(self) -> dict[str, np.ndarray]:
        p, v = self.params, self.vehicle
        frame = self.camera.render_frame(self.world, v.position, v.yaw, rng=self.np_random, classes=False)
        ranges, _ = self.lidar.scan(self.world, v.position, v.yaw)
        self._last_scan = ranges
        sectors = self.lidar.sectors(ranges)[::-1]  # sensor order is right-to-left; ours left-to-right
        psi = self._heading_error()
        d_goal = float(np.linalg.norm(self.goal - v.position))
        self_state = np.array([
            min(d_goal / self.d_total, 2.0), math.sin(psi), math.cos(psi),
            clip_scalar((v.z - self.goal[2]) / p.z_max, -1, 1), clip_scalar(v.v / p.v_base[1], 0, 1),
            clip_scalar(v.vz / p.vz_max, -1, 1)], np.float32)
        return {
            "self": self_state,
            "lidar": np.clip(sectors / p.lidar_range, 0, 1).astype(np.float32),
            "planar": frame.planar.astype(np.float32),
            "perspective": frame.perspective.astype(np.float32),
            "segmentation": frame.instance.astype(np.int32),
            "pose": np.array([v.x, v.y, v.z, v.yaw, v.v * math.cos(v.yaw), v.v * math.sin(v.yaw), v.vz], np.float32),
        }

    def command(self, action: Any) -> np.ndarray:
        """Normalised action in [-1, 1]^3 → physical command ``(v_xy, v_z, ω)`` (m/s, m/s, rad/s)."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self.command_low + 0.5 * (a + 1.0) * (self.command_high - self.command_low)

    def action_for(self, command: Any) -> np.ndarray:
        """Physical command → normalised action (the inverse of :meth:`command`)."""
        c = np.asarray(command, dtype=np.float64)
        return (2.0 * (c - self.command_low) / (self.command_high - self.command_low) - 1.0).astype(np.float32)

    def clearance(self) -> float:
        """Ground-truth surface distance (m) from the vehicle to the nearest obstacle at its height."""
        v = self.vehicle
        return float(self.world.surface_distance(v.x, v.y, v.z)[0])

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        p = self.params
        self.world = self.world_template.copy()
        vp = VehicleParams(safety_radius=p.safety_radius, max_speed=p.v_base[1], max_vz=p.vz_max,
                           max_yaw_rate=2 * p.omega_base, z_max=p.z_max)
        self.vehicle = Vehicle(0.0, 0.0, p.z_start, float(self.np_random.uniform(-math.pi, math.pi)), params=vp)
        self.start = self.vehicle.position.copy()
        self.goal = self._goal_point()
        self.d_total = float(np.linalg.norm(self.goal - self.start))
        self.d_prev = self.d_total
        self.steps, self.path_length = 0, 0.0
        self.path = [self.start.copy()]
        return self._obs(), {"d_goal": self.d_total, "shortest": self.d_total, "d_min": self.clearance()}

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        if self.vehicle is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,):
            raise ValueError(f"action must have shape (3,) = (v_xy, v_z, omega), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        if np.any(np.abs(a) > 1 + 1e-5):
            raise ValueError(f"action {a.tolist()} is outside the action space [-1, 1]^3")
        p, v = self.params, self.vehicle
        before = v.position.copy()
        a = self.command(a)  # physical (v_xy, v_z, ω), paper's sign
        report = v.step((float(a[0]), float(a[1]), -float(a[2])), p.dt, self.world, move_world=True)
        self.steps += 1
        self.path_length += float(np.linalg.norm(v.position - before))
        self.path.append(v.position.copy())
        d_goal = float(np.linalg.norm(self.goal - v.position))
        d_obs = self.clearance()
        outside = abs(v.x) > p.map_half or abs(v.y) > p.map_half
        reached = d_goal < p.goal_radius and not report.collided
        terms = reward_terms(d_prev=self.d_prev, d_now=d_goal, d_total=self.d_total, d_obs=d_obs,
                             dist_line=_line_distance(v.position[:2], self.start[:2], self.goal[:2]), z=v.z,
                             z_goal=self.goal[2], z_max=p.z_max, v_z=float(a[1]), vz_max=p.vz_max,
                             omega=float(a[2]), omega_max=p.omega_base, psi_deg=math.degrees(self._heading_error()),
                             d_crash=p.safety_radius, d_col=p.d_col)
        self.d_prev = d_goal
        if reached:
            reward, outcome = 10.0, "target_reached"
        elif report.collided:
            reward, outcome = -20.0, "collision"
        elif outside:
            reward, outcome = -10.0, "exited_workspace"
        else:
            a1, a2, a3, a4, a5 = p.alphas
            reward = (a1 * terms["R_goal"] - a2 * terms["R_col"] - a3 * terms["R_pose"] - a4 * terms["R_vel"]
                      - a5 * terms["R_yaw"])  # Eq. 2
            outcome = None
        terminated = outcome is not None
        truncated = not terminated and self.steps >= p.max_steps
        if truncated:
            outcome = "step_limit"
        info = {"d_min": d_obs, "collision": bool(report.collided), "d_goal": d_goal,
                "is_success": bool(reached), "outcome": outcome, "path_length": self.path_length,
                "shortest": self.d_total, "time": self.steps * p.dt, "terms": terms, "command": a}
        obs = self._obs()
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ drawing
    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.vehicle is None:
            raise RuntimeError("call reset() before render()")
        from navlab.envs._render import figure_to_rgb, new_figure

        fig = new_figure((5, 5), dpi=80)
        ax = fig.add_subplot(111)
        v, w = self.vehicle, self.world
        for (x, y, r, _), cls in zip(w.cylinders, w.classes):
            ax.add_patch(_circle((x, y), r, "tab:red" if cls == CLASS_MOVING else "tab:green"))
        if self._last_scan is not None:
            ang = v.yaw + self.lidar.angles
            ax.plot(np.c_[np.full_like(ang, v.x), v.x + self._last_scan * np.cos(ang)].T,
                    np.c_[np.full_like(ang, v.y), v.y + self._last_scan * np.sin(ang)].T, color="0.6", lw=0.3)
        path = np.array(self.path)
        ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1)
        ax.plot(*self.goal[:2], marker="*", color="gold", ms=14, mec="k")
        ax.plot(v.x, v.y, marker="o", color="tab:blue")
        ax.arrow(v.x, v.y, 4 * math.cos(v.yaw), 4 * math.sin(v.yaw), width=0.4, color="tab:blue")
        h = self.params.map_half
        ax.set_xlim(-h, h)
        ax.set_ylim(-h, h)
        ax.set_aspect("equal")
        ax.set_title(f"{self.params.level}  t={self.steps * self.params.dt:.1f} s")
        return figure_to_rgb(fig)


def _circle(xy: tuple[float, float], r: float, color: str) -> Any:
    from matplotlib.patches import Circle

    return Circle(xy, r, color=color, alpha=0.7)


def _register() -> None:
    from navlab.envs import register

    # the registered default is the cheap quick-budget map (0.4 scale); Ch06Params() itself is the paper's size
    register("navlab/SaferSACNav-v0", "navlab.envs.aero.ch06:SaferSACNavEnv", {"level": "map2", "scale": 0.4})


_register()
