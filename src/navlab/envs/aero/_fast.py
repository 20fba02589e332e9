"""Compiled (numba) kernels of the 2.5D world: ray casting, the vehicle's substeps, surface distances and
Poisson-disk sampling.

Each kernel does, element by element, **the same IEEE operations in the same order** as the vectorised
numpy code it replaces (kept as the reference in :mod:`navlab.envs.aero.reference`), so its results are
bit-identical; ``tests/test_aero_fast_paths.py`` holds each against its reference on many random worlds.
What makes that possible, and is pinned here:

* no ``fastmath`` (no reassociation, no fused multiply-add) and ``error_model="numpy"`` (x/0 gives inf/nan
  as numpy does, instead of raising);
* :func:`_npmin` / :func:`_npmax` are numpy's ``minimum`` / ``maximum`` (NaN propagates);
* transcendental functions whose numpy (SIMD) version may differ from the C library's in the last bit
  (``arctan2``, ``arcsin``, ``exp``) are never evaluated here where the reference used numpy: the caller
  passes their results in, or (the camera's field-of-view cull) the kernel flags the rare obstacle whose
  decision lies within ``band`` (1e-9) rad of the boundary and the caller decides it with the reference's numpy
  code.
  ``hypot``, ``sqrt``, ``cos`` and ``sin`` are the C library's in both numpy and numba here (the tests check
  that too);
* Poisson-disk sampling draws from the caller's ``numpy.random.Generator`` through numba's port of numpy's
  distributions, which consumes the bit generator exactly as numpy does (same stream, same values).

Imported lazily (numba's import and the first compilation are paid on first use; compiled code is cached
in ``__pycache__``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, error_model="numpy", nogil=True)
_INT32_MAX = np.iinfo(np.int32).max
_ID_NONE = -1
_ID_GROUND = 0


@njit(inline="always")
def _npmin(a, b):
    """``np.minimum`` for two floats (NaN propagates)."""
    return a if (a <= b or a != a) else b


@njit(inline="always")
def _npmax(a, b):
    """``np.maximum`` for two floats (NaN propagates)."""
    return a if (a >= b or a != a) else b


# ------------------------------------------------------------------------------------------ ray casting
@njit(**_JIT)
def camera_dirs(a, c, s, out):
    """``out[w] = (c - a[w]·s, s + a[w]·c)``; returns ``max_w |out[w]|`` (``np.linalg.norm`` per row)."""
    best = -np.inf
    for w in range(a.shape[0]):
        dx = c - a[w] * s
        dy = s + a[w] * c
        out[w, 0] = dx
        out[w, 1] = dy
        n = math.sqrt(dx * dx + dy * dy)
        if n > best or n != n:
            best = n
    return best


@njit(**_JIT)
def max_norm(dirs):
    best = -np.inf
    for w in range(dirs.shape[0]):
        n = math.sqrt(dirs[w, 0] * dirs[w, 0] + dirs[w, 1] * dirs[w, 1])
        if n > best or n != n:
            best = n
    return best


@njit(**_JIT)
def cull(cyl, box, ox, oy, yaw, half_fov, max_range, band, keep):
    """The sensors' cull (``sensors._cull_mask``): ``keep[j]`` = 1 (kept), 0 (dropped) or 2 (within ``band`` rad
    of the field-of-view boundary: the caller decides with numpy); cylinders first.
    Returns True when some obstacle needs the caller's decision."""
    nc = cyl.shape[0]
    undecided = False
    angular = half_fov < math.pi / 2
    for j in range(nc + box.shape[0]):
        if j < nc:
            dx = cyl[j, 0] - ox
            dy = cyl[j, 1] - oy
            reach = cyl[j, 2]
            height = cyl[j, 3]
        else:
            b = j - nc
            dx = box[b, 0] - ox
            dy = box[b, 1] - oy
            reach = math.hypot(box[b, 2], box[b, 3])
            height = box[b, 5]
        dist = math.hypot(dx, dy)
        k = 1 if (dist - reach <= max_range and math.isfinite(height)) else 0
        if k == 1 and angular and not (dist <= reach):
            off = abs((math.atan2(dy, dx) - yaw + math.pi) % (2 * math.pi) - math.pi)
            ratio = reach / _npmax(dist, 1e-12)
            ratio = min(max(ratio, 0.0), 1.0)
            lim = half_fov + math.asin(ratio)
            if abs(off - lim) <= band:
                k = 2
                undecided = True
            elif not (off <= lim):
                k = 0
        keep[j] = k
    return undecided


