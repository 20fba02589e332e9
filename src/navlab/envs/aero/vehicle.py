"""A point-mass multirotor flown by velocity commands.

State: position ``(x, y, z)`` (m), ``yaw`` (rad, counter-clockwise from +x), forward speed ``v``
(m/s, along the yaw direction), vertical speed ``vz`` (m/s) and ``yaw_rate`` (rad/s). Commands
``(v, vz, yaw_rate)`` are followed through a first-order lag with time constant ``tau`` (s):
``ẋ = (u − x)/tau``, integrated exactly over each substep.

**No tunnelling.** :meth:`Vehicle.step` splits ``dt`` into substeps so short that, relative to the
fastest obstacle, the vehicle moves at most ``max_substep`` (m) per substep (default: half the
safety radius); a collision is checked after every substep.

**Collision**: the surface distance to an obstacle at the vehicle's height (obstacles whose top is
below ``z − safety_radius`` ignored) is below ``safety_radius``, or the height above the ground is.
``z`` is clamped to ``z_max`` (a geofence ceiling: the vertical speed is cut there).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from navlab.envs.aero.world import ID_GROUND, ID_NONE, World


def clip_scalar(x, lo: float, hi: float):
    """``float(np.clip(x, lo, hi))`` without numpy's per-call cost, for a Python or numpy float (or int) ``x``:
    numpy's scalar clip is ``min(max(x, lo), hi)`` with ``max(a, b) = a if a >= b else b``, ``min(a, b) = a if
    a <= b else b`` (NaN kept), done here in the same order, so the value is the same bit for bit (signed zeros
    included; ``tests/test_aero_fast_paths.py`` checks). Anything else goes to numpy."""
    if isinstance(x, (float, int)) and not isinstance(x, bool) and all(isinstance(b, (float, int)) for b in (lo, hi)):
        if x != x:
            return float(x)
        x = x if x >= lo else lo
        return float(x if x <= hi else hi)
    return float(np.clip(x, lo, hi))


_EMPTY = np.zeros(0)
_EMPTY2 = np.zeros((0, 2))
_EMPTY4 = np.zeros((0, 4))
_EMPTY6 = np.zeros((0, 6))
_NO_IDS = np.zeros(0, dtype=np.int32)


@dataclass
class VehicleParams:
    tau: float = 0.3
    safety_radius: float = 0.4
    max_speed: float = 5.0
    max_vz: float = 2.0
    max_yaw_rate: float = math.radians(120)
    z_max: float = 10.0
    max_substep: float | None = None  # default safety_radius / 2

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class StepReport:
    collided: bool
    hit_id: int  # instance id, ID_GROUND, or ID_NONE
    clearance: float  # smallest surface distance met during the step (m)
    substeps: int


@dataclass
class Vehicle:
    x: float = 0.0
    y: float = 0.0
    z: float = 3.0
    yaw: float = 0.0
    v: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0
    params: VehicleParams = field(default_factory=VehicleParams)

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def state(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z, self.yaw, self.v, self.vz, self.yaw_rate])

    def step(self, command: tuple[float, float, float], dt: float, world: World | None = None,
             move_world: bool = False) -> StepReport:
        """Follow ``command = (v, vz, yaw_rate)`` for ``dt`` seconds (substepped).

        With ``move_world`` the world's moving cylinders advance in the same substeps. The step
        stops at the first substep that collides.
        """
        if dt <= 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if world is not None and not world.terrain.flat:
            from navlab.envs.aero.reference import vehicle_step_numpy

            return vehicle_step_numpy(self, command, dt, world, move_world)
        p = self.params
        u_v = clip_scalar(command[0], -p.max_speed, p.max_speed)
        u_vz = clip_scalar(command[1], -p.max_vz, p.max_vz)
        u_w = clip_scalar(command[2], -p.max_yaw_rate, p.max_yaw_rate)
        obstacle_speed = 0.0
        if world is not None and move_world and world.n_cylinders:
            obstacle_speed = float(np.max(np.hypot(world.velocities[:, 0], world.velocities[:, 1])))
        speed = math.hypot(max(abs(self.v), abs(u_v)), max(abs(self.vz), abs(u_vz))) + obstacle_speed
        max_sub = p.max_substep or p.safety_radius / 2
        n = max(1, int(math.ceil(speed * dt / max_sub)))
        h = dt / n
        k = 1.0 - math.exp(-h / p.tau) if p.tau > 0 else 1.0
        # the substeps, compiled (navlab.envs.aero._fast.fly): bit-identical to the Python loop of
        # navlab.envs.aero.reference.vehicle_step_numpy, which stays the path for worlds with terrain
        from navlab.envs.aero import _fast

        state = np.array([self.x, self.y, self.z, self.yaw, self.v, self.vz, self.yaw_rate])
        if world is None:
            w, cyl, vel, box, bcs, bsn, ids = None, _EMPTY4, _EMPTY2, _EMPTY6, _EMPTY, _EMPTY, _NO_IDS
            bounds, t = (0.0, 1.0, 0.0, 1.0), 0.0
        else:
            w, cyl, vel, box, ids = world, world.cylinders, world.velocities, world.boxes, world.ids
            bounds, t = world.bounds, world.time
            bcs, bsn = (np.cos(box[:, 4]), np.sin(box[:, 4])) if len(box) else (_EMPTY, _EMPTY)
        move = w is not None and bool(move_world)
        collided, hit, clearance, done, t = _fast.fly(
            state, u_v, u_vz, u_w, n, h, k, float(p.z_max), float(p.safety_radius), w is not None, move,
            cyl, vel, box, bcs, bsn, ids, *(float(b) for b in bounds), float(t))
        self.x, self.y, self.z, self.yaw, self.v, self.vz, self.yaw_rate = (float(q) for q in state)
        if move:
            w.time = t
        if collided:
            return StepReport(True, int(hit), float(clearance), int(done))
        return StepReport(False, ID_NONE, float(clearance), int(done))
