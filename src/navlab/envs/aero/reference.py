"""References for the 2.5D world's fast paths (tests hold one against the other).

Two kinds: the slow per-ray formulation below (agreement to 1e-6 m), and, after it, the vectorised numpy
computation that the compiled kernels replaced, kept verbatim (``*_numpy``: agreement bit for bit).

Slow per-ray references for the sensors.

Each ray is intersected with every *surface* of every prism in plain Python floats: a cylinder's
side (a 3D quadratic, kept where 0 ≤ z ≤ h... and below, since prisms extend downwards) and its top
disc; a box's four side faces and its top rectangle; the flat ground (or a fine march over the
terrain). This is a different formulation from :mod:`navlab.envs.aero.sensors` (surfaces instead
of footprint intervals), so agreement is evidence, not a tautology.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from navlab.envs.aero.world import ID_GROUND, ID_NONE, World


def _ray_hits(world: World, o: Sequence[float], d: Sequence[float]) -> tuple[float, int]:
    """Smallest t > 0 with o + t·d on an obstacle surface or the ground, and what was hit."""
    ox, oy, oz = o
    dx, dy, dz = d
    best, best_id = math.inf, ID_NONE
    for k in range(world.n_cylinders):
        cx, cy, r, h = (float(v) for v in world.cylinders[k])
        inside = (ox - cx) ** 2 + (oy - cy) ** 2 <= r * r
        if inside and oz <= h:
            return 0.0, int(world.ids[k])
        a = dx * dx + dy * dy
        if a > 0:
            bq = 2 * (dx * (ox - cx) + dy * (oy - cy))
            cq = (ox - cx) ** 2 + (oy - cy) ** 2 - r * r
            disc = bq * bq - 4 * a * cq
            if disc >= 0:
                t = (-bq - math.sqrt(disc)) / (2 * a)
                if t > 0 and oz + t * dz <= h and t < best:
                    best, best_id = t, int(world.ids[k])
        if dz != 0:  # top disc
            t = (h - oz) / dz
            if t > 0:
                x, y = ox + t * dx, oy + t * dy
                if (x - cx) ** 2 + (y - cy) ** 2 <= r * r and t < best:
                    best, best_id = t, int(world.ids[k])
    for k in range(world.n_boxes):
        bx, by, hl, hw, yaw, h = (float(v) for v in world.boxes[k])
        c, s = math.cos(yaw), math.sin(yaw)

        def local(px: float, py: float) -> tuple[float, float]:
            return c * (px - bx) + s * (py - by), -s * (px - bx) + c * (py - by)

        lx, ly = local(ox, oy)
        ldx, ldy = c * dx + s * dy, -s * dx + c * dy
        idx = world.n_cylinders + k
        if abs(lx) <= hl and abs(ly) <= hw and oz <= h:
            return 0.0, int(world.ids[idx])
        for axis_val, comp_o, comp_d, other_o, other_d, other_half in (
            (hl, lx, ldx, ly, ldy, hw), (-hl, lx, ldx, ly, ldy, hw),
            (hw, ly, ldy, lx, ldx, hl), (-hw, ly, ldy, lx, ldx, hl),
        ):
            if comp_d == 0:
                continue
            t = (axis_val - comp_o) / comp_d
            if t > 0 and abs(other_o + t * other_d) <= other_half and oz + t * dz <= h and t < best:
                best, best_id = t, int(world.ids[idx])
        if dz != 0:
            t = (h - oz) / dz
            if t > 0:
                px, py = local(ox + t * dx, oy + t * dy)
                if abs(px) <= hl and abs(py) <= hw and t < best:
                    best, best_id = t, int(world.ids[idx])
    # ground
    if world.terrain.flat:
        if dz < 0:
            t = -oz / dz
            if t < best:
                best, best_id = t, ID_GROUND
    else:
        n = 4000
        t_end = min(best, 200.0)
        prev = 0.0
        for i in range(1, n + 1):
            t = t_end * i / n
            if oz + t * dz < float(world.terrain.height(ox + t * dx, oy + t * dy)):
                lo, hi = prev, t
                for _ in range(40):
                    mid = (lo + hi) / 2
                    if oz + mid * dz < float(world.terrain.height(ox + mid * dx, oy + mid * dy)):
                        hi = mid
                    else:
                        lo = mid
                if hi < best:
                    best, best_id = hi, ID_GROUND
                break
            prev = t
    return best, best_id


def depth_reference(world: World, camera, position: Sequence[float], yaw: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(planar, perspective, labels)`` of ``camera`` computed ray by ray (slow)."""
    H, W = camera.height, camera.width
    planar = np.empty((H, W))
    persp = np.empty((H, W))
    labels = np.empty((H, W), dtype=np.int32)
    o = (float(position[0]), float(position[1]), float(position[2]) + camera.mount_height)
    c, s = math.cos(yaw), math.sin(yaw)
    for v in range(H):
        for u in range(W):
            a = -(u + 0.5 - W / 2) / camera.fx
            b = -(v + 0.5 - H / 2) / camera.fx
            d = (c - a * s, s + a * c, b)  # forward component 1: t is the planar depth
            t, hit = _ray_hits(world, o, d)
            rng = t * math.sqrt(1 + a * a + b * b)
            if not rng <= camera.max_range:
                planar[v, u] = persp[v, u] = camera.max_range
                labels[v, u] = ID_NONE
            else:
                planar[v, u], persp[v, u], labels[v, u] = t, rng, hit
    return planar, persp, labels


