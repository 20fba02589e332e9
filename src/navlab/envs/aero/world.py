"""The 2.5D world of chapters 02 and 06: vertical prisms standing on a plane.

Obstacles are *prisms*: their footprint is a 2D shape and they rise from the ground (z = 0) to a
height ``h``. Two footprints exist:

* cylinders ``(x, y, radius, height)`` (trees, poles, moving obstacles);
* yaw-rotated boxes ``(x, y, half_length, half_width, yaw, height)`` (walls, buildings), ``yaw`` in
  radians counter-clockwise from +x, ``half_length`` along the box's own x axis.

Every obstacle has an **instance id** (unique, ≥ 1; cylinders first, then boxes) and a **class**
(:data:`CLASS_TREE`, :data:`CLASS_WALL`, :data:`CLASS_MOVING`). Label images use the reserved ids
:data:`ID_NONE` (nothing within range, sky) and :data:`ID_GROUND`.

Cylinders may move at constant velocity (``velocities``, m/s), bouncing off the world's ``bounds``
(chapter 06's dynamic obstacles); :meth:`World.step` advances them.

The ground is flat at z = 0 unless a :class:`Terrain` is given (the paper's "undulating terrain",
§5.2 Fig. 37): a gentle sum of two sines, ``z = a·sin(2πx/λ)·sin(2πy/λ)``. Obstacles stand on
z = 0 regardless (their base is buried where the ground rises); only the vehicle's ground clearance
and the camera's ground pixels see the terrain.

Units: metres, seconds, radians. A prism's shape makes ray casting a column-wise 2D test plus a
height test (see :mod:`navlab.envs.aero.sensors`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

ID_NONE = -1  # nothing within range (sky)
ID_GROUND = 0  # the ground plane
CLASS_NONE = 0
CLASS_GROUND = 1
CLASS_TREE = 2
CLASS_WALL = 3
CLASS_MOVING = 4
CLASS_NAMES = {CLASS_NONE: "none", CLASS_GROUND: "ground", CLASS_TREE: "tree", CLASS_WALL: "wall",
               CLASS_MOVING: "moving"}


@dataclass(frozen=True)
class Terrain:
    """Gentle terrain ``z = amplitude · sin(2πx/wavelength) · sin(2πy/wavelength)`` (metres)."""

    amplitude: float = 0.0
    wavelength: float = 40.0

    def __post_init__(self) -> None:
        if self.amplitude < 0 or self.wavelength <= 0:
            raise ValueError(f"terrain needs amplitude >= 0 and wavelength > 0, got {self}")

    @property
    def flat(self) -> bool:
        return self.amplitude == 0.0

    def height(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray | float:
        if self.flat:
            return np.zeros_like(np.asarray(x, dtype=float)) if np.ndim(x) else 0.0
        k = 2 * math.pi / self.wavelength
        return self.amplitude * np.sin(k * np.asarray(x)) * np.sin(k * np.asarray(y))


_NO_ROWS = np.zeros(0)


def _as_rows(values: Iterable[Sequence[float]] | np.ndarray | None, width: int, what: str) -> np.ndarray:
    if values is None:
        return np.zeros((0, width))
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float)
    if arr.size == 0:
        return np.zeros((0, width))
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{what} must be rows of {width} numbers, got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} contain non-finite values")
    return arr.copy()


class World:
    """Vertical prisms on a plane.

    Args:
        cylinders: rows ``(x, y, radius, height)``; radius and height > 0.
        boxes: rows ``(x, y, half_length, half_width, yaw, height)``; half sizes and height > 0.
        cylinder_classes / box_classes: one class per obstacle (default: trees for cylinders,
            walls for boxes; cylinders with a non-zero velocity default to :data:`CLASS_MOVING`).
        velocities: ``(n_cylinders, 2)`` m/s, or None (all static).
        bounds: ``(xmin, xmax, ymin, ymax)`` of the flying area (moving cylinders bounce off it);
            default: the obstacles' extent plus 5 m.
        terrain: the ground (default flat).

    Attributes:
        cylinders (n, 4), boxes (m, 6), velocities (n, 2), classes (n + m,), ids (n + m,) with
        ``ids = 1 .. n + m``.
    """

    def __init__(
        self,
        cylinders: Iterable[Sequence[float]] | np.ndarray | None = None,
        boxes: Iterable[Sequence[float]] | np.ndarray | None = None,
        *,
        cylinder_classes: Sequence[int] | None = None,
        box_classes: Sequence[int] | None = None,
        velocities: Iterable[Sequence[float]] | np.ndarray | None = None,
        bounds: Sequence[float] | None = None,
        terrain: Terrain | None = None,
    ) -> None:
        self.cylinders = _as_rows(cylinders, 4, "cylinders (x, y, radius, height)")
        self.boxes = _as_rows(boxes, 6, "boxes (x, y, half_length, half_width, yaw, height)")
        if np.any(self.cylinders[:, 2:4] <= 0):
            raise ValueError("every cylinder needs radius > 0 and height > 0")
        if np.any(self.boxes[:, [2, 3, 5]] <= 0):
            raise ValueError("every box needs half_length, half_width and height > 0")
        n, m = len(self.cylinders), len(self.boxes)
        self.velocities = _as_rows(velocities, 2, "velocities (vx, vy)") if velocities is not None else np.zeros((n, 2))
        if len(self.velocities) != n:
            raise ValueError(f"velocities need one row per cylinder ({n}), got {len(self.velocities)}")
        moving = np.any(self.velocities != 0, axis=1)
        cc = (np.where(moving, CLASS_MOVING, CLASS_TREE) if cylinder_classes is None
              else np.asarray(cylinder_classes, dtype=int))
        bc = np.full(m, CLASS_WALL) if box_classes is None else np.asarray(box_classes, dtype=int)
        if len(cc) != n or len(bc) != m:
            raise ValueError("cylinder_classes / box_classes need one class per obstacle")
        self.classes = np.concatenate([cc, bc]).astype(np.int32)
        self.ids = np.arange(1, n + m + 1, dtype=np.int32)
        self.terrain = terrain or Terrain()
        if bounds is None:
            pts = np.concatenate([self.cylinders[:, :2], self.boxes[:, :2]]) if n + m else np.zeros((1, 2))
            reach = np.concatenate([self.cylinders[:, 2], np.hypot(self.boxes[:, 2], self.boxes[:, 3])]) if n + m else np.zeros(1)
            bounds = (float(np.min(pts[:, 0] - reach) - 5), float(np.max(pts[:, 0] + reach) + 5),
                      float(np.min(pts[:, 1] - reach) - 5), float(np.max(pts[:, 1] + reach) + 5))
        self.bounds = tuple(float(b) for b in bounds)
        if not (self.bounds[0] < self.bounds[1] and self.bounds[2] < self.bounds[3]):
            raise ValueError(f"bounds must be (xmin, xmax, ymin, ymax) with min < max, got {bounds}")
        self.time = 0.0

    # -- facts ---------------------------------------------------------------------------------
    @property
    def n_cylinders(self) -> int:
        return len(self.cylinders)

    @property
    def n_boxes(self) -> int:
        return len(self.boxes)

    def __len__(self) -> int:
        return self.n_cylinders + self.n_boxes

    def __repr__(self) -> str:
        return f"World({self.n_cylinders} cylinders, {self.n_boxes} boxes, bounds={self.bounds})"

    def class_image(self, instance: np.ndarray) -> np.ndarray:
        """Class labels for an instance-id image (:data:`ID_NONE` → none, :data:`ID_GROUND` → ground)."""
        lut = np.concatenate([[CLASS_NONE, CLASS_GROUND], self.classes]).astype(np.int32)
        return lut[np.asarray(instance) + 1]

    def copy(self) -> "World":
        w = World(self.cylinders, self.boxes, cylinder_classes=self.classes[: self.n_cylinders],
                  box_classes=self.classes[self.n_cylinders:], velocities=self.velocities,
                  bounds=self.bounds, terrain=self.terrain)
        w.time = self.time
        return w

    def to_dict(self) -> dict:
        return {"cylinders": self.cylinders.tolist(), "boxes": self.boxes.tolist(),
                "classes": self.classes.tolist(), "velocities": self.velocities.tolist(),
                "bounds": list(self.bounds),
                "terrain": {"amplitude": self.terrain.amplitude, "wavelength": self.terrain.wavelength}}

    # -- geometry --------------------------------------------------------------------------------
    def surface_distance(self, x: float, y: float, z: float) -> tuple[float, int]:
        """Horizontal distance (m) from a point to the nearest obstacle *surface* at height ``z``
        (obstacles lower than ``z`` are ignored; a point inside an obstacle gives a negative
        distance), and that obstacle's instance id (:data:`ID_NONE` when there is none).

        Compiled; bit-identical to :func:`navlab.envs.aero.reference.surface_distance_numpy`."""
        from navlab.envs.aero import _fast

        b = self.boxes
        bcs, bsn = (np.cos(b[:, 4]), np.sin(b[:, 4])) if len(b) else (_NO_ROWS, _NO_ROWS)
        d, k = _fast.surface_distance(self.cylinders, b, bcs, bsn, self.ids, float(x), float(y), float(z))
        return float(d), int(k)

    def ground_height(self, x: float, y: float) -> float:
        return float(self.terrain.height(x, y))

    def free(self, x: float, y: float, z: float, clearance: float) -> bool:
        """True when the point is at least ``clearance`` from every obstacle and above the ground."""
        return self.surface_distance(x, y, z)[0] >= clearance and z - self.ground_height(x, y) >= clearance

    # -- motion ----------------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Move the moving cylinders by ``velocities · dt``, reflecting them off ``bounds``."""
        if dt < 0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        self.time += dt
        if not np.any(self.velocities):
            return
        xmin, xmax, ymin, ymax = self.bounds
        c, v = self.cylinders, self.velocities
        c[:, 0] += v[:, 0] * dt
        c[:, 1] += v[:, 1] * dt
        r = c[:, 2]
        for axis, lo, hi in ((0, xmin, xmax), (1, ymin, ymax)):
            low, high = c[:, axis] - r < lo, c[:, axis] + r > hi
            c[low, axis] = 2 * (lo + r[low]) - c[low, axis]
            c[high, axis] = 2 * (hi - r[high]) - c[high, axis]
            v[low | high, axis] *= -1


