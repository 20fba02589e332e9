"""Sensors of the 2.5D world: a pinhole depth camera and a horizontal LiDAR fan.

Both cast rays **vectorised in numpy**. Because every obstacle is a vertical prism, a ray's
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

from navlab.envs.aero.world import CLASS_GROUND, CLASS_NONE, ID_GROUND, ID_NONE, World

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


def _cull(arr: np.ndarray, oid: np.ndarray, reach: np.ndarray, origins: np.ndarray, yaws: np.ndarray,
          half_fov: float, max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Keep (compacted to the front) the obstacles within range and field of view."""
    if arr.shape[1] == 0:
        return arr, oid
    dx, dy = arr[:, :, 0] - origins[:, None, 0], arr[:, :, 1] - origins[:, None, 1]
    dist = np.hypot(dx, dy)
    keep = (dist - reach <= max_range) & np.isfinite(arr[:, :, -1])
    if half_fov < math.pi / 2:
        off = np.abs((np.arctan2(dy, dx) - yaws[:, None] + math.pi) % (2 * math.pi) - math.pi)
        margin = np.arcsin(np.clip(reach / np.maximum(dist, 1e-12), 0.0, 1.0))
        keep &= (dist <= reach) | (off <= half_fov + margin)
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
    """
    B, W = dirs.shape[:2]
    H = len(slopes)
    # cull by range and field of view: |dir| >= 1 per unit s, so s <= s_cap means range <= s_cap·|dir|
    reach = s_cap * float(np.max(np.linalg.norm(dirs, axis=-1))) if dirs.size else s_cap
    cyl, box, cid, bid = _padded(worlds, origins, yaws, half_fov, reach)
    if cyl.shape[1] + box.shape[1] == 0:
        return np.full((B, H, W), np.inf), np.full((B, H, W), ID_NONE, dtype=np.int32)
    s_in, s_ex = column_intervals(cyl, box, origins[:, :2], dirs)
    height = np.concatenate([cyl[:, :, 3], box[:, :, 5]], axis=1)  # (B, N)
    ids = np.concatenate([cid, bid], axis=1)
    z0 = origins[:, 2]
    # Occluders: an obstacle whose top is above the highest ray where that ray enters it is hit at
    # s_in by every row of the column, so nothing behind it can be seen. The nearest occluder of
    # each column gives that column's depth for all rows; only the "partial" obstacles in front of
    # it (short ones the upper rows pass over) need the per-row test.
    b_max = max(float(np.max(slopes)), 0.0)
    with np.errstate(invalid="ignore"):
        full = (height[:, None, :] - z0[:, None, None]) >= b_max * s_in
    occ_all = np.where(full, s_in, np.inf)
    occ_k = np.argmin(occ_all, axis=2)  # (B, W)
    occ_s = occ_all.min(axis=2)
    occ_s[occ_s > s_cap] = np.inf
    occ_id = np.where(np.isfinite(occ_s), ids[np.arange(B)[:, None], occ_k], ID_NONE)
    s_res = np.broadcast_to(occ_s[:, None, :], (B, H, W)).copy()
    id_res = np.broadcast_to(occ_id[:, None, :], (B, H, W)).astype(np.int32)
    partial = ~full & (s_in <= np.minimum(s_cap, occ_s)[..., None])
    bi, wi, ni = np.nonzero(partial)
    if len(bi) == 0:
        return s_res, id_res
    p_in, p_out = s_in[bi, wi, ni], s_ex[bi, wi, ni]  # (K,)
    p_h, p_z = height[bi, ni] - z0[bi], ids[bi, ni]
    b = slopes[:, None]  # (H, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_top = p_h[None, :] / b  # where the ray crosses the top plane
    # prisms extend downwards without limit (the ground hides what is below it)
    cand_up = np.where(p_in[None, :] <= s_top, p_in[None, :], np.inf)
    start = np.maximum(p_in[None, :], s_top)
    cand_down = np.where(p_h[None, :] >= 0, p_in[None, :], np.where(start <= p_out[None, :], start, np.inf))
    cand_level = np.where(p_h[None, :] >= 0, p_in[None, :], np.inf)
    cand = np.where(b > 0, cand_up, np.where(b == 0, cand_level, cand_down))  # (H, K)
    key = bi * W + wi
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    dmin = np.minimum.reduceat(cand, starts, axis=1)  # (H, G)
    expanded = np.repeat(dmin, np.diff(np.r_[starts, len(key)]), axis=1)
    lab = np.where((cand == expanded) & np.isfinite(cand), p_z[None, :], np.iinfo(np.int32).max)
    lmin = np.minimum.reduceat(lab, starts, axis=1)
    gb, gw = bi[starts], wi[starts]
    cur = s_res[gb, :, gw].T  # (H, G)
    nearer = dmin < cur
    s_res[gb, :, gw] = np.where(nearer, dmin, cur).T
    id_res[gb, :, gw] = np.where(nearer, lmin, id_res[gb, :, gw].T).T
    return s_res, id_res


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
        d = np.asarray(depth, dtype=float)
        out = d + rng.normal(0.0, 1.0, d.shape) * (self.sigma0 + self.sigma2 * d * d)
        if self.p_flying > 0:
            right = np.zeros_like(d)
            right[..., :, :-1] = d[..., :, 1:] - d[..., :, :-1]
            down = np.zeros_like(d)
            down[..., :-1, :] = d[..., 1:, :] - d[..., :-1, :]
            jump = np.where(np.abs(right) >= np.abs(down), right, down)
            edge = (np.abs(jump) > self.edge_jump) & (rng.random(d.shape) < self.p_flying)
            out = np.where(edge, d + rng.random(d.shape) * jump, out)
        out = np.clip(out, 0.0, max_range)
        if self.p_dropout > 0:
            out = np.where(rng.random(d.shape) < self.p_dropout, self.dropout_value, out)
        return out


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
        class images as None, saving their lookup)."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3).copy()
        yaws = np.asarray(yaws, dtype=float).reshape(-1)
        if len(worlds) != len(positions) or len(yaws) != len(positions):
            raise ValueError(f"need one position and yaw per world: {len(worlds)} worlds, "
                             f"{len(positions)} positions, {len(yaws)} yaws")
        positions[:, 2] += self.mount_height
        B = len(worlds)
        dirs = self._dirs(yaws)
        s_cap = self.max_range  # forward distance never exceeds the range
        half = math.atan(float(np.max(np.abs(self.a)))) if self.width else 0.0
        s, ids = _cast(worlds, positions, dirs, self.b, s_cap, yaws, half)
        # the ground
        g = self._ground(worlds, positions, dirs)
        ground = g < s
        s = np.where(ground, g, s)
        ids = np.where(ground, ID_GROUND, ids)
        persp = s * self.ray_scale[None]
        out = ~(persp <= self.max_range)
        persp = np.where(out, self.max_range, persp)
        planar = np.where(out, self.max_range, s)
        ids = np.where(out, ID_NONE, ids).astype(np.int32)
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
        s, ids = _cast(worlds, positions, dirs, np.zeros(1), self.max_range, yaws,
                       min(math.radians(self.fov_deg) / 2, math.pi))
        s, ids = s[:, 0], ids[:, 0]
        out = ~(s <= self.max_range)
        return np.where(out, self.max_range, s), np.where(out, ID_NONE, ids).astype(np.int32)

    def scan(self, world: World, position: Sequence[float], yaw: float) -> tuple[np.ndarray, np.ndarray]:
        r, i = self.scan_batch([world], np.asarray(position, dtype=float)[None], np.array([yaw]))
        return r[0], i[0]

    def sectors(self, ranges: np.ndarray) -> np.ndarray:
        """Sector minima: (..., n_rays) → (..., n_sectors), sector 0 at the right edge."""
        r = np.asarray(ranges)
        return r.reshape(*r.shape[:-1], self.n_sectors, self.n_rays // self.n_sectors).min(axis=-1)

    def sector_minima(self, world: World, position: Sequence[float], yaw: float) -> np.ndarray:
        return self.sectors(self.scan(world, position, yaw)[0])
