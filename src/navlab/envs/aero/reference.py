"""Slow per-ray references for the vectorised sensors (tests hold one against the other).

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