@njit(**_JIT)
def cast(cyl, box, bcs, bsn, ids, keep, decided, ox, oy, oz, yaw, half_fov, reach, band, dirs, slopes, s_cap,
         s_res, id_res):
    """First obstacle hit of every ray of one world (ground excluded): ``s_res`` (H, W) forward distance
    (inf: none), ``id_res`` (H, W) instance id (-1: none). The same computation as
    :func:`navlab.envs.aero.reference.cast_numpy` (cull, footprint intervals, occluders, per-row partial test).

    Unless ``decided`` (``keep`` already holds the cull), culls first (:func:`cull`) and returns True without
    casting when an obstacle needs the caller's decision; returns False once cast."""
    if not decided:
        if cull(cyl, box, ox, oy, yaw, half_fov, reach, band, keep):
            return True
    nc = cyl.shape[0]
    H = slopes.shape[0]
    W = dirs.shape[0]
    # the kept obstacles, cylinders first (the order decides ties: the first, i.e. smallest id, wins)
    K = 0
    for j in range(keep.shape[0]):
        if keep[j] == 1:
            K += 1
    sel = np.empty(K, np.int64)
    K = 0
    for j in range(keep.shape[0]):
        if keep[j] == 1:
            sel[K] = j
            K += 1
    n_cyl = 0
    for q in range(K):
        if sel[q] < nc:
            n_cyl += 1
    # per-obstacle constants
    px = np.empty(K)
    py = np.empty(K)
    cc = np.empty(K)
    hrel = np.empty(K)
    oid = np.empty(K, np.int32)
    hl = np.empty(K)
    hw = np.empty(K)
    cs = np.empty(K)
    sn = np.empty(K)
    lox = np.empty(K)
    loy = np.empty(K)
    for q in range(K):
        j = sel[q]
        oid[q] = ids[j]
        if j < nc:
            px[q] = ox - cyl[j, 0]
            py[q] = oy - cyl[j, 1]
            r = cyl[j, 2]
            cc[q] = px[q] * px[q] + py[q] * py[q] - r * r
            hrel[q] = cyl[j, 3] - oz
        else:
            b = j - nc
            qx = ox - box[b, 0]
            qy = oy - box[b, 1]
            cs[q] = bcs[b]
            sn[q] = bsn[b]
            lox[q] = bcs[b] * qx + bsn[b] * qy
            loy[q] = -bsn[b] * qx + bcs[b] * qy
            hl[q] = box[b, 2]
            hw[q] = box[b, 3]
            hrel[q] = box[b, 5] - oz
    b_max = -np.inf
    for h in range(H):
        b_max = _npmax(b_max, slopes[h])
    if not (b_max > 0.0):  # Python's max(b_max, 0.0)
        b_max = 0.0
    cap = s_cap
    s_in = np.empty(K)
    s_ex = np.empty(K)
    full = np.empty(K, np.bool_)
    inf = np.inf
    for w in range(W):
        dx = dirs[w, 0]
        dy = dirs[w, 1]
        A = dx * dx + dy * dy
        occ_s = inf
        occ_q = -1
        for q in range(K):
            if q < n_cyl:
                Bh = dx * px[q] + dy * py[q]
                disc = Bh * Bh - A * cc[q]
                sq = math.sqrt(_npmax(disc, 0.0))
                c_in = (-Bh - sq) / A
                c_out = (-Bh + sq) / A
                if disc < 0 or c_out < 0:
                    c_in = inf
                else:
                    c_in = _npmax(c_in, 0.0)
                s_in[q] = c_in
                s_ex[q] = c_out
            else:
                ldx = cs[q] * dx + sn[q] * dy
                ldy = -sn[q] * dx + cs[q] * dy
                t1 = (-hl[q] - lox[q]) / ldx
                t2 = (hl[q] - lox[q]) / ldx
                t3 = (-hw[q] - loy[q]) / ldy
                t4 = (hw[q] - loy[q]) / ldy
                b_in = _npmax(_npmin(t1, t2), _npmin(t3, t4))
                b_out = _npmin(_npmax(t1, t2), _npmax(t3, t4))
                if not (b_in <= b_out) or b_out < 0:
                    b_in = inf
                else:
                    b_in = _npmax(b_in, 0.0)
                s_in[q] = b_in
                s_ex[q] = b_out
            f = hrel[q] >= b_max * s_in[q]
            full[q] = f
            if f and s_in[q] < occ_s:
                occ_s = s_in[q]
                occ_q = q
        if occ_s > cap:
            occ_s = inf
        occ_id = oid[occ_q] if (occ_q >= 0 and occ_s < inf) else _ID_NONE
        for h in range(H):
            s_res[h, w] = occ_s
            id_res[h, w] = occ_id
        lim = _npmin(cap, occ_s)
        for h in range(H):
            b = slopes[h]
            dmin = inf
            lab = _INT32_MAX
            any_partial = False
            for q in range(K):
                if full[q] or not (s_in[q] <= lim):
                    continue
                any_partial = True
                p_in = s_in[q]
                p_h = hrel[q]
                if b > 0:
                    s_top = p_h / b
                    cand = p_in if p_in <= s_top else inf
                elif b == 0:
                    cand = p_in if p_h >= 0 else inf
                else:
                    if p_h >= 0:
                        cand = p_in
                    else:
                        start = _npmax(p_in, p_h / b)
                        cand = start if start <= s_ex[q] else inf
                if cand < dmin or (dmin != dmin):
                    dmin = cand
                    lab = oid[q] if math.isfinite(cand) else _INT32_MAX
                elif cand == dmin and math.isfinite(cand) and oid[q] < lab:
                    lab = oid[q]
            if not any_partial:
                break  # no partial obstacle in this column: the same for every row
            if dmin < s_res[h, w]:
                s_res[h, w] = dmin
                id_res[h, w] = lab
    return False