# -- generators -----------------------------------------------------------------------------------
def poisson_disk(rng: np.random.Generator, bounds: Sequence[float], min_dist: float, k: int = 30,
                 max_points: int | None = None) -> np.ndarray:
    """Bridson's Poisson-disk sampling: points in ``bounds`` no two closer than ``min_dist``.

    Each step takes a random active point, draws ``k`` candidates at distances in
    ``[min_dist, 2·min_dist)`` around it, and accepts the first one far enough from
    every point in the surrounding grid cells; an active point without an acceptable candidate
    retires. Returns an ``(n, 2)`` array; deterministic for a given ``rng`` state.

    Compiled (numba draws from ``rng`` exactly as numpy does); bit-identical to
    :func:`navlab.envs.aero.reference.poisson_disk_numpy`, which also serves a generator numba cannot take.
    """
    if min_dist <= 0:
        raise ValueError(f"min_dist must be > 0, got {min_dist}")
    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    if not (xmin < xmax and ymin < ymax):
        raise ValueError(f"bounds must be (xmin, xmax, ymin, ymax) with min < max, got {bounds}")
    if not isinstance(rng, np.random.Generator):
        from navlab.envs.aero.reference import poisson_disk_numpy

        return poisson_disk_numpy(rng, bounds, min_dist, k, max_points)
    from navlab.envs.aero import _fast

    min_dist = float(min_dist)
    cell = min_dist / math.sqrt(2)
    nx, ny = int(math.ceil((xmax - xmin) / cell)), int(math.ceil((ymax - ymin) / cell))
    return _fast.poisson_disk(rng, xmin, xmax, ymin, ymax, min_dist, min_dist ** 2, int(k),
                              -1 if max_points is None else int(max_points), cell, nx, ny)