def lidar_reference(world: World, lidar, position: Sequence[float], yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """``(ranges, ids)`` of ``lidar`` ray by ray (slow). The ground is ignored (level rays)."""
    ranges = np.empty(lidar.n_rays)
    ids = np.empty(lidar.n_rays, dtype=np.int32)
    flat = World(world.cylinders, world.boxes, bounds=world.bounds)  # no terrain: level rays
    flat.ids = world.ids
    for k, ang in enumerate(lidar.angles):
        d = (math.cos(yaw + ang), math.sin(yaw + ang), 0.0)
        t, hit = _ray_hits(flat, tuple(float(p) for p in position), d)
        if hit == ID_GROUND or not t <= lidar.max_range:
            ranges[k], ids[k] = lidar.max_range, ID_NONE
        else:
            ranges[k], ids[k] = t, hit
    return ranges, ids


# ------------------------------------------------------------------------------------------------------------
# The vectorised numpy computation that the compiled kernels (:mod:`navlab.envs.aero._fast`) replaced, kept
# verbatim (commit 91aa3cf) as their *exact* reference: ``tests/test_aero_fast_paths.py`` requires the fast
# paths to give bit-identical results on many random worlds, poses and commands.
# ------------------------------------------------------------------------------------------------------------
def cast_numpy(worlds: Sequence[World], origins: np.ndarray, dirs: np.ndarray, slopes: np.ndarray,
               s_cap: float, yaws: np.ndarray | None = None, half_fov: float = math.pi
               ) -> tuple[np.ndarray, np.ndarray]:
    """Cast rays through prisms (ground excluded): the numpy reference of ``sensors._cast``.

    Args:
        origins: (B, 3); dirs: (B, W, 2) horizontal directions; slopes: (H,) vertical slope per row
            (dz per unit s); s_cap: ignore hits beyond this s.

    Returns:
        ``s`` (B, H, W) forward distance of the first obstacle hit (``inf`` if none) and the
        instance ids (B, H, W) (:data:`ID_NONE` if none).
    """
    from navlab.envs.aero.sensors import _padded, column_intervals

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


def render_batch_numpy(camera, worlds: Sequence[World], positions: np.ndarray, yaws: np.ndarray,
                       rng: np.random.Generator | None = None, classes: bool = True):
    """:meth:`DepthCamera.render_batch` computed by the numpy reference (a :class:`DepthFrame`)."""
    from navlab.envs.aero.sensors import DepthFrame, class_images

    positions = np.asarray(positions, dtype=float).reshape(-1, 3).copy()
    yaws = np.asarray(yaws, dtype=float).reshape(-1)
    positions[:, 2] += camera.mount_height
    dirs = camera._dirs(yaws)
    s_cap = camera.max_range
    half = math.atan(float(np.max(np.abs(camera.a)))) if camera.width else 0.0
    s, ids = cast_numpy(worlds, positions, dirs, camera.b, s_cap, yaws, half)
    g = camera._ground(worlds, positions, dirs)
    ground = g < s
    s = np.where(ground, g, s)
    ids = np.where(ground, ID_GROUND, ids)
    persp = s * camera.ray_scale[None]
    out = ~(persp <= camera.max_range)
    persp = np.where(out, camera.max_range, persp)
    planar = np.where(out, camera.max_range, s)
    ids = np.where(out, ID_NONE, ids).astype(np.int32)
    if camera.noise is not None and rng is not None:
        noisy = depth_noise_numpy(camera.noise, persp, rng, camera.max_range)
        planar = noisy / camera.ray_scale[None]
        persp = noisy
    cls = class_images(worlds, ids) if classes else None
    return DepthFrame(planar, persp, ids, cls)


def scan_batch_numpy(lidar, worlds: Sequence[World], positions: np.ndarray, yaws: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Lidar.scan_batch` computed by the numpy reference."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    yaws = np.asarray(yaws, dtype=float).reshape(-1)
    ang = yaws[:, None] + lidar.angles[None, :]
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    s, ids = cast_numpy(worlds, positions, dirs, np.zeros(1), lidar.max_range, yaws,
                        min(math.radians(lidar.fov_deg) / 2, math.pi))
    s, ids = s[:, 0], ids[:, 0]
    out = ~(s <= lidar.max_range)
    return np.where(out, lidar.max_range, s), np.where(out, ID_NONE, ids).astype(np.int32)


def surface_distance_numpy(world: World, x: float, y: float, z: float) -> tuple[float, int]:
    """:meth:`World.surface_distance` computed by the numpy reference."""
    best, best_id = math.inf, ID_NONE
    if world.n_cylinders:
        c = world.cylinders
        d = np.hypot(c[:, 0] - x, c[:, 1] - y) - c[:, 2]
        d = np.where(c[:, 3] >= z, d, np.inf)
        k = int(np.argmin(d))
        if d[k] < best:
            best, best_id = float(d[k]), int(world.ids[k])
    if world.n_boxes:
        b = world.boxes
        dx, dy = x - b[:, 0], y - b[:, 1]
        cs, sn = np.cos(b[:, 4]), np.sin(b[:, 4])
        lx, ly = np.abs(cs * dx + sn * dy) - b[:, 2], np.abs(-sn * dx + cs * dy) - b[:, 3]
        outside = np.hypot(np.maximum(lx, 0), np.maximum(ly, 0))
        d = np.where((lx > 0) | (ly > 0), outside, np.maximum(lx, ly))
        d = np.where(b[:, 5] >= z, d, np.inf)
        k = int(np.argmin(d))
        if d[k] < best:
            best, best_id = float(d[k]), int(world.ids[world.n_cylinders + k])
    return best, best_id


def vehicle_step_numpy(vehicle, command: tuple[float, float, float], dt: float, world: World | None = None,
                       move_world: bool = False):
    """:meth:`Vehicle.step` computed substep by substep in Python and numpy (the reference; also the path for
    worlds with terrain). Moves ``vehicle`` (and the world's moving cylinders) like the method."""
    from navlab.envs.aero.vehicle import StepReport

    if dt <= 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    p = vehicle.params
    u_v = float(np.clip(command[0], -p.max_speed, p.max_speed))
    u_vz = float(np.clip(command[1], -p.max_vz, p.max_vz))
    u_w = float(np.clip(command[2], -p.max_yaw_rate, p.max_yaw_rate))
    obstacle_speed = 0.0
    if world is not None and move_world and world.n_cylinders:
        obstacle_speed = float(np.max(np.hypot(world.velocities[:, 0], world.velocities[:, 1])))
    speed = math.hypot(max(abs(vehicle.v), abs(u_v)), max(abs(vehicle.vz), abs(u_vz))) + obstacle_speed
    max_sub = p.max_substep or p.safety_radius / 2
    n = max(1, int(math.ceil(speed * dt / max_sub)))
    h = dt / n
    k = 1.0 - math.exp(-h / p.tau) if p.tau > 0 else 1.0
    clearance = math.inf
    for i in range(n):
        if world is not None and move_world:
            world.step(h)
        v0, vz0, w0 = vehicle.v, vehicle.vz, vehicle.yaw_rate
        vehicle.v += (u_v - vehicle.v) * k
        vehicle.vz += (u_vz - vehicle.vz) * k
        vehicle.yaw_rate += (u_w - vehicle.yaw_rate) * k
        # trapezoid over the substep
        yaw_mid = vehicle.yaw + 0.5 * h * (w0 + vehicle.yaw_rate) / 2
        vm = 0.5 * (v0 + vehicle.v)
        vehicle.x += vm * math.cos(yaw_mid) * h
        vehicle.y += vm * math.sin(yaw_mid) * h
        vehicle.z += 0.5 * (vz0 + vehicle.vz) * h
        vehicle.yaw = (vehicle.yaw + 0.5 * (w0 + vehicle.yaw_rate) * h + math.pi) % (2 * math.pi) - math.pi
        if vehicle.z > p.z_max:
            vehicle.z, vehicle.vz = p.z_max, min(vehicle.vz, 0.0)
        if world is not None:
            d, hid = surface_distance_numpy(world, vehicle.x, vehicle.y, vehicle.z - p.safety_radius)
            g = vehicle.z - world.ground_height(vehicle.x, vehicle.y)
            if g < d:
                d, hid = g, ID_GROUND
            clearance = min(clearance, d)
            if d < p.safety_radius:
                return StepReport(True, hid, clearance, i + 1)
    return StepReport(False, ID_NONE, clearance, n)


def poisson_disk_numpy(rng: np.random.Generator, bounds: Sequence[float], min_dist: float, k: int = 30,
                       max_points: int | None = None) -> np.ndarray:
    """:func:`navlab.envs.aero.world.poisson_disk` computed by the numpy reference."""
    if min_dist <= 0:
        raise ValueError(f"min_dist must be > 0, got {min_dist}")
    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    if not (xmin < xmax and ymin < ymax):
        raise ValueError(f"bounds must be (xmin, xmax, ymin, ymax) with min < max, got {bounds}")
    cell = min_dist / math.sqrt(2)
    nx, ny = int(math.ceil((xmax - xmin) / cell)), int(math.ceil((ymax - ymin) / cell))
    grid = -np.ones((nx + 10, ny + 10), dtype=int)  # 5 cells of padding on each side
    pts = np.zeros((nx * ny + 1, 2))
    n = 0
    active: list[int] = []

    def add(p: np.ndarray) -> None:
        nonlocal n
        grid[int((p[0] - xmin) / cell) + 5, int((p[1] - ymin) / cell) + 5] = n
        pts[n] = p
        active.append(n)
        n += 1

    add(np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)]))
    while active and (max_points is None or n < max_points):
        idx = int(rng.integers(len(active)))
        base = pts[active[idx]]
        rad = rng.uniform(min_dist, 2 * min_dist, k)
        ang = rng.uniform(0, 2 * math.pi, k)
        cand = base + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        inside = (cand[:, 0] >= xmin) & (cand[:, 0] < xmax) & (cand[:, 1] >= ymin) & (cand[:, 1] < ymax)
        i, j = int((base[0] - xmin) / cell) + 5, int((base[1] - ymin) / cell) + 5
        near = grid[i - 5:i + 6, j - 5:j + 6].ravel()
        near = pts[near[near >= 0]]
        d2 = ((cand[:, None, :] - near[None, :, :]) ** 2).sum(axis=2)
        ok = inside & np.all(d2 >= min_dist ** 2, axis=1)
        if ok.any():
            add(cand[int(np.argmax(ok))])
        else:
            active.pop(idx)
    return pts[:n].copy()


def depth_noise_numpy(noise, depth: np.ndarray, rng: np.random.Generator, max_range: float) -> np.ndarray:
    """:meth:`DepthNoise.apply` computed by the numpy reference."""
    d = np.asarray(depth, dtype=float)
    out = d + rng.normal(0.0, 1.0, d.shape) * (noise.sigma0 + noise.sigma2 * d * d)
    if noise.p_flying > 0:
        right = np.zeros_like(d)
        right[..., :, :-1] = d[..., :, 1:] - d[..., :, :-1]
        down = np.zeros_like(d)
        down[..., :-1, :] = d[..., 1:, :] - d[..., :-1, :]
        jump = np.where(np.abs(right) >= np.abs(down), right, down)
        edge = (np.abs(jump) > noise.edge_jump) & (rng.random(d.shape) < noise.p_flying)
        out = np.where(edge, d + rng.random(d.shape) * jump, out)
    out = np.clip(out, 0.0, max_range)
    if noise.p_dropout > 0:
        out = np.where(rng.random(d.shape) < noise.p_dropout, noise.dropout_value, out)
    return out


def cell_free_share_numpy(depth: np.ndarray, far_m: float, grid: int = 5) -> np.ndarray:
    """:func:`navlab.envs.aero.forest_flight.cell_free_share` computed by the numpy reference."""
    H, W = depth.shape[-2:]
    rb = np.linspace(0, H, grid + 1).round().astype(int)
    cb = np.linspace(0, W, grid + 1).round().astype(int)
    free = (np.asarray(depth) >= far_m).astype(float)
    rows = np.add.reduceat(free, rb[:-1], axis=-2)
    cells = np.add.reduceat(rows, cb[:-1], axis=-1)
    area = np.diff(rb)[:, None] * np.diff(cb)[None, :]
    return cells / area


def depth_to_obs_numpy(depth: np.ndarray, max_range: float) -> np.ndarray:
    """:meth:`AeroForestEnv.depth_to_obs` computed by the numpy reference."""
    scaled = np.clip(np.asarray(depth) / max_range, 0.0, 1.0) * 255.0
    return np.round(scaled).astype(np.uint8)[None]