@njit(**_JIT)
def camera_finish(s, ids, z, slopes, flat, g, ray_scale, max_range, planar, persp, out_ids):
    """The ground (flat: ``-z / b`` for rows looking down; else the given ``g``) and the range limit."""
    H, W = s.shape
    for h in range(H):
        b = slopes[h]
        if flat:
            gv = (-z) / _npmin(b, -1e-300) if b < 0 else np.inf
        for w in range(W):
            if not flat:
                gv = g[h, w]
            sv = s[h, w]
            iv = ids[h, w]
            if gv < sv:
                sv = gv
                iv = _ID_GROUND
            p = sv * ray_scale[h, w]
            if not (p <= max_range):
                persp[h, w] = max_range
                planar[h, w] = max_range
                out_ids[h, w] = _ID_NONE
            else:
                persp[h, w] = p
                planar[h, w] = sv
                out_ids[h, w] = iv


@njit(**_JIT)
def range_finish(s, ids, max_range, ranges, out_ids):
    for w in range(s.shape[0]):
        if not (s[w] <= max_range):
            ranges[w] = max_range
            out_ids[w] = _ID_NONE
        else:
            ranges[w] = s[w]
            out_ids[w] = ids[w]


# ------------------------------------------------------------------------------------------ world, vehicle
@njit(inline="always")
def _surface(cyl, box, bcs, bsn, ids, x, y, z):
    best = np.inf
    best_id = _ID_NONE
    nc = cyl.shape[0]
    if nc:
        dk = np.inf
        k = 0
        for n in range(nc):
            d = math.hypot(cyl[n, 0] - x, cyl[n, 1] - y) - cyl[n, 2]
            if not (cyl[n, 3] >= z):
                d = np.inf
            if d < dk:
                dk = d
                k = n
        if dk < best:
            best = dk
            best_id = ids[k]
    nb = box.shape[0]
    if nb:
        dk = np.inf
        k = 0
        for n in range(nb):
            dx = x - box[n, 0]
            dy = y - box[n, 1]
            lx = abs(bcs[n] * dx + bsn[n] * dy) - box[n, 2]
            ly = abs(-bsn[n] * dx + bcs[n] * dy) - box[n, 3]
            if lx > 0 or ly > 0:
                d = math.hypot(_npmax(lx, 0.0), _npmax(ly, 0.0))
            else:
                d = _npmax(lx, ly)
            if not (box[n, 5] >= z):
                d = np.inf
            if d < dk:
                dk = d
                k = n
        if dk < best:
            best = dk
            best_id = ids[nc + k]
    return best, best_id