@dataclass(frozen=True)
class ForestSpec:
    """A seeded forest in a walled square arena.

    ``spacing`` is the Poisson-disk minimum distance between trunks (m): the forest's density is
    about ``1 / (1.5·spacing²)`` trees per m². ``clear_radius`` keeps a disc around ``clear_at``
    free (the start). Trees are taller than any altitude the vehicle may fly (``height_range``), so
    they cannot be overflown.
    """

    size: float = 60.0
    spacing: float = 6.0
    radius_range: tuple[float, float] = (0.25, 0.6)
    height_range: tuple[float, float] = (12.0, 20.0)
    walls: bool = True
    wall_height: float = 15.0
    clear_at: tuple[float, float] | None = (0.0, 0.0)
    clear_radius: float = 4.0
    n_moving: int = 0
    moving_speed: float = 1.0
    terrain_amplitude: float = 0.0

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


def forest(seed: int | np.random.Generator, spec: ForestSpec = ForestSpec()) -> World:
    """A forest world: Poisson-disk trees in the square ``[-size/2, size/2]²``, walls around it.

    The same ``seed`` gives the same world. ``spec.n_moving`` of the trees (chosen at random) become
    moving obstacles with speed ``spec.moving_speed`` in a random direction.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    half = spec.size / 2
    margin = spec.radius_range[1] + 0.5
    pts = poisson_disk(rng, (-half + margin, half - margin, -half + margin, half - margin), spec.spacing)
    if spec.clear_at is not None and len(pts):
        keep = np.hypot(pts[:, 0] - spec.clear_at[0], pts[:, 1] - spec.clear_at[1]) > spec.clear_radius
        pts = pts[keep]
    n = len(pts)
    radii = rng.uniform(*spec.radius_range, size=n)
    heights = rng.uniform(*spec.height_range, size=n)
    cyl = np.column_stack([pts, radii, heights]) if n else np.zeros((0, 4))
    vel = np.zeros((n, 2))
    classes = np.full(n, CLASS_TREE)
    if spec.n_moving:
        pick = rng.choice(n, size=min(spec.n_moving, n), replace=False)
        ang = rng.uniform(0, 2 * math.pi, size=len(pick))
        vel[pick] = spec.moving_speed * np.column_stack([np.cos(ang), np.sin(ang)])
        classes[pick] = CLASS_MOVING
    boxes = []
    if spec.walls:
        t = 0.5
        boxes = [(0.0, half + t, half + 2 * t, t, 0.0, spec.wall_height),
                 (0.0, -half - t, half + 2 * t, t, 0.0, spec.wall_height),
                 (half + t, 0.0, half, t, math.pi / 2, spec.wall_height),
                 (-half - t, 0.0, half, t, math.pi / 2, spec.wall_height)]
    return World(cyl, boxes, cylinder_classes=classes, velocities=vel, bounds=(-half, half, -half, half),
                 terrain=Terrain(spec.terrain_amplitude) if spec.terrain_amplitude else None)


def random_world(rng: np.random.Generator, n_cylinders: int = 20, n_boxes: int = 5, size: float = 30.0,
                 moving: bool = False) -> World:
    """Unstructured random obstacles (overlaps allowed): for tests and benchmarks."""
    h = size / 2
    cyl = np.column_stack([rng.uniform(-h, h, n_cylinders), rng.uniform(-h, h, n_cylinders),
                           rng.uniform(0.2, 2.0, n_cylinders), rng.uniform(0.5, 8.0, n_cylinders)])
    boxes = np.column_stack([rng.uniform(-h, h, n_boxes), rng.uniform(-h, h, n_boxes),
                             rng.uniform(0.2, 3.0, n_boxes), rng.uniform(0.2, 3.0, n_boxes),
                             rng.uniform(-math.pi, math.pi, n_boxes), rng.uniform(0.5, 8.0, n_boxes)])
    vel = rng.normal(0, 1, (n_cylinders, 2)) if moving else None
    return World(cyl, boxes, velocities=vel, bounds=(-h - 3, h + 3, -h - 3, h + 3))


def load_map(path: str) -> World:
    """A world from a JSON map (``cylinders``, ``boxes``, optional ``classes``, ``velocities``,
    ``bounds``, ``terrain``), as written by :meth:`World.to_dict`."""
    import json
    from pathlib import Path

    p = Path(path)
    try:
        spec = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not valid JSON ({exc})") from None
    unknown = set(spec) - {"cylinders", "boxes", "classes", "velocities", "bounds", "terrain", "description"}
    if unknown:
        raise ValueError(f"{p}: unknown keys {sorted(unknown)}")
    cyl = spec.get("cylinders", [])
    boxes = spec.get("boxes", [])
    classes = spec.get("classes")
    terrain = Terrain(**spec["terrain"]) if spec.get("terrain") else None
    return World(cyl, boxes,
                 cylinder_classes=None if classes is None else classes[: len(cyl)],
                 box_classes=None if classes is None else classes[len(cyl):],
                 velocities=spec.get("velocities"), bounds=spec.get("bounds"), terrain=terrain)
