"""Sensors of the 2.5D world: a pinhole depth camera, a colour camera on the same geometry, and a horizontal LiDAR fan.

Both cast rays through compiled kernels (numba, :mod:`navlab.envs.aero._fast`) that perform, operation for
operation, the vectorised numpy computation kept in :mod:`navlab.envs.aero.reference` (``cast_numpy``,
``render_batch_numpy``, ``scan_batch_numpy``): the results are bit-identical, and the tests hold the two
together. Because every obstacle is a vertical prism, a ray's
horizontal part decides *which* obstacles it can meet and over which forward distances
``[s_in, s_out]`` (a 2D ray–circle / ray–rectangle test per image column), and the ray's height
``z(s) = z0 + b·s`` then decides *where* it meets one: it hits the side at ``s_in`` if it is still
below the top there, or the top face when it descends onto it inside ``[s_in, s_out]``. Only the
(column, obstacle) pairs whose 2D test succeeds go on to the per-row test, so a frame costs about
``W·N + H·K`` small operations (N obstacles near the camera, K column hits).

Camera conventions (pinned; tests hold them):

* pinhole, square pixels: ``fx = fy = (W/2) / tan(fov_h/2)``; the vertical field of view follows
  from the aspect ratio, ``fov_v = 2·atan(tan(fov_h/2)·H/W)``;
* pixel (row v, column u) looks through its centre: ``a = -(u + 0.5 - W/2)/fx`` to the left,
  ``b = -(v + 0.5 - H/2)/fy`` up; column 0 is the image's left edge, row 0 its top;
* the camera looks along ``yaw`` (radians, counter-clockwise from +x) and is level (no pitch/roll);
* **planar depth** ``s`` is the distance along the optical axis (the z-buffer value), **perspective
  depth** is the Euclidean range ``s·sqrt(1 + a² + b²)`` (SaferSAC's Eq. 4 uses both);
* a pixel whose perspective range exceeds ``max_range``, or that sees nothing, reads ``max_range``
  in both images and label :data:`~navlab.envs.aero.world.ID_NONE`.

LiDAR conventions: ``n_rays`` level rays at the vehicle's height, spread evenly over ``fov_deg``
centred on ``yaw``, ray 0 at the right edge (``yaw - fov/2``) and angles increasing
counter-clockwise; the ray spacing is ``fov/n_rays`` with each ray at the centre of its slot.
:meth:`Lidar.sectors` reduces them to ``n_sectors`` sector minima (ch06 uses 32 sectors over 180°).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from navlab.envs.aero.world import CLASS_GROUND, CLASS_MOVING, CLASS_NONE, CLASS_TREE, CLASS_WALL, ID_GROUND, ID_NONE, World

_BIG = 1e9


def _pad(rows: Sequence[np.ndarray], ids: Sequence[np.ndarray], width: int) -> tuple[np.ndarray, np.ndarray]:
    n = max((len(r) for r in rows), default=0)
    out = np.zeros((len(rows), n, width))
    out[:, :, 0] = _BIG  # padding: far away, tiny, below everything: never hit
    out[:, :, 2:width - 1 if width == 6 else 3] = 1e-3
    out[:, :, width - 1] = -np.inf
    oid = np.full((len(rows), n), ID_NONE, dtype=np.int32)
    for k, (r, i) in enumerate(zip(rows, ids)):
        out[k, : len(r)] = r
        oid[k, : len(r)] = i
    return out, oid


def _cull_mask(arr: np.ndarray, reach: np.ndarray, origins: np.ndarray, yaws: np.ndarray, half_fov: float,
               max_range: float) -> np.ndarray:
    """(B, N) mask of the obstacles within range and field of view (a cheap, conservative test)."""
    dx, dy = arr[:, :, 0] - origins[:, None, 0], arr[:, :, 1] - origins[:, None, 1]
    dist = np.hypot(dx, dy)
    keep = (dist - reach <= max_range) & np.isfinite(arr[:, :, -1])
    if half_fov < math.pi / 2:
        off = np.abs((np.arctan2(dy, dx) - yaws[:, None] + math.pi) % (2 * math.pi) - math.pi)
        margin = np.arcsin(np.clip(reach / np.maximum(dist, 1e-12), 0.0, 1.0))
        keep &= (dist <= reach) | (off <= half_fov + margin)
    return keep


def _cull(arr: np.ndarray, oid: np.ndarray, reach: np.ndarray, origins: np.ndarray, yaws: np.ndarray,
          half_fov: float, max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Keep (compacted to the front) the obstacles within range and field of view."""
    if arr.shape[1] == 0:
        return arr, oid
    keep = _cull_mask(arr, reach, origins, yaws, half_fov, max_range)
    if len(arr) == 1:  # one world: plain boolean indexing is cheaper
        k = keep[0]
        return arr[:, k], oid[:, k]
    n = int(keep.sum(axis=1).max())
    order = np.argsort(~keep, axis=1, kind="stable")[:, :n]
    arr = np.take_along_axis(arr, order[..., None], axis=1)
    oid = np.take_along_axis(oid, order, axis=1)
    dropped = ~np.take_along_axis(keep, order, axis=1)
    arr[dropped, 0] = _BIG
    arr[dropped, -1] = -np.inf
    return arr, oid