@njit(**_JIT)
def surface_distance(cyl, box, bcs, bsn, ids, x, y, z):
    return _surface(cyl, box, bcs, bsn, ids, x, y, z)


@njit(**_JIT)
def fly(state, u_v, u_vz, u_w, n, h, k, z_max, safety_radius, check, move, cyl, vel, box, bcs, bsn, ids,
        xmin, xmax, ymin, ymax, time):
    """``n`` substeps of :meth:`navlab.envs.aero.vehicle.Vehicle.step` on a flat-ground world (``check``: test
    collisions; ``move``: advance and bounce the moving cylinders first). ``state`` = ``[x, y, z, yaw, v, vz,
    yaw_rate]`` is updated in place, as are ``cyl`` and ``vel``. Returns (collided, hit id, clearance,
    substeps, world time)."""
    x, y, z, yaw, v, vz, wr = state[0], state[1], state[2], state[3], state[4], state[5], state[6]
    clearance = np.inf
    nc = cyl.shape[0]
    moving = False
    if move:
        for j in range(nc):
            if vel[j, 0] != 0 or vel[j, 1] != 0:
                moving = True
    collided = False
    hit = _ID_NONE
    done = n
    for i in range(n):
        if move:
            time += h
            if moving:
                for j in range(nc):
                    cyl[j, 0] += vel[j, 0] * h
                    cyl[j, 1] += vel[j, 1] * h
                for axis in range(2):
                    lo = xmin if axis == 0 else ymin
                    hi = xmax if axis == 0 else ymax
                    for j in range(nc):
                        r = cyl[j, 2]
                        c = cyl[j, axis]
                        low = c - r < lo
                        high = c + r > hi
                        if low:
                            c = 2 * (lo + r) - c
                        if high:
                            c = 2 * (hi - r) - c
                        cyl[j, axis] = c
                        if low or high:
                            vel[j, axis] *= -1
        v0, vz0, w0 = v, vz, wr
        v += (u_v - v) * k
        vz += (u_vz - vz) * k
        wr += (u_w - wr) * k
        yaw_mid = yaw + 0.5 * h * (w0 + wr) / 2
        vm = 0.5 * (v0 + v)
        x += vm * math.cos(yaw_mid) * h
        y += vm * math.sin(yaw_mid) * h
        z += 0.5 * (vz0 + vz) * h
        yaw = (yaw + 0.5 * (w0 + wr) * h + math.pi) % (2 * math.pi) - math.pi
        if z > z_max:
            z = z_max
            if 0.0 < vz:  # Python's min(vz, 0.0)
                vz = 0.0
        if check:
            d, hid = _surface(cyl, box, bcs, bsn, ids, x, y, z - safety_radius)
            g = z - 0.0
            if g < d:
                d = g
                hid = _ID_GROUND
            if d < clearance:
                clearance = d
            if d < safety_radius:
                collided = True
                hit = hid
                done = i + 1
                break
    state[0], state[1], state[2], state[3], state[4], state[5], state[6] = x, y, z, yaw, v, vz, wr
    return collided, hit, clearance, done, time


