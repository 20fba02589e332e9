"""``AeroForestEnv``: fly a drone through a forest from depth images (Tu & Juang 2023, §4.3, §5.2).

The drone flies forward at a constant speed through a seeded forest (a walled arena of trees,
:func:`~navlab.envs.aero.world.forest`); every ``dt`` seconds it looks through a level depth camera
and picks one of the 25 cells of a 5 × 5 grid over the image to fly towards.

Observation space
    ``Box(0, 255, (1, H, W), uint8)``: the perspective depth image, ``round(255·d/max_range)``
    (0 = touching, 255 = nothing within ``max_range``). Channel-first so that SB3's ``CnnPolicy``
    treats it as an image.

Action space
    ``Discrete(N²)``, N = 5. Action ``a = j·N + i`` is the grid cell in column ``i`` (from the
    image's left) and row ``j`` (from its top): the drone turns by
    ``θ_i = (FOV_h/N)·(i − (N−1)/2)`` to the right and climbs at ``−φ_j`` with
    ``φ_j = (FOV_v/N)·(j − (N−1)/2)`` (positive = below the horizon), i.e. it heads for the cell's
    centre. This is the evident intent of the paper's Eqs. 11–12, which as printed
    (``FOV/N²·(i − (N² − 1))/2`` with ``i ∈ {0..(N²−1)/2}``) give only negative angles; both forms
    are in :func:`angles_printed` and :func:`angles_corrected`. The turn is commanded as a yaw rate
    ``θ_i/dt`` and the climb as ``vz = −v·tan(φ_j)``, followed through the vehicle's first-order lag.

Reward (our reading of §5.2, Figs. 35–36, 38)
    The share of *far* pixels (perspective depth ≥ ``far_m``) in the image cell of the chosen action,
    measured in the image on which the action was chosen: +1 when the cell the drone heads into is
    empty. A collision gives ``collision_penalty`` instead and ends the episode.

Episode end
    Terminated on a collision (an obstacle or the ground closer than the vehicle's safety radius);
    truncated after ``max_steps`` steps (300: the claims' "collision-free 300-step flight"). There is
    no goal: the drone flies until it collides or the step limit.

Starts
    ``reset()`` draws a fresh forest and heading from the env's generator; ``reset(options={"start": k})``
    gives the fixed start ``k`` (forest seed ``start_base + k``, heading from the same seed), which the
    experiment uses for its evaluation set. The start is the arena's centre, kept free of trees.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.envs.aero.sensors import ColorCamera, DepthCamera
from navlab.envs.aero.vehicle import Vehicle, VehicleParams
from navlab.envs.aero.world import CLASS_NAMES, ForestSpec, World, forest


@dataclass(frozen=True)
class AeroForestParams:
    """Everything that defines the task (recorded with every pretrained agent).

    Image 36 × 64 (the paper's 320 × 180 at a fifth of the size, same 16:9 aspect); horizontal field
    of view 90° (AirSim's default camera); range 20 m; pixels at ≥ ``far_m`` = 6 m count as free.
    Speed 2 m/s and ``dt`` = 0.5 s: 1 m per step, 300 m for a full flight.
    """

    width: int = 64
    height: int = 36
    fov_deg: float = 90.0
    max_range: float = 20.0
    far_m: float = 6.0
    grid: int = 5
    speed: float = 2.0
    dt: float = 0.5
    altitude: float = 3.0
    max_steps: int = 300
    collision_penalty: float = -1.0
    observation: str = "depth"  # the state: "depth" (§4.2, §6; the chapter's) or "rgb" (§4.3's colour image)
    start_base: int = 100_000
    forest: ForestSpec = field(default_factory=ForestSpec)
    vehicle: VehicleParams = field(default_factory=VehicleParams)

    def to_dict(self) -> dict:
        return asdict(self)


def angles_corrected(fov_h_deg: float, fov_v_deg: float, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """θ_i, φ_j (degrees) of the corrected Eqs. 11–12: ``(FOV/N)·(k − (N−1)/2)``, k = 0..N−1."""
    k = np.arange(n)
    return fov_h_deg / n * (k - (n - 1) / 2), fov_v_deg / n * (k - (n - 1) / 2)


def angles_printed(fov_h_deg: float, fov_v_deg: float, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """θ_i, φ_j (degrees) of Eqs. 11–12 *as printed*: ``FOV/N² × (i − (N² − 1))/2`` for
    ``i ∈ {0, …, (N² − 1)/2}``; every angle is ≤ 0, which cannot be the intent."""
    i = np.arange((n * n - 1) // 2 + 1)
    return fov_h_deg / n**2 * (i - (n * n - 1)) / 2, fov_v_deg / n**2 * (i - (n * n - 1)) / 2


def cell_free_share(depth: np.ndarray, far_m: float, grid: int = 5) -> np.ndarray:
    """(grid, grid) share of pixels at depth ≥ ``far_m`` per cell (rows from the top, columns from
    the left). Cells split the image as evenly as integer pixel bounds allow.

    One float64 image is counted by a compiled kernel; the same values, bit for bit, as the numpy
    :func:`navlab.envs.aero.reference.cell_free_share_numpy` (which serves every other input)."""
    d = np.asarray(depth)
    H, W = d.shape[-2:]
    rb, cb, area, increasing = _cells(H, W, grid)
    if d.ndim != 2 or d.dtype != np.float64 or not increasing:
        from navlab.envs.aero.reference import cell_free_share_numpy

        return cell_free_share_numpy(depth, far_m, grid)
    from navlab.envs.aero import _fast

    out = np.empty((grid, grid))
    _fast.cell_free_share(d, float(far_m), rb, cb, area, out)
    return out


_CELLS: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray, np.ndarray, bool]] = {}


def _cells(H: int, W: int, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Row and column bounds, the (grid, grid) cell areas of an H × W image, and whether every cell is
    non-empty (cached)."""
    key = (int(H), int(W), int(grid))
    if key not in _CELLS:
        rb = np.linspace(0, H, grid + 1).round().astype(int)
        cb = np.linspace(0, W, grid + 1).round().astype(int)
        increasing = bool(np.all(np.diff(rb) > 0) and np.all(np.diff(cb) > 0))
        _CELLS[key] = (rb, cb, np.diff(rb)[:, None] * np.diff(cb)[None, :], increasing)
    return _CELLS[key]


class AeroForestEnv(gym.Env):
    """Depth-image drone flight through a forest (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, params: AeroForestParams | None = None, render_mode: str | None = None,
                 world: World | None = None, **overrides: Any) -> None:
        params = params or AeroForestParams()
        if overrides:
            params = replace(params, **overrides)
        if params.grid < 1 or params.grid > min(params.width, params.height):
            raise ValueError(f"grid must lie in 1..{min(params.width, params.height)}, got {params.grid}")
        if not 0 < params.far_m <= params.max_range:
            raise ValueError(f"far_m must lie in (0, max_range={params.max_range}], got {params.far_m}")
        if params.max_steps < 1 or params.dt <= 0 or params.speed <= 0:
            raise ValueError("max_steps, dt and speed must be positive")
        if params.observation not in ("depth", "rgb"):
            raise ValueError(f"observation must be 'depth' or 'rgb', got {params.observation!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.params = params
        self.render_mode = render_mode
        self.camera = DepthCamera(params.width, params.height, params.fov_deg, params.max_range)
        self.theta_deg, self.phi_deg = angles_corrected(params.fov_deg, self.camera.fov_v_deg, params.grid)
        self.color_camera = (ColorCamera(params.width, params.height, params.fov_deg, params.max_range)
                             if params.observation == "rgb" else None)
        channels = 3 if params.observation == "rgb" else 1  # channel-first images, as SB3's CnnPolicy reads them
        self.observation_space = spaces.Box(0, 255, (channels, params.height, params.width), dtype=np.uint8)
        self.action_space = spaces.Discrete(params.grid**2)
        self._fixed_world = world
        self.world: World = world.copy() if world is not None else forest(0, params.forest)
        self.vehicle = Vehicle(params=replace(params.vehicle))
        self._depth = np.zeros((params.height, params.width))
        self._labels = np.zeros((params.height, params.width), dtype=np.int32)
        self.steps = 0
        self.distance = 0.0
        self.trajectory: list[tuple[float, float, float]] = []
        self._was_reset = False

    # -- helpers -------------------------------------------------------------------------------
    def action_angles(self, action: int) -> tuple[float, float]:
        """(θ to the right, φ below the horizon) in degrees for ``action``."""
        n = self.params.grid
        return float(self.theta_deg[action % n]), float(self.phi_deg[action // n])

    def cell_rewards(self, depth: np.ndarray | None = None) -> np.ndarray:
        """(grid, grid) reward of each action's cell in ``depth`` (default: the current image)."""
        return cell_free_share(self._depth if depth is None else depth, self.params.far_m, self.params.grid)

    def _observe(self) -> np.ndarray:
        v = self.vehicle
        if self.color_camera is not None:  # the RGB state: rewards still read the depth image (§4.3)
            frame = self.camera.render_frame(self.world, (v.x, v.y, v.z), v.yaw, classes=True)
            self._depth, self._labels = frame.perspective, frame.instance
            return np.ascontiguousarray(self.color_camera.colorize(frame).transpose(2, 0, 1))
        planar, persp, labels = self.camera.render(self.world, (v.x, v.y, v.z), v.yaw)
        self._depth, self._labels = persp, labels
        return self.depth_to_obs(persp)

    def rgb_view(self) -> np.ndarray:
        """The first-person colour image (H, W, 3) uint8 of the current pose (whatever the state is)."""
        v = self.vehicle
        cam = self.color_camera or ColorCamera(self.params.width, self.params.height, self.params.fov_deg,
                                               self.params.max_range)
        return cam.render(self.world, (v.x, v.y, v.z), v.yaw)

    def depth_to_obs(self, depth: np.ndarray) -> np.ndarray:
        """(H, W) metres → (1, H, W) uint8 observation (compiled for a float64 image; the same bytes as
        :func:`navlab.envs.aero.reference.depth_to_obs_numpy`)."""
        d = np.asarray(depth)
        if d.ndim != 2 or d.dtype != np.float64:
            from navlab.envs.aero.reference import depth_to_obs_numpy

            return depth_to_obs_numpy(d, self.params.max_range)
        from navlab.envs.aero import _fast

        out = np.empty((1,) + d.shape, np.uint8)
        _fast.depth_to_uint8(d, float(self.params.max_range), out[0])
        return out

    @property
    def depth(self) -> np.ndarray:
        """The current perspective depth image (H, W), metres."""
        return self._depth

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        p = self.params
        options = options or {}
        start = options.get("start")
        if start is not None:
            if int(start) < 0:
                raise ValueError(f"start must be a non-negative integer, got {start!r}")
            rng = np.random.default_rng(p.start_base + int(start))
        else:
            rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        if self._fixed_world is not None:
            self.world = self._fixed_world.copy()
        else:
            self.world = forest(rng, p.forest)
        yaw = float(options.get("yaw", rng.uniform(-math.pi, math.pi)))
        x, y = options.get("xy", (0.0, 0.0))
        self.vehicle = Vehicle(x=float(x), y=float(y), z=float(options.get("altitude", p.altitude)), yaw=yaw,
                               v=p.speed, params=replace(p.vehicle))
        self.steps, self.distance = 0, 0.0
        self.trajectory = [(self.vehicle.x, self.vehicle.y, self.vehicle.z)]
        obs = self._observe()
        self._was_reset = True
        return obs, self._info(False, -1)

    def step(self, action):
        if not self._was_reset:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0..{self.action_space.n - 1}, got {action!r}")
        p = self.params
        a = int(action)
        theta, phi = self.action_angles(a)
        reward = float(self.cell_rewards()[a // p.grid, a % p.grid])
        command = (p.speed, -p.speed * math.tan(math.radians(phi)), -math.radians(theta) / p.dt)
        x0, y0, z0 = self.vehicle.x, self.vehicle.y, self.vehicle.z
        report = self.vehicle.step(command, p.dt, self.world, move_world=bool(np.any(self.world.velocities)))
        v = self.vehicle
        self.distance += math.dist((x0, y0, z0), (v.x, v.y, v.z))
        self.steps += 1
        self.trajectory.append((v.x, v.y, v.z))
        terminated = report.collided
        if terminated:
            reward = p.collision_penalty
        truncated = (not terminated) and self.steps >= p.max_steps
        obs = self._observe()
        return obs, reward, terminated, truncated, self._info(report.collided, report.hit_id)

    def _info(self, collided: bool, hit_id: int) -> dict:
        v = self.vehicle
        if hit_id == 0:
            hit_class = "ground"
        elif hit_id > 0:
            hit_class = CLASS_NAMES[int(self.world.classes[hit_id - 1])]
        else:
            hit_class = ""
        return {"collided": bool(collided), "hit": hit_class, "distance": self.distance, "steps": self.steps,
                "position": (v.x, v.y, v.z), "yaw": v.yaw}

    # -- rendering (matplotlib, no navlab.plotting) -----------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.render_rgb()

    def render_rgb(self, dpi: int = 80) -> np.ndarray:
        """Top view (obstacles, vehicle, camera fan, trajectory) beside the depth image with its
        5 × 5 grid and per-cell reward, as an (h, w, 3) uint8 array."""
        if not self._was_reset:
            raise RuntimeError("call reset() before render(): there is no flight to draw yet")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle, Polygon

        p, v, w = self.params, self.vehicle, self.world
        fig = Figure(figsize=(9, 3.6), dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        ax, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
        colours = {2: "#2e7d32", 3: "#616161", 4: "#c62828"}
        for k, (cx, cy, r, _h) in enumerate(w.cylinders):
            ax.add_patch(Circle((cx, cy), r, color=colours.get(int(w.classes[k]), "k")))
        for k, (bx, by, hl, hw, yaw, _h) in enumerate(w.boxes):
            c, s = math.cos(yaw), math.sin(yaw)
            corners = [(bx + c * dx - s * dy, by + s * dx + c * dy) for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]
            ax.add_patch(Polygon(corners, color=colours[3]))
        half = math.radians(p.fov_deg) / 2
        fan = [(v.x, v.y)] + [(v.x + p.max_range * math.cos(v.yaw + a), v.y + p.max_range * math.sin(v.yaw + a))
                              for a in np.linspace(-half, half, 9)]
        ax.add_patch(Polygon(fan, closed=True, alpha=0.15, color="tab:blue"))
        tr = np.asarray(self.trajectory)
        ax.plot(tr[:, 0], tr[:, 1], "-", color="tab:blue", lw=1)
        ax.plot([v.x], [v.y], "o", color="tab:blue")
        xmin, xmax, ymin, ymax = w.bounds
        ax.set_xlim(xmin - 2, xmax + 2)
        ax.set_ylim(ymin - 2, ymax + 2)
        ax.set_aspect("equal")
        ax.set_title(f"top view  step {self.steps}  {self.distance:.0f} m", fontsize=9)
        ax2.imshow(self._depth, cmap="viridis_r", vmin=0, vmax=p.max_range)
        H, W = self._depth.shape
        rb = np.linspace(0, H, p.grid + 1).round()
        cb = np.linspace(0, W, p.grid + 1).round()
        for r in rb:
            ax2.axhline(r - 0.5, color="w", lw=0.6)
        for c in cb:
            ax2.axvline(c - 0.5, color="w", lw=0.6)
        cells = self.cell_rewards()
        for j in range(p.grid):
            for i in range(p.grid):
                ax2.text((cb[i] + cb[i + 1]) / 2 - 0.5, (rb[j] + rb[j + 1]) / 2 - 0.5, f"{cells[j, i]:.2f}",
                         ha="center", va="center", fontsize=7, color="w")
        ax2.set_title(f"depth (yellow = near; free ≥ {p.far_m:g} m)  altitude {v.z:.1f} m", fontsize=9)
        ax2.set_xticks([])
        ax2.set_yticks([])
        fig.tight_layout()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _register() -> None:
    from navlab.envs import register

    register("navlab/AeroForest-v0", "navlab.envs.aero.forest_flight:AeroForestEnv")


_register()