def _padded(worlds: Sequence[World], origins: np.ndarray | None = None, yaws: np.ndarray | None = None,
            half_fov: float = math.pi, max_range: float = np.inf
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cylinders (B, Nc, 4), boxes (B, Nb, 6), ids (B, Nc), (B, Nb) of the obstacles a sensor at
    ``origins`` looking along ``yaws`` can see within ``max_range`` and ``half_fov`` (a cheap,
    conservative cull); padding lies far away with height -inf and is never hit."""
    if len(worlds) == 1:  # one world: no padding needed
        w = worlds[0]
        cyl, cid = w.cylinders[None], w.ids[None, : w.n_cylinders]
        box, bid = w.boxes[None], w.ids[None, w.n_cylinders:]
    else:
        cyl, cid = _pad([w.cylinders for w in worlds], [w.ids[: w.n_cylinders] for w in worlds], 4)
        box, bid = _pad([w.boxes for w in worlds], [w.ids[w.n_cylinders:] for w in worlds], 6)
    if origins is not None:
        yaws = np.zeros(len(worlds)) if yaws is None else yaws
        cyl, cid = _cull(cyl, cid, cyl[:, :, 2], origins, yaws, half_fov, max_range)
        box, bid = _cull(box, bid, np.hypot(box[:, :, 2], box[:, :, 3]), origins, yaws, half_fov, max_range)
    return cyl, box, cid, bid


def column_intervals(cyl: np.ndarray, box: np.ndarray, origin: np.ndarray, dirs: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """2D ray–prism footprint intervals.

    Args:
        cyl: (B, Nc, 4) cylinders; box: (B, Nb, 6) boxes.
        origin: (B, 2) ray origins; dirs: (B, W, 2) ray directions (any length).

    Returns:
        ``s_in, s_out`` of shape (B, W, Nc + Nb) in units of ``|dir|`` (``s_in`` clipped at 0;
        a miss has ``s_in = +inf``).
    """
    dx, dy = dirs[..., 0:1], dirs[..., 1:2]  # (B, W, 1)
    ox, oy = origin[:, None, 0:1], origin[:, None, 1:2]  # (B, 1, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        # cylinders: |o + s d - c|^2 = r^2
        cx, cy, r = cyl[:, None, :, 0], cyl[:, None, :, 1], cyl[:, None, :, 2]
        px, py = ox - cx, oy - cy
        A = dx * dx + dy * dy
        Bh = dx * px + dy * py
        C = px * px + py * py - r * r
        disc = Bh * Bh - A * C
        sq = np.sqrt(np.maximum(disc, 0.0))
        c_in, c_out = (-Bh - sq) / A, (-Bh + sq) / A
        miss = (disc < 0) | (c_out < 0)
        c_in = np.where(miss, np.inf, np.maximum(c_in, 0.0))
        # boxes: slab test in the box frame
        bx, by, hl, hw, yaw = (box[:, None, :, k] for k in range(5))
        cs, sn = np.cos(yaw), np.sin(yaw)
        qx, qy = ox - bx, oy - by
        lox, loy = cs * qx + sn * qy, -sn * qx + cs * qy
        ldx, ldy = cs * dx + sn * dy, -sn * dx + cs * dy
        t1, t2 = (-hl - lox) / ldx, (hl - lox) / ldx
        t3, t4 = (-hw - loy) / ldy, (hw - loy) / ldy
        b_in = np.maximum(np.minimum(t1, t2), np.minimum(t3, t4))
        b_out = np.minimum(np.maximum(t1, t2), np.maximum(t3, t4))
        bmiss = ~(b_in <= b_out) | (b_out < 0)
        b_in = np.where(bmiss, np.inf, np.maximum(b_in, 0.0))
    return np.concatenate([c_in, b_in], axis=2), np.concatenate([c_out, b_out], axis=2)


_FAST = None


def _kernels():
    """The compiled kernels (:mod:`navlab.envs.aero._fast`), imported on first use."""
    global _FAST
    if _FAST is None:
        from navlab.envs.aero import _fast

        _FAST = _fast
    return _FAST


_NO_BOXES = np.zeros(0)
_FOV_BAND = 1e-9  # rad: an obstacle this close to the field of view's edge is culled by the numpy reference
_NO_GROUND = np.zeros((1, 1))
_NO_DRAWS = np.zeros((1, 1, 1))
_LEVEL = np.zeros(1)  # the LiDAR's one row of level rays


def _cast_world(world: World, origin: np.ndarray, yaw: float, dirs: np.ndarray, slopes: np.ndarray, s_cap: float,
                half_fov: float, reach: float, s_out: np.ndarray, id_out: np.ndarray) -> None:
    """Cast the rays ``dirs`` (W, 2) of one world into ``s_out``, ``id_out`` (H, W): the compiled form of
    :func:`navlab.envs.aero.reference.cast_numpy` (same cull, same arithmetic, bit-identical results)."""
    fast = _kernels()
    cyl, box = world.cylinders, world.boxes
    ox, oy, oz = float(origin[0]), float(origin[1]), float(origin[2])
    keep = np.empty(len(cyl) + len(box), np.int8)
    if len(box):
        bcs, bsn = np.cos(box[:, 4]), np.sin(box[:, 4])
    else:
        bcs = bsn = _NO_BOXES
    args = (ox, oy, oz, yaw, half_fov, reach, _FOV_BAND, dirs, slopes, s_cap, s_out, id_out)
    if fast.cast(cyl, box, bcs, bsn, world.ids, keep, False, *args):
        # an obstacle lies within 1e-9 rad of the field of view's edge: decide the cull with the reference's numpy
        # arithmetic (its arctan2/arcsin may differ from the C library's in the last bit), then cast
        yw = np.array([yaw])
        o = np.asarray(origin, dtype=float)[None]
        keep[: len(cyl)] = _cull_mask(cyl[None], cyl[None, :, 2], o, yw, half_fov, reach)[0]
        keep[len(cyl):] = _cull_mask(box[None], np.hypot(box[None, :, 2], box[None, :, 3]), o, yw, half_fov,
                                     reach)[0]
        fast.cast(cyl, box, bcs, bsn, world.ids, keep, True, *args)


def _cast(worlds: Sequence[World], origins: np.ndarray, dirs: np.ndarray, slopes: np.ndarray,
          s_cap: float, yaws: np.ndarray | None = None, half_fov: float = math.pi
          ) -> tuple[np.ndarray, np.ndarray]:
    """Cast rays through prisms (ground excluded).

    Args:
        origins: (B, 3); dirs: (B, W, 2) horizontal directions; slopes: (H,) vertical slope per row
            (dz per unit s); s_cap: ignore hits beyond this s.

    Returns:
        ``s`` (B, H, W) forward distance of the first obstacle hit (``inf`` if none) and the
        instance ids (B, H, W) (:data:`ID_NONE` if none).

    Compiled, world by world; :func:`navlab.envs.aero.reference.cast_numpy` is the vectorised numpy form
    (padded batches) it reproduces bit for bit, the tests hold one against the other.
    """
    B, W = dirs.shape[:2]
    H = len(slopes)
    fast = _kernels()
    # cull by range and field of view: |dir| >= 1 per unit s, so s <= s_cap means range <= s_cap·|dir|
    reach = s_cap * max(fast.max_norm(dirs[k]) for k in range(B)) if dirs.size else s_cap
    yaws = np.zeros(B) if yaws is None else np.asarray(yaws, dtype=float)
    s = np.empty((B, H, W))
    ids = np.empty((B, H, W), dtype=np.int32)
    slopes = np.ascontiguousarray(slopes, dtype=float)
    for k, w in enumerate(worlds):
        _cast_world(w, origins[k], float(yaws[k]), dirs[k], slopes, s_cap, half_fov, reach, s[k], ids[k])
    return s, ids


def class_images(worlds: Sequence[World], ids: np.ndarray) -> np.ndarray:
    """Class labels (B, ...) for instance-id images (B, ...) of ``worlds``."""
    n = max((len(w) for w in worlds), default=0)
    lut = np.zeros((len(worlds), n + 2), dtype=np.int32)
    for k, w in enumerate(worlds):
        lut[k, : len(w) + 2] = np.concatenate([[CLASS_NONE, CLASS_GROUND], w.classes])
    flat = ids.reshape(len(worlds), -1) + 1
    return lut[np.arange(len(worlds))[:, None], flat].reshape(ids.shape)


@dataclass(frozen=True)
class DepthNoise:
    """A switchable depth-sensor noise model (applied to the perspective range; the planar depth
    is scaled by the same factor).

    * range-dependent Gaussian noise, ``σ(d) = sigma0 + sigma2 · d²`` (stereo/ToF-like);
    * flying pixels: at depth edges (a 4-neighbour differs by more than ``edge_jump`` m) a pixel
      takes, with probability ``p_flying``, a value drawn uniformly between its own and the
      neighbour's depth;
    * dropouts: with probability ``p_dropout`` a pixel reads ``dropout_value`` (0: invalid).
    """

    sigma0: float = 0.01
    sigma2: float = 0.002
    p_flying: float = 0.5
    edge_jump: float = 1.0
    p_dropout: float = 0.01
    dropout_value: float = 0.0

    def apply(self, depth: np.ndarray, rng: np.random.Generator, max_range: float) -> np.ndarray:
        """The noisy depth (compiled; the same draws and values as
        :func:`navlab.envs.aero.reference.depth_noise_numpy`, which also serves other generators and
        shapes)."""
        d = np.asarray(depth, dtype=float)
        if not isinstance(rng, np.random.Generator) or d.ndim < 2:
            from navlab.envs.aero.reference import depth_noise_numpy

            return depth_noise_numpy(self, d, rng, max_range)
        d3 = d.reshape((-1,) + d.shape[-2:])
        # the draws, in the reference's order: normal, then (flying pixels) two uniforms, then (dropouts) one
        z = rng.normal(0.0, 1.0, d3.shape)
        u_edge = rng.random(d3.shape) if self.p_flying > 0 else _NO_DRAWS
        u_val = rng.random(d3.shape) if self.p_flying > 0 else _NO_DRAWS
        u_drop = rng.random(d3.shape) if self.p_dropout > 0 else _NO_DRAWS
        out = np.empty(d3.shape)
        _kernels().depth_noise(d3, z, u_edge, u_val, u_drop, float(self.sigma0), float(self.sigma2),
                               float(self.p_flying), float(self.edge_jump), float(self.p_dropout),
                               float(self.dropout_value), float(max_range), out)
        return out.reshape(d.shape)


@dataclass(frozen=True)
class DepthFrame:
    """One camera frame: planar and perspective depth (m), instance ids and class labels, all (H, W)
    (or (B, H, W) from :meth:`DepthCamera.render_batch`; ``classes`` is None when not asked for)."""

    planar: np.ndarray
    perspective: np.ndarray
    instance: np.ndarray
    classes: np.ndarray


class DepthCamera:
    """A level pinhole depth camera.

    Args:
        width, height: image size in pixels (W, H).
        fov_deg: horizontal field of view in degrees (0 < fov < 180); pixels are square.
        max_range: range limit in metres.
        noise: an optional :class:`DepthNoise` (applied only when ``render`` gets an ``rng``).
        mount_height: camera height above the vehicle's reference point (m).

    :meth:`render` ``(world, position, yaw) -> (planar, perspective, labels)``: (H, W) float64
    depths in metres and int32 instance ids (see the module docstring for the conventions).
    """

    def __init__(self, width: int = 64, height: int = 36, fov_deg: float = 90.0, max_range: float = 20.0,
                 noise: DepthNoise | None = None, mount_height: float = 0.0) -> None:
        if int(width) < 1 or int(height) < 1:
            raise ValueError(f"image size must be at least 1 × 1, got width={width}, height={height}")
        if not 0 < fov_deg < 180:
            raise ValueError(f"fov_deg must lie in (0, 180), got {fov_deg}")
        if max_range <= 0:
            raise ValueError(f"max_range must be > 0, got {max_range}")
        self.width, self.height = int(width), int(height)
        self.fov_deg, self.max_range = float(fov_deg), float(max_range)
        self.noise, self.mount_height = noise, float(mount_height)
        self.fx = (self.width / 2) / math.tan(math.radians(self.fov_deg) / 2)
        self.a = -(np.arange(self.width) + 0.5 - self.width / 2) / self.fx  # (W,) left slope
        self.b = -(np.arange(self.height) + 0.5 - self.height / 2) / self.fx  # (H,) up slope
        self.ray_scale = np.sqrt(1 + self.a[None, :] ** 2 + self.b[:, None] ** 2)  # (H, W)
        self._half_fov = math.atan(float(np.max(np.abs(self.a)))) if self.width else 0.0

    @property
    def fov_v_deg(self) -> float:
        """Vertical field of view (degrees) implied by square pixels."""
        return math.degrees(2 * math.atan(math.tan(math.radians(self.fov_deg) / 2) * self.height / self.width))

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "fov_deg": self.fov_deg, "max_range": self.max_range,
                "mount_height": self.mount_height, "noise": None if self.noise is None else vars(self.noise).copy()}

    def _dirs(self, yaws: np.ndarray) -> np.ndarray:
        c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
        # forward (c, s) + a * left (-s, c)
        return np.stack([c - self.a[None, :] * s, s + self.a[None, :] * c], axis=-1)  # (B, W, 2)

    def render_batch(self, worlds: Sequence[World], positions: np.ndarray, yaws: np.ndarray,
                     rng: np.random.Generator | None = None, classes: bool = True) -> DepthFrame:
        """Frames for B worlds at once: each array has shape (B, H, W) (``classes=False`` leaves the
        class images as None, saving their lookup).

        Compiled world by world (:mod:`navlab.envs.aero._fast`); bit-identical to the numpy reference
        :func:`navlab.envs.aero.reference.render_batch_numpy`."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3).copy()
        yaws = np.asarray(yaws, dtype=float).reshape(-1)
        if len(worlds) != len(positions) or len(yaws) != len(positions):
            raise ValueError(f"need one position and yaw per world: {len(worlds)} worlds, "
                             f"{len(positions)} positions, {len(yaws)} yaws")
        positions[:, 2] += self.mount_height
        B, H, W = len(worlds), self.height, self.width
        fast = _kernels()
        c, s = np.cos(yaws), np.sin(yaws)
        dirs = np.empty((B, W, 2))
        s_cap = self.max_range  # forward distance never exceeds the range
        norm = max((fast.camera_dirs(self.a, float(c[k]), float(s[k]), dirs[k]) for k in range(B)), default=1.0)
        reach = s_cap * norm if B else s_cap
        half = self._half_fov
        planar = np.empty((B, H, W))
        persp = np.empty((B, H, W))
        ids = np.empty((B, H, W), dtype=np.int32)
        s_k = np.empty((H, W))
        id_k = np.empty((H, W), dtype=np.int32)
        for k, w in enumerate(worlds):
            _cast_world(w, positions[k], float(yaws[k]), dirs[k], self.b, s_cap, half, reach, s_k, id_k)
            flat = w.terrain.flat
            g = _NO_GROUND if flat else self._ground_terrain(w, positions[k], dirs[k])
            fast.camera_finish(s_k, id_k, float(positions[k, 2]), self.b, flat, g, self.ray_scale, self.max_range,
                               planar[k], persp[k], ids[k])
        if self.noise is not None and rng is not None:
            noisy = self.noise.apply(persp, rng, self.max_range)
            planar = noisy / self.ray_scale[None]
            persp = noisy
        cls = class_images(worlds, ids) if classes else None
        return DepthFrame(planar, persp, ids, cls)

    def _ground(self, worlds: Sequence[World], positions: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        B, W = dirs.shape[:2]
        H = self.height
        b = self.b
        with np.errstate(divide="ignore"):
            flat = np.where(b < 0, -positions[:, 2:3] / np.minimum(b, -1e-300)[None, :], np.inf)  # (B, H)
        g = np.broadcast_to(flat[:, :, None], (B, H, W)).copy()
        for k, w in enumerate(worlds):
            if w.terrain.flat:
                continue
            g[k] = self._ground_terrain(w, positions[k], dirs[k])
        return g

    def _ground_terrain(self, world: World, pos: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """First crossing of the ray below the terrain: march 64 steps, then 12 bisections."""
        s_max = self.max_range
        ts = np.linspace(0.0, s_max, 65)[1:]
        x = pos[0] + ts[:, None, None] * dirs[None, None, :, 0]  # (T, 1, W)
        y = pos[1] + ts[:, None, None] * dirs[None, None, :, 1]
        z = pos[2] + ts[:, None, None] * self.b[None, :, None]  # (T, H, 1)
        below = z < world.terrain.height(x, y)  # (T, H, W)
        anyb = below.any(axis=0)
        first = np.argmax(below, axis=0)
        hi = ts[first]
        lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
        for _ in range(12):
            mid = (lo + hi) / 2
            xm = pos[0] + mid * dirs[None, :, 0]
            ym = pos[1] + mid * dirs[None, :, 1]
            zm = pos[2] + mid * self.b[:, None]
            inside = zm < world.terrain.height(xm, ym)
            hi = np.where(inside, mid, hi)
            lo = np.where(inside, lo, mid)
        return np.where(anyb, hi, np.inf)

    def render_frame(self, world: World, position: Sequence[float], yaw: float,
                     rng: np.random.Generator | None = None, classes: bool = True) -> DepthFrame:
        """One frame with class labels (:class:`DepthFrame`, each array (H, W))."""
        f = self.render_batch([world], np.asarray(position, dtype=float)[None], np.array([yaw]), rng, classes)
        return DepthFrame(f.planar[0], f.perspective[0], f.instance[0], None if f.classes is None else f.classes[0])

    def render(self, world: World, position: Sequence[float], yaw: float,
               rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(planar, perspective, labels)``, each (H, W): depths in metres, instance ids."""
        f = self.render_frame(world, position, yaw, rng, classes=False)
        return f.planar, f.perspective, f.instance


class Lidar:
    """A horizontal fan of ``n_rays`` level rays over ``fov_deg``, reduced to sector minima.

    :meth:`scan` ``(world, position, yaw) -> (ranges, ids)``: (n_rays,) metres (``max_range`` if
    nothing within range) and instance ids. :meth:`sectors` → (n_sectors,) minima.
    """

    def __init__(self, n_rays: int = 128, fov_deg: float = 180.0, max_range: float = 10.0,
                 n_sectors: int = 32) -> None:
        if n_rays < 1 or n_sectors < 1 or n_rays % n_sectors:
            raise ValueError(f"n_rays ({n_rays}) must be a positive multiple of n_sectors ({n_sectors})")
        if not 0 < fov_deg <= 360:
            raise ValueError(f"fov_deg must lie in (0, 360], got {fov_deg}")
        if max_range <= 0:
            raise ValueError(f"max_range must be > 0, got {max_range}")
        self.n_rays, self.fov_deg, self.max_range, self.n_sectors = int(n_rays), float(fov_deg), float(max_range), int(n_sectors)
        fov = math.radians(self.fov_deg)
        self.angles = -fov / 2 + (np.arange(self.n_rays) + 0.5) * fov / self.n_rays  # relative to yaw

    def scan_batch(self, worlds: Sequence[World], positions: np.ndarray, yaws: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        yaws = np.asarray(yaws, dtype=float).reshape(-1)
        ang = yaws[:, None] + self.angles[None, :]
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        s, ids = _cast(worlds, positions, dirs, _LEVEL, self.max_range, yaws,
                       min(math.radians(self.fov_deg) / 2, math.pi))
        ranges = np.empty((len(worlds), self.n_rays))
        out_ids = np.empty((len(worlds), self.n_rays), dtype=np.int32)
        fast = _kernels()
        for k in range(len(worlds)):
            fast.range_finish(s[k, 0], ids[k, 0], self.max_range, ranges[k], out_ids[k])
        return ranges, out_ids

    def scan(self, world: World, position: Sequence[float], yaw: float) -> tuple[np.ndarray, np.ndarray]:
        r, i = self.scan_batch([world], np.asarray(position, dtype=float)[None], np.array([yaw]))
        return r[0], i[0]

    def sectors(self, ranges: np.ndarray) -> np.ndarray:
        """Sector minima: (..., n_rays) → (..., n_sectors), sector 0 at the right edge."""
        r = np.asarray(ranges)
        return r.reshape(*r.shape[:-1], self.n_sectors, self.n_rays // self.n_sectors).min(axis=-1)

    def sector_minima(self, world: World, position: Sequence[float], yaw: float) -> np.ndarray:
        return self.sectors(self.scan(world, position, yaw)[0])


# ---------------------------------------------------------------------------------------------- colour
#: RGB (0-255) of each class as the colour camera sees it, and of the sky at the horizon and the zenith
CLASS_COLOURS: dict[int, tuple[int, int, int]] = {CLASS_GROUND: (118, 100, 66), CLASS_TREE: (46, 112, 52),
                                                  CLASS_WALL: (150, 150, 158), CLASS_MOVING: (196, 64, 44)}
SKY_HORIZON: tuple[int, int, int] = (206, 222, 240)
SKY_ZENITH: tuple[int, int, int] = (104, 152, 222)


class ColorCamera:
    """A pinhole colour camera with :class:`DepthCamera`'s conventions (field of view, pixel centres, range).

    What a pixel shows: the class colour of what its ray meets within ``max_range`` (:data:`CLASS_COLOURS`:
    ground, tree, wall, moving obstacle), darkened with distance by a simple fog,
    ``colour · (1 − fog · range / max_range)``, so that distance is visible (a far tree is darker than a near
    one); a ray that meets nothing shows the sky if it points above the horizon (a gradient from
    :data:`SKY_HORIZON` to :data:`SKY_ZENITH` with the ray's elevation) and the darkest ground shade below it
    (ground beyond the range). The geometry is the depth camera's own frame (:meth:`DepthCamera.render_frame`),
    so the colour and depth images of one pose line up pixel for pixel.

    Args:
        width, height: image size in pixels.
        fov_deg: horizontal field of view (degrees); the vertical one follows from the aspect ratio.
        max_range: range of the underlying depth frame (m).
        fog: darkening at ``max_range``, in [0, 1) (0: no fog).
    """

    def __init__(self, width: int = 64, height: int = 36, fov_deg: float = 90.0, max_range: float = 20.0,
                 fog: float = 0.7):
        if not 0.0 <= fog < 1.0:
            raise ValueError(f"ColorCamera: fog must lie in [0, 1), got {fog}")
        self.depth = DepthCamera(width, height, fov_deg, max_range)
        self.width, self.height, self.fov_deg, self.max_range, self.fog = width, height, fov_deg, max_range, fog
        lut = np.zeros((max(CLASS_COLOURS) + 1, 3), dtype=float)
        for k, c in CLASS_COLOURS.items():
            lut[k] = c
        self._lut = lut
        # elevation of each image row's centre (the depth camera's b = -(v + 0.5 - H/2)/fy), in [-1, 1] of the
        # half field of view: the sky gradient's coordinate
        v = np.arange(height) + 0.5
        self._up = np.clip(-(v - height / 2) / (height / 2), -1.0, 1.0)

    @property
    def fov_v_deg(self) -> float:
        return self.depth.fov_v_deg

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "fov_deg": self.fov_deg, "max_range": self.max_range,
                "fog": self.fog}

    def colorize(self, frame: DepthFrame) -> np.ndarray:
        """The colour image (H, W, 3) uint8 of a depth frame of this camera (with class labels)."""
        if frame.classes is None:
            raise ValueError("ColorCamera.colorize needs a frame with class labels (render_frame(classes=True))")
        cls = np.asarray(frame.classes)
        h, w = cls.shape
        shade = 1.0 - self.fog * np.clip(np.asarray(frame.perspective, float) / self.max_range, 0.0, 1.0)
        img = self._lut[np.clip(cls, 0, len(self._lut) - 1)] * shade[..., None]
        nothing = cls == CLASS_NONE
        up = np.broadcast_to(self._up[:, None], (h, w))
        t = np.clip(up, 0.0, 1.0)[..., None]
        sky = (1 - t) * np.asarray(SKY_HORIZON, float) + t * np.asarray(SKY_ZENITH, float)
        far_ground = np.asarray(CLASS_COLOURS[CLASS_GROUND], float) * (1.0 - self.fog)
        fill = np.where((up > 0)[..., None], sky, far_ground)
        img = np.where(nothing[..., None], fill, img)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def render(self, world: World, position: Sequence[float], yaw: float) -> np.ndarray:
        """The colour image seen from ``position`` (x, y, z in m) looking along ``yaw`` (rad): uint8 (H, W, 3)."""
        return self.colorize(self.depth.render_frame(world, position, yaw, classes=True))