# ------------------------------------------------------------------------------------------ Poisson disk
@njit(**_JIT)
def poisson_disk(rng, xmin, xmax, ymin, ymax, min_dist, min_dist_sq, k, max_points, cell, nx, ny):
    """Bridson's sampling exactly as :func:`navlab.envs.aero.reference.poisson_disk_numpy` (same draws from
    ``rng`` in the same order); ``max_points < 0``: no limit."""
    grid = np.full((nx + 10, ny + 10), -1, np.int64)
    pts = np.zeros((nx * ny + 1, 2))
    active = np.empty(nx * ny + 1, np.int64)
    na = 0
    n = 0
    p0 = rng.uniform(xmin, xmax)
    p1 = rng.uniform(ymin, ymax)
    grid[int((p0 - xmin) / cell) + 5, int((p1 - ymin) / cell) + 5] = n
    pts[n, 0] = p0
    pts[n, 1] = p1
    active[na] = n
    na += 1
    n += 1
    near = np.empty(121, np.int64)
    while na > 0 and (max_points < 0 or n < max_points):
        idx = rng.integers(0, na)
        bx = pts[active[idx], 0]
        by = pts[active[idx], 1]
        rad = rng.uniform(min_dist, 2 * min_dist, k)
        ang = rng.uniform(0, 2 * math.pi, k)
        i = int((bx - xmin) / cell) + 5
        j = int((by - ymin) / cell) + 5
        m = 0
        for a in range(max(i - 5, 0), min(i + 6, grid.shape[0])):
            for b in range(max(j - 5, 0), min(j + 6, grid.shape[1])):
                if grid[a, b] >= 0:
                    near[m] = grid[a, b]
                    m += 1
        found = -1
        cx = 0.0
        cy = 0.0
        for c in range(k):
            cx = bx + rad[c] * math.cos(ang[c])
            cy = by + rad[c] * math.sin(ang[c])
            if not (cx >= xmin and cx < xmax and cy >= ymin and cy < ymax):
                continue
            ok = True
            for q in range(m):
                ddx = cx - pts[near[q], 0]
                ddy = cy - pts[near[q], 1]
                if not (ddx * ddx + ddy * ddy >= min_dist_sq):
                    ok = False
                    break
            if ok:
                found = c
                break
        if found >= 0:
            grid[int((cx - xmin) / cell) + 5, int((cy - ymin) / cell) + 5] = n
            pts[n, 0] = cx
            pts[n, 1] = cy
            active[na] = n
            na += 1
            n += 1
        else:
            for q in range(idx, na - 1):
                active[q] = active[q + 1]
            na -= 1
    return pts[:n].copy()


# ------------------------------------------------------------------------------------------ depth noise
@njit(**_JIT)
def depth_noise(d, z, u_edge, u_val, u_drop, sigma0, sigma2, p_flying, edge_jump, p_dropout, dropout_value,
                max_range, out):
    """:meth:`navlab.envs.aero.sensors.DepthNoise.apply` on ``d`` (B, H, W) given its draws (``z`` normal,
    ``u_edge``, ``u_val``, ``u_drop`` uniform, each of ``d``'s shape): the arithmetic of
    :func:`navlab.envs.aero.reference.depth_noise_numpy`."""
    B, H, W = d.shape
    for b in range(B):
        for y in range(H):
            for x in range(W):
                dv = d[b, y, x]
                out[b, y, x] = dv + z[b, y, x] * (sigma0 + sigma2 * dv * dv)
    if p_flying > 0:
        for b in range(B):
            for y in range(H):
                for x in range(W):
                    dv = d[b, y, x]
                    right = d[b, y, x + 1] - dv if x + 1 < W else 0.0
                    down = d[b, y + 1, x] - dv if y + 1 < H else 0.0
                    jump = right if abs(right) >= abs(down) else down
                    if abs(jump) > edge_jump and u_edge[b, y, x] < p_flying:
                        out[b, y, x] = dv + u_val[b, y, x] * jump
    for b in range(B):
        for y in range(H):
            for x in range(W):
                o = out[b, y, x]
                if o < 0.0:
                    out[b, y, x] = 0.0
                elif o > max_range:
                    out[b, y, x] = max_range
                if p_dropout > 0 and u_drop[b, y, x] < p_dropout:
                    out[b, y, x] = dropout_value


# ------------------------------------------------------------------------------------------ AeroForest-v0
@njit(**_JIT)
def cell_free_share(depth, far_m, rb, cb, area, out):
    """``forest_flight.cell_free_share`` of one (H, W) image with strictly increasing cell bounds ``rb``,
    ``cb``: the share of pixels at depth >= ``far_m`` per cell (counts are exact, then ``count / area``)."""
    G, K = rb.shape[0] - 1, cb.shape[0] - 1
    for i in range(G):
        for j in range(K):
            c = 0.0
            for y in range(rb[i], rb[i + 1]):
                for x in range(cb[j], cb[j + 1]):
                    if depth[y, x] >= far_m:
                        c += 1.0
            out[i, j] = c / area[i, j]


@njit(**_JIT)
def depth_to_uint8(depth, max_range, out):
    """``round(clip(depth / max_range, 0, 1) · 255)`` as uint8 (round half to even, as ``np.round``)."""
    H, W = depth.shape
    for y in range(H):
        for x in range(W):
            v = depth[y, x] / max_range
            if v < 0.0:
                v = 0.0
            elif v > 1.0:
                v = 1.0
            out[y, x] = np.uint8(np.rint(v * 255.0))
