"""Compiled (numba) kernels of SaferSAC's perception: Eq. 4 points, the per-id 8-connected grouping and the
IQR + MAD filter of the depth-semantic detector, and the per-blob gathering of the U-depth detector.

Each kernel performs the same IEEE operations in the same order as the numpy / scipy code it replaces (kept
in :mod:`navlab.agents.safersac.perception` as ``*_reference``), so the detections are bit-identical:

* ``np.percentile(d, [25, 75])`` (method ``linear``) is numpy's own recipe: virtual index ``(n - 1)·q``, the
  two neighbouring order statistics ``a, b`` and ``_lerp``: ``a + (b - a)·γ``, or ``b - (b - a)·(1 - γ)`` when
  ``γ >= 0.5``;
* ``np.median`` is the middle order statistic, or the two middle ones' ``(a + b) / 2``;
* sorting is by a merge sort (the same values as ``np.sort``; numba's ``np.sort`` / ``np.unique`` take many
  seconds to compile);
* ``scipy.ndimage.label`` with a 3 × 3 structure is 8-connectivity; the pixels of a detection are taken in
  raster order, as boolean indexing takes them (the statistics do not depend on the order anyway);
* no ``fastmath``; ``error_model="numpy"``; ``hypot`` and ``sqrt`` are the C library's, as in numpy.

Imported lazily by :mod:`navlab.agents.safersac.perception` (compiled code is cached in ``__pycache__``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, error_model="numpy", nogil=True)
N_FLOAT = 13  # centre (3), size (3), distance, box (6)


@njit(inline="always")
def _npmax(a, b):
    return a if (a >= b or a != a) else b


@njit(**_JIT)
def points_eq4(planar, perspective, cx, cy, out):
    """Eq. 4 for every pixel into ``out`` (H, W, 3): the computation of ``perception.points_eq4``."""
    H, W = planar.shape
    for v in range(H):
        z_off = float(v) - cy
        for u in range(W):
            y_off = float(u) - cx
            r = math.hypot(y_off, z_off)
            p = perspective[v, u]
            q = planar[v, u]
            lateral = math.sqrt(_npmax(p * p - q * q, 0.0))
            out[v, u, 0] = q
            if r > 0:
                out[v, u, 1] = lateral * y_off / r
                out[v, u, 2] = lateral * z_off / r
            else:
                out[v, u, 1] = 0.0
                out[v, u, 2] = 0.0


@njit(**_JIT)
def _sorted(a):
    """An ascending copy of the float array ``a`` (bottom-up merge sort: the same values as ``np.sort``, and far
    cheaper to compile than numba's ``np.sort``)."""
    n = a.shape[0]
    src = a.copy()
    dst = np.empty(n)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i, j, k = lo, mid, lo
            while i < mid and j < hi:
                if src[j] < src[i]:
                    dst[k] = src[j]
                    j += 1
                else:
                    dst[k] = src[i]
                    i += 1
                k += 1
            while i < mid:
                dst[k] = src[i]
                i += 1
                k += 1
            while j < hi:
                dst[k] = src[j]
                j += 1
                k += 1
        src, dst = dst, src
        width *= 2
    return src


@njit(inline="always")
def _percentile(s, q):
    """``np.percentile`` (linear) of the sorted array ``s`` at ``q`` in [0, 1]."""
    n = s.shape[0]
    v = (n - 1) * q
    prev = math.floor(v)
    if v >= n - 1:
        i = n - 1
        j = n - 1
    else:
        i = int(prev)
        j = i + 1
    gamma = v - prev
    a = s[i]
    b = s[j]
    diff = b - a
    if gamma >= 0.5:
        return b - diff * (1 - gamma)
    return a + diff * gamma


@njit(inline="always")
def _median_sorted(s):
    n = s.shape[0]
    if n % 2 == 1:
        return s[(n - 1) // 2] / 1
    return (s[n // 2 - 1] + s[n // 2]) / 2


@njit(inline="always")
def _kth_deviation(s, i0, i1, med, k):
    """The k-th smallest (0-based) of ``abs(s[i] - med)`` for ``i0 <= i < i1``, ``s`` sorted ascending: a merge
    of the two sorted runs below and above ``med`` (the values are the ones ``np.abs(kept - med)`` gives)."""
    j = i0
    while j < i1 and s[j] <= med:
        j += 1
    a = j - 1  # walks down through the values <= med (their deviations ascend)
    b = j  # walks up through the values > med
    val = 0.0
    for _ in range(k + 1):
        if a >= i0 and (b >= i1 or abs(s[a] - med) <= abs(s[b] - med)):
            val = abs(s[a] - med)
            a -= 1
        else:
            val = abs(s[b] - med)
            b += 1
    return val


@njit(**_JIT)
def iqr_mad_keep(d, k_iqr, k_mad, mad_floor, keep):
    """``perception.iqr_mad_filter`` into the boolean array ``keep``: one sort; the IQR survivors are a slice of
    the sorted depths, their median a middle element (or two), the MAD a selection over two sorted runs."""
    n = d.shape[0]
    for i in range(n):
        keep[i] = True
    if n < 4:
        return
    s = _sorted(d)
    q1 = _percentile(s, 0.25)
    q3 = _percentile(s, 0.75)
    iqr = q3 - q1
    lo = q1 - k_iqr * iqr
    hi = q3 + k_iqr * iqr
    for i in range(n):
        keep[i] = (d[i] >= lo) and (d[i] <= hi)
    i0 = 0
    while i0 < n and not (s[i0] >= lo):
        i0 += 1
    i1 = i0
    while i1 < n and s[i1] <= hi:
        i1 += 1
    m = i1 - i0
    med = _median_sorted(s[i0:i1])
    if m % 2 == 1:
        mad = _kth_deviation(s, i0, i1, med, (m - 1) // 2) / 1
    else:
        mad = (_kth_deviation(s, i0, i1, med, m // 2 - 1) + _kth_deviation(s, i0, i1, med, m // 2)) / 2
    if mad_floor > mad:  # Python's max(mad, mad_floor)
        mad = mad_floor
    lim = k_mad * 1.4826 * mad
    for i in range(n):
        keep[i] = keep[i] and (abs(d[i] - med) <= lim)


@njit(**_JIT)
def _describe(pix, npix, pts, persp, robust, out, row):
    """Box statistics of ``_detection`` for the pixels ``pix[:npix]`` (flat indices); returns the survivors."""
    W = pts.shape[1]
    d = np.empty(npix)
    for t in range(npix):
        d[t] = pts[pix[t] // W, pix[t] % W, 0]
    keep = np.empty(npix, np.bool_)
    if robust:
        iqr_mad_keep(d, 3.0, 3.0, 0.15, keep)
    else:
        for t in range(npix):
            keep[t] = True
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    dist = np.inf
    count = 0
    for t in range(npix):
        if not keep[t]:
            continue
        y, x = pix[t] // W, pix[t] % W
        for c in range(3):
            val = pts[y, x, c]
            if count == 0 or val < lo[c] or val != val:
                lo[c] = val
            if count == 0 or val > hi[c] or val != val:
                hi[c] = val
        pv = persp[y, x]
        if count == 0 or pv < dist or pv != pv:
            dist = pv
        count += 1
    if count:
        for c in range(3):
            out[row, c] = (lo[c] + hi[c]) / 2
        out[row, 3] = hi[1] - lo[1]
        out[row, 4] = hi[2] - lo[2]
        out[row, 5] = hi[0] - lo[0]
        out[row, 6] = dist
        for c in range(3):
            out[row, 7 + 2 * c] = lo[c]
            out[row, 8 + 2 * c] = hi[c]
    return count


@njit(**_JIT)
def semantic(planar, perspective, seg, cx, cy, max_range, robust, min_pixels):
    """``detect_semantic`` with ``merge_same_id=True``: one candidate per object id (its 8-connected components of
    at least ``min_pixels`` pixels merged), ids ascending. Returns n and ``out_f`` (>= n, 13), ``out_i`` (>= n, 3) =
    (label, surviving pixels, parts) of the first n rows. Eq. 4 points are computed for the kept pixels only."""
    H, W = seg.shape
    lim = max_range - 1e-6
    valid = np.zeros((H, W), np.bool_)
    for y in range(H):
        for x in range(W):
            valid[y, x] = (planar[y, x] > 0) and (perspective[y, x] < lim) and (seg[y, x] > 0)
    comp = np.full((H, W), -1, np.int64)
    stack = np.empty(H * W, np.int64)
    comp_size = np.empty(H * W, np.int64)
    comp_gid = np.empty(H * W, np.int64)
    nc = 0
    for y0 in range(H):
        for x0 in range(W):
            if not valid[y0, x0] or comp[y0, x0] >= 0:
                continue
            gid = seg[y0, x0]
            comp[y0, x0] = nc
            top = 0
            stack[top] = y0 * W + x0
            top += 1
            size = 0
            while top > 0:
                top -= 1
                p = stack[top]
                y, x = p // W, p % W
                size += 1
                for dy in range(-1, 2):
                    yy = y + dy
                    if yy < 0 or yy >= H:
                        continue
                    for dx in range(-1, 2):
                        xx = x + dx
                        if xx < 0 or xx >= W or comp[yy, xx] >= 0:
                            continue
                        if valid[yy, xx] and seg[yy, xx] == gid:
                            comp[yy, xx] = nc
                            stack[top] = yy * W + xx
                            top += 1
            comp_size[nc] = size
            comp_gid[nc] = gid
            nc += 1
    # the distinct ids ascending (np.unique: an insertion sort of the few components' ids), each with its kept
    # components and their pixels in raster order
    order = comp_gid[:nc].copy()
    for i in range(1, nc):
        v = order[i]
        j = i - 1
        while j >= 0 and order[j] > v:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = v
    ng = 0
    for i in range(nc):
        if i == 0 or order[i] != order[i - 1]:
            order[ng] = order[i]
            ng += 1
    gids = order[:ng]
    slot = np.empty(nc, np.int64)  # component -> its id's slot, -1 if dropped (too small)
    parts = np.zeros(ng, np.int64)
    count = np.zeros(ng + 1, np.int64)
    for c in range(nc):
        lo, hi = 0, ng  # binary search of the component's id
        while lo < hi:
            mid = (lo + hi) // 2
            if gids[mid] < comp_gid[c]:
                lo = mid + 1
            else:
                hi = mid
        g = lo
        if comp_size[c] >= min_pixels:
            slot[c] = g
            parts[g] += 1
            count[g + 1] += comp_size[c]
        else:
            slot[c] = -1
    for g in range(ng):
        count[g + 1] += count[g]
    fill = count[:ng].copy()
    pix = np.empty(max(count[ng], 1), np.int64)
    for y in range(H):
        for x in range(W):
            c = comp[y, x]
            if c >= 0 and slot[c] >= 0:
                g = slot[c]
                pix[fill[g]] = y * W + x
                fill[g] += 1
    # Eq. 4 points of the kept pixels (perception.points_eq4's arithmetic)
    pts = np.empty((H, W, 3))
    for t in range(count[ng]):
        y, x = pix[t] // W, pix[t] % W
        z_off = float(y) - cy
        y_off = float(x) - cx
        r = math.hypot(y_off, z_off)
        pp = perspective[y, x]
        q = planar[y, x]
        lateral = math.sqrt(_npmax(pp * pp - q * q, 0.0))
        pts[y, x, 0] = q
        if r > 0:
            pts[y, x, 1] = lateral * y_off / r
            pts[y, x, 2] = lateral * z_off / r
        else:
            pts[y, x, 1] = 0.0
            pts[y, x, 2] = 0.0
    out_f = np.empty((ng, N_FLOAT))
    out_i = np.empty((ng, 3), np.int64)
    n_out = 0
    for g in range(ng):
        if parts[g] == 0:
            continue
        npix = count[g + 1] - count[g]
        kept = _describe(pix[count[g]:count[g + 1]], npix, pts, perspective, robust, out_f, n_out)
        if kept:
            out_i[n_out, 0] = gids[g]
            out_i[n_out, 1] = kept
            out_i[n_out, 2] = parts[g]
            n_out += 1
    return n_out, out_f, out_i


@njit(**_JIT)
def umap_counts(bins, valid, n_bins, umap):
    """``np.add.at(umap, (bins[valid], cols[valid]), 1)``."""
    H, W = bins.shape
    for y in range(H):
        for x in range(W):
            if valid[y, x]:
                umap[bins[y, x], x] += 1


@njit(**_JIT)
def udepth(blobs, n_blobs, bins, valid, pts, perspective, robust, out_f, out_i):
    """``detect_udepth``'s loop over U-depth blobs ``1..n_blobs``: blob k's pixels are the valid ones whose (bin,
    column) cell belongs to it. Fills ``out_f`` (n_blobs, 13) and ``out_i[:, 1]`` (surviving pixels, 0: none)."""
    H, W = bins.shape
    count = np.zeros(n_blobs + 1, np.int64)
    for y in range(H):
        for x in range(W):
            if valid[y, x]:
                count[blobs[bins[y, x], x]] += 1
    start = np.zeros(n_blobs + 2, np.int64)
    for k in range(1, n_blobs + 1):
        start[k + 1] = start[k] + count[k]
    fill = start.copy()
    pix = np.empty(max(start[n_blobs + 1], 1), np.int64)
    for y in range(H):
        for x in range(W):
            if valid[y, x]:
                k = blobs[bins[y, x], x]
                if k > 0:
                    pix[fill[k]] = y * W + x
                    fill[k] += 1
    for k in range(1, n_blobs + 1):
        npix = start[k + 1] - start[k]
        out_i[k - 1, 0] = -1
        out_i[k - 1, 2] = 1
        if npix == 0:
            out_i[k - 1, 1] = 0
            continue
        out_i[k - 1, 1] = _describe(pix[start[k]:start[k + 1]], npix, pts, perspective, robust, out_f, k - 1)
