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
        p = self.params
        u_v = float(np.clip(command[0], -p.max_speed, p.max_speed))
        u_vz = float(np.clip(command[1], -p.max_vz, p.max_vz))
        u_w = float(np.clip(command[2], -p.max_yaw_rate, p.max_yaw_rate))
        obstacle_speed = 0.0
        if world is not None and move_world and world.n_cylinders:
            obstacle_speed = float(np.max(np.hypot(world.velocities[:, 0], world.velocities[:, 1])))
        speed = math.hypot(max(abs(self.v), abs(u_v)), max(abs(self.vz), abs(u_vz))) + obstacle_speed
        max_sub = p.max_substep or p.safety_radius / 2
        n = max(1, int(math.ceil(speed * dt / max_sub)))
        h = dt / n
        k = 1.0 - math.exp(-h / p.tau) if p.tau > 0 else 1.0
        clearance = math.inf
        for i in range(n):
            if world is not None and move_world:
                world.step(h)
            v0, vz0, w0 = self.v, self.vz, self.yaw_rate
            self.v += (u_v - self.v) * k
            self.vz += (u_vz - self.vz) * k
            self.yaw_rate += (u_w - self.yaw_rate) * k
            # trapezoid over the substep
            yaw_mid = self.yaw + 0.5 * h * (w0 + self.yaw_rate) / 2
            vm = 0.5 * (v0 + self.v)
            self.x += vm * math.cos(yaw_mid) * h
            self.y += vm * math.sin(yaw_mid) * h
            self.z += 0.5 * (vz0 + self.vz) * h
            self.yaw = (self.yaw + 0.5 * (w0 + self.yaw_rate) * h + math.pi) % (2 * math.pi) - math.pi
            if self.z > p.z_max:
                self.z, self.vz = p.z_max, min(self.vz, 0.0)
            if world is not None:
                d, hid = world.surface_distance(self.x, self.y, self.z - p.safety_radius)
                g = self.z - world.ground_height(self.x, self.y)
                if g < d:
                    d, hid = g, ID_GROUND
                clearance = min(clearance, d)
                if d < p.safety_radius:
                    return StepReport(True, hid, clearance, i + 1)
        return StepReport(False, ID_NONE, clearance, n)
