"""SaferSAC's perception: depth-semantic 3D obstacle detection (Eqs. 3-5), a Kalman tracker per object
that tells static from dynamic obstacles, and the "w/o SI" U-depth detector.

Inputs are plain arrays as a depth camera gives them (here :class:`navlab.envs.aero.sensors.DepthCamera`):
planar depth (along the optical axis), perspective depth (Euclidean range), and a segmentation image
whose grey value is an object identifier. Nothing here knows the simulator.

Camera frame (the paper's, Eq. 4): ``x`` forward (= planar depth), ``y`` to the right, ``z`` down.

Pinned choices (the paper is silent; see ``docs/ch06.md``):

* **Grouping**: each grey value's mask is split into connected components by ``scipy.ndimage.label``
  (8-connectivity). With a simulator's *instance* image (unique id per object) the parts of one id
  that an occluder splits are merged back into one obstacle (``merge_same_id=True``, the default);
  with an AirSim-like image where many objects share a grey value, pass ``merge_same_id=False`` and each
  component is a candidate. Ids ``<= 0`` (ground, sky) are not obstacles. Components of fewer than
  ``min_pixels`` pixels are dropped.
* **Outliers** (Eq. 5): the planar depths of a candidate are first filtered by IQR
  (``[Q1 - 3·IQR, Q3 + 3·IQR]``, Tukey's fence for the "extreme outliers" the paper names), then by MAD around the median of the survivors
  (``|d - d_med| <= 3·1.4826·MAD``, with MAD floored at ``mad_floor`` = 15 cm so a curved or flat face keeps its pixels).
  ``d_min, d_max`` of the survivors give the thickness; the lateral and vertical extents come from the
  survivors' Eq. 4 points. Depth ``<= 0`` (dropouts) and pixels at the range limit are invalid.
* **Distance** of an obstacle: the smallest perspective range among its surviving pixels (the nearest
  visible surface); **direction**: unit vector to the box centre.
* **Kalman filter**: per object, state ``[x, y, vx, vy]`` in the world's horizontal plane (the detector's
  box centre moved to the world by the vehicle's known pose), constant velocity, white-acceleration
  process noise ``σ_a = 1 m/s²``, measurement noise ``σ_z = 0.5 m``, initial velocity std 3 m/s. An object is
  *dynamic* once it has at least ``min_updates = 3`` updates and ``|v̂| > v_dynamic = 0.6 m/s``.
  Tracks unseen for ``max_missed = 4`` frames are dropped. Without ids (U-depth) measurements are
  associated to tracks greedily by nearest predicted position within ``gate = 3 m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

__all__ = [
    "CameraIntrinsics", "Detection", "pixel_offsets", "points_eq4", "points_pinhole", "iqr_mad_filter",
    "detect_semantic", "detect_udepth", "detect_semantic_reference", "detect_udepth_reference", "KalmanCV",
    "ObstacleTracker",
]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: image size (pixels), focal length ``f`` (pixels, square pixels), range (m)."""

    width: int
    height: int
    f: float
    max_range: float

    @classmethod
    def from_fov(cls, width: int, height: int, fov_deg: float, max_range: float) -> "CameraIntrinsics":
        return cls(int(width), int(height), (width / 2) / math.tan(math.radians(fov_deg) / 2), float(max_range))

    @property
    def cx(self) -> float:  # Eq. 3: C_x = (W - 1)/2
        return (self.width - 1) / 2

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2


@dataclass
class Detection:
    """One detected obstacle, camera frame (x forward, y right, z down), metres.

    ``size`` = (width along y, height along z, thickness along x); ``centre`` = the box centre;
    ``distance`` = nearest visible surface range; ``direction`` = unit vector to ``centre``.
    ``label`` = the grey value (object id) or -1 (U-depth); ``n_pixels`` = surviving pixels;
    ``box`` = ``(x_min, x_max, y_min, y_max, z_min, z_max)``.
    """

    label: int
    centre: np.ndarray
    size: np.ndarray
    distance: float
    n_pixels: int
    box: np.ndarray
    n_parts: int = 1

    @property
    def direction(self) -> np.ndarray:
        n = float(np.linalg.norm(self.centre))
        return self.centre / n if n > 0 else np.array([1.0, 0.0, 0.0])


def pixel_offsets(cam: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3: ``y_off = u - C_x``, ``z_off = v - C_y`` for every pixel, each (H, W)."""
    u = np.arange(cam.width, dtype=float)[None, :]
    v = np.arange(cam.height, dtype=float)[:, None]
    return np.broadcast_to(u - cam.cx, (cam.height, cam.width)), np.broadcast_to(v - cam.cy, (cam.height, cam.width))


def points_eq4(planar: np.ndarray, perspective: np.ndarray, cam: CameraIntrinsics) -> np.ndarray:
    """Eq. 4: ``x = d_pla``, ``(y, z) = sqrt(d_persp² - d_pla²) · (y_off, z_off)/r``; shape (H, W, 3).

    Uses only the two depth images and pixel offsets (no focal length); the centre pixel (``r = 0``) gets
    ``y = z = 0``.
    """
    y_off, z_off = pixel_offsets(cam)
    r = np.hypot(y_off, z_off)
    lateral = np.sqrt(np.maximum(np.asarray(perspective, float) ** 2 - np.asarray(planar, float) ** 2, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.where(r > 0, lateral * y_off / r, 0.0)
        z = np.where(r > 0, lateral * z_off / r, 0.0)
    return np.stack([np.asarray(planar, float), y, z], axis=-1)


def points_pinhole(planar: np.ndarray, cam: CameraIntrinsics) -> np.ndarray:
    """Ordinary pinhole unprojection ``(d, d·y_off/f, d·z_off/f)`` (the test's reference for Eq. 4)."""
    y_off, z_off = pixel_offsets(cam)
    d = np.asarray(planar, float)
    return np.stack([d, d * y_off / cam.f, d * z_off / cam.f], axis=-1)


def iqr_mad_filter(depths: np.ndarray, *, k_iqr: float = 3.0, k_mad: float = 3.0, mad_floor: float = 0.15
                   ) -> np.ndarray:
    """Boolean mask of the depths that survive IQR then MAD filtering (Eq. 5)."""
    d = np.asarray(depths, float)
    keep = np.ones(d.shape, bool)
    if d.size < 4:
        return keep
    q1, q3 = np.percentile(d, [25, 75])
    iqr = q3 - q1
    keep &= (d >= q1 - k_iqr * iqr) & (d <= q3 + k_iqr * iqr)  # global coarse filter
    med = np.median(d[keep])
    mad = max(float(np.median(np.abs(d[keep] - med))), mad_floor)  # Eq. 5
    keep &= np.abs(d - med) <= k_mad * 1.4826 * mad  # local fine filter
    return keep


def _detection(label: int, pts: np.ndarray, persp: np.ndarray, robust: bool, n_parts: int = 1) -> Detection | None:
    if len(pts) == 0:
        return None
    keep = iqr_mad_filter(pts[:, 0]) if robust else np.ones(len(pts), bool)
    p = pts[keep]
    if len(p) == 0:
        return None
    lo, hi = p.min(axis=0), p.max(axis=0)
    box = np.array([lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]])
    return Detection(label=int(label), centre=(lo + hi) / 2, size=np.array([hi[1] - lo[1], hi[2] - lo[2], hi[0] - lo[0]]),
                     distance=float(persp[keep].min()), n_pixels=int(keep.sum()), box=box, n_parts=n_parts)


def detect_semantic_reference(planar: np.ndarray, perspective: np.ndarray, segmentation: np.ndarray,
                              cam: CameraIntrinsics, *, robust: bool = True, merge_same_id: bool = True,
                              min_pixels: int = 3) -> list[Detection]:
    """Depth-semantic detection: Eq. 3-4 points, one group per object id, IQR+MAD (Eq. 5), 3D boxes.

    Args:
        planar, perspective: (H, W) depths (m). segmentation: (H, W) int object ids (<= 0: not an obstacle).
        robust: apply the IQR+MAD filter (``False``: raw min/max, for the notebook's comparison).
    Returns:
        detections sorted by ``distance``.
    """
    planar, perspective, seg = np.asarray(planar, float), np.asarray(perspective, float), np.asarray(segmentation)
    if not (planar.shape == perspective.shape == seg.shape == (cam.height, cam.width)):
        raise ValueError(f"planar, perspective and segmentation must all be ({cam.height}, {cam.width}), "
                         f"got {planar.shape}, {perspective.shape}, {seg.shape}")
    pts = points_eq4(planar, perspective, cam)
    valid = (planar > 0) & (perspective < cam.max_range - 1e-6) & (seg > 0)
    out: list[Detection] = []
    structure = np.ones((3, 3), bool)
    for gid in np.unique(seg[valid]):
        comps, n = ndimage.label(valid & (seg == gid), structure=structure)
        sizes = np.bincount(comps.ravel(), minlength=n + 1)[1:]
        kept = [k + 1 for k in range(n) if sizes[k] >= min_pixels]
        groups = [kept] if merge_same_id else [[k] for k in kept]
        for g in groups:
            if not g:
                continue
            m = np.isin(comps, g)
            det = _detection(int(gid), pts[m], perspective[m], robust, n_parts=len(g))
            if det is not None:
                out.append(det)
    return sorted(out, key=lambda d: d.distance)


def detect_udepth_reference(planar: np.ndarray, perspective: np.ndarray, cam: CameraIntrinsics, *,
                            bin_size: float = 0.5, min_height: float = 2.0, camera_height: float | None = None,
                            robust: bool = True, min_pixels: int = 3, median: int = 3) -> list[Detection]:
    """The "w/o SI" detector: U-depth map (Lin, Zhu and Alonso-Mora 2020) from depth only.

    The U-depth map counts, for each image column and depth bin, the pixels at that depth. A vertical
    obstacle of height ``h`` at depth ``d`` fills about ``h·f/d`` pixels of one bin; the ground spreads
    over many bins. Cells with at least ``max(min_pixels, min_height·f/d)`` pixels are obstacle cells;
    connected cells (``ndimage.label``) form one obstacle, whose pixels (columns of the blob, depth
    within its bins) give the box; boxes lower than ``min_height / 2`` are dropped. If ``camera_height`` is known,
    pixels within 0.3 m of the ground are removed first. The depth images are first passed through a
    ``median`` × ``median`` median filter (speckle and flying pixels would otherwise fill U-depth cells; without
    semantics there is no mask to confine them). Labels are -1 (no identity).
    """
    planar, perspective = np.asarray(planar, float), np.asarray(perspective, float)
    if planar.shape != (cam.height, cam.width) or perspective.shape != planar.shape:
        raise ValueError(f"planar and perspective must be ({cam.height}, {cam.width})")
    if median > 1:
        ratio = np.where(planar > 0, perspective / np.maximum(planar, 1e-9), 1.0)
        planar = ndimage.median_filter(planar, size=median, mode="nearest")
        perspective = planar * ratio  # keep the exact per-pixel ray geometry of Eq. 4
    pts = points_eq4(planar, perspective, cam)
    valid = (planar > 0) & (perspective < cam.max_range - 1e-6)
    if camera_height is not None:
        valid &= pts[..., 2] < camera_height - 0.3  # z down: ground at z = camera_height
    n_bins = int(math.ceil(cam.max_range / bin_size))
    b = np.clip((planar / bin_size).astype(int), 0, n_bins - 1)
    cols = np.broadcast_to(np.arange(cam.width)[None, :], planar.shape)
    umap = np.zeros((n_bins, cam.width), int)
    np.add.at(umap, (b[valid], cols[valid]), 1)
    centres = (np.arange(n_bins) + 0.5) * bin_size
    need = np.maximum(min_pixels, min_height * cam.f / centres)[:, None]
    cells = umap >= need
    blobs, n = ndimage.label(cells, structure=np.ones((3, 3), bool))
    out: list[Detection] = []
    for k in range(1, n + 1):
        cell = blobs == k
        m = valid & cell[b, cols]
        det = _detection(-1, pts[m], perspective[m], robust)
        if det is not None and det.n_pixels >= min_pixels and det.size[1] >= min_height / 2:
            out.append(det)
    return sorted(out, key=lambda d: d.distance)


_KERNELS = None


def _kernels():
    """The compiled kernels (:mod:`navlab.agents.safersac._perception_kernels`), imported on first use."""
    global _KERNELS
    if _KERNELS is None:
        from navlab.agents.safersac import _perception_kernels

        _KERNELS = _perception_kernels
    return _KERNELS


def _points(planar: np.ndarray, perspective: np.ndarray, cam: CameraIntrinsics) -> np.ndarray:
    pts = np.empty(planar.shape + (3,))
    _kernels().points_eq4(planar, perspective, float(cam.cx), float(cam.cy), pts)
    return pts


def _detections(out_f: np.ndarray, out_i: np.ndarray, rows) -> list[Detection]:
    return [Detection(label=int(out_i[k, 0]), centre=out_f[k, 0:3].copy(), size=out_f[k, 3:6].copy(),
                      distance=float(out_f[k, 6]), n_pixels=int(out_i[k, 1]), box=out_f[k, 7:13].copy(),
                      n_parts=int(out_i[k, 2])) for k in rows]


def detect_semantic(planar: np.ndarray, perspective: np.ndarray, segmentation: np.ndarray, cam: CameraIntrinsics, *,
                    robust: bool = True, merge_same_id: bool = True, min_pixels: int = 3) -> list[Detection]:
    """Depth-semantic detection: Eq. 3-4 points, one group per object id, IQR+MAD (Eq. 5), 3D boxes.

    Args:
        planar, perspective: (H, W) depths (m). segmentation: (H, W) int object ids (<= 0: not an obstacle).
        robust: apply the IQR+MAD filter (``False``: raw min/max, for the notebook's comparison).
    Returns:
        detections sorted by ``distance``.

    Compiled (:mod:`~navlab.agents.safersac._perception_kernels`); the same detections, bit for bit, as the
    numpy/scipy :func:`detect_semantic_reference` (which also serves ``merge_same_id=False``).
    """
    planar, perspective, seg = np.asarray(planar, float), np.asarray(perspective, float), np.asarray(segmentation)
    if not (planar.shape == perspective.shape == seg.shape == (cam.height, cam.width)):
        raise ValueError(f"planar, perspective and segmentation must all be ({cam.height}, {cam.width}), "
                         f"got {planar.shape}, {perspective.shape}, {seg.shape}")
    if not merge_same_id or seg.dtype.kind not in "iu":
        return detect_semantic_reference(planar, perspective, seg, cam, robust=robust, merge_same_id=merge_same_id,
                                         min_pixels=min_pixels)
    n, out_f, out_i = _kernels().semantic(planar, perspective, seg, float(cam.cx), float(cam.cy),
                                          float(cam.max_range), bool(robust), int(min_pixels))
    return sorted(_detections(out_f, out_i, range(n)), key=lambda d: d.distance)


def detect_udepth(planar: np.ndarray, perspective: np.ndarray, cam: CameraIntrinsics, *, bin_size: float = 0.5,
                  min_height: float = 2.0, camera_height: float | None = None, robust: bool = True,
                  min_pixels: int = 3, median: int = 3) -> list[Detection]:
    """The "w/o SI" detector: U-depth map (Lin, Zhu and Alonso-Mora 2020) from depth only.

    The U-depth map counts, for each image column and depth bin, the pixels at that depth. A vertical
    obstacle of height ``h`` at depth ``d`` fills about ``h·f/d`` pixels of one bin; the ground spreads
    over many bins. Cells with at least ``max(min_pixels, min_height·f/d)`` pixels are obstacle cells;
    connected cells (``ndimage.label``) form one obstacle, whose pixels (columns of the blob, depth
    within its bins) give the box; boxes lower than ``min_height / 2`` are dropped. If ``camera_height`` is known,
    pixels within 0.3 m of the ground are removed first. The depth images are first passed through a
    ``median`` × ``median`` median filter (speckle and flying pixels would otherwise fill U-depth cells; without
    semantics there is no mask to confine them). Labels are -1 (no identity).

    The per-blob work is compiled; the same detections, bit for bit, as :func:`detect_udepth_reference`.
    """
    planar, perspective = np.asarray(planar, float), np.asarray(perspective, float)
    if planar.shape != (cam.height, cam.width) or perspective.shape != planar.shape:
        raise ValueError(f"planar and perspective must be ({cam.height}, {cam.width})")
    if median > 1:
        ratio = np.where(planar > 0, perspective / np.maximum(planar, 1e-9), 1.0)
        planar = ndimage.median_filter(planar, size=median, mode="nearest")
        perspective = planar * ratio  # keep the exact per-pixel ray geometry of Eq. 4
    kern = _kernels()
    pts = _points(planar, perspective, cam)
    valid = (planar > 0) & (perspective < cam.max_range - 1e-6)
    if camera_height is not None:
        valid &= pts[..., 2] < camera_height - 0.3  # z down: ground at z = camera_height
    n_bins = int(math.ceil(cam.max_range / bin_size))
    b = np.clip((planar / bin_size).astype(int), 0, n_bins - 1)
    umap = np.zeros((n_bins, cam.width), int)
    kern.umap_counts(b, valid, n_bins, umap)
    centres = (np.arange(n_bins) + 0.5) * bin_size
    need = np.maximum(min_pixels, min_height * cam.f / centres)[:, None]
    cells = umap >= need
    blobs, n = ndimage.label(cells, structure=np.ones((3, 3), bool))
    out_f = np.empty((n, kern.N_FLOAT))
    out_i = np.empty((n, 3), np.int64)
    kern.udepth(blobs, n, b, valid, pts, perspective, bool(robust), out_f, out_i)
    rows = [k for k in range(n) if out_i[k, 1] and out_i[k, 1] >= min_pixels and out_f[k, 4] >= min_height / 2]
    return sorted(_detections(out_f, out_i, rows), key=lambda d: d.distance)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


_H = np.zeros((2, 4))
_H[0, 0] = _H[1, 1] = 1.0
_H = _frozen(_H)
_EYE4 = _frozen(np.eye(4))
_CV_MODELS: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}


def _cv_model(dt: float, sigma_a: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` and the process noise ``Q = σ_a² · g gᵀ`` of the constant-velocity model for ``dt``: built as the
    filter always built them, once per (dt, σ_a) (the same arrays give the same products)."""
    key = (dt, sigma_a)
    model = _CV_MODELS.get(key)
    if model is None:
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        g = np.array([[dt ** 2 / 2, 0], [0, dt ** 2 / 2], [dt, 0], [0, dt]])
        model = _CV_MODELS[key] = (_frozen(F), _frozen(sigma_a ** 2 * g @ g.T))
    return model


class KalmanCV:
    """Constant-velocity Kalman filter on ``[x, y, vx, vy]`` with position measurements."""

    def __init__(self, xy: np.ndarray, *, sigma_a: float = 1.0, sigma_z: float = 0.5, sigma_v0: float = 3.0):
        self.x = np.array([xy[0], xy[1], 0.0, 0.0], float)
        self.P = np.diag([sigma_z ** 2, sigma_z ** 2, sigma_v0 ** 2, sigma_v0 ** 2])
        self.sigma_a, self.R = sigma_a, np.eye(2) * sigma_z ** 2
        self.n_updates, self.missed = 1, 0

    def predict(self, dt: float) -> None:
        F, Q = _cv_model(dt, self.sigma_a)
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q

    def update(self, z: np.ndarray) -> None:
        H = _H
        y = np.asarray(z, float) - H @ self.x
        S = H @ self.P @ H.T + self.R
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ y
        self.P = (_EYE4 - K @ H) @ self.P
        self.n_updates += 1
        self.missed = 0

    @property
    def position(self) -> np.ndarray:
        return self.x[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[2:].copy()


@dataclass
class Track:
    key: int
    kf: KalmanCV
    detection: Detection
    world_centre: np.ndarray

    def dynamic(self, v_dynamic: float, min_updates: int) -> bool:
        return self.kf.n_updates >= min_updates and float(np.linalg.norm(self.kf.velocity)) > v_dynamic


@dataclass
class ObstacleTracker:
    """One :class:`KalmanCV` per object (by id, or by nearest-neighbour association without ids)."""

    dt: float
    v_dynamic: float = 0.6
    min_updates: int = 3
    max_missed: int = 4
    gate: float = 3.0
    sigma_a: float = 1.0
    sigma_z: float = 0.5
    tracks: dict[int, Track] = field(default_factory=dict)
    _next_key: int = 1_000_000

    def reset(self) -> None:
        self.tracks = {}
        self._next_key = 1_000_000

    @staticmethod
    def to_world(centre_cam: np.ndarray, position: np.ndarray, yaw: float) -> np.ndarray:
        """Camera frame (x fwd, y right, z down) → world (x, y, z up) for a level camera at ``position``, ``yaw``."""
        c, s = math.cos(yaw), math.sin(yaw)
        x, y, z = centre_cam
        return np.array([position[0] + c * x + s * y, position[1] + s * x - c * y, position[2] - z])

    def update(self, detections: list[Detection], position: np.ndarray, yaw: float) -> list[Track]:
        """Predict every track by ``dt``, update with this frame's detections; returns the tracks seen now."""
        for t in self.tracks.values():
            t.kf.predict(self.dt)
            t.kf.missed += 1
        seen: list[Track] = []
        free = {k for k in self.tracks}
        for det in detections:
            wc = self.to_world(det.centre, position, yaw)
            key = det.label if det.label > 0 else None
            if key is None:  # nearest predicted track within the gate
                best, best_d = None, self.gate
                for k in free:
                    d = float(np.linalg.norm(self.tracks[k].kf.position - wc[:2]))
                    if d < best_d:
                        best, best_d = k, d
                key = best if best is not None else self._new_key()
            if key in self.tracks:
                t = self.tracks[key]
                t.kf.update(wc[:2])
                t.detection, t.world_centre = det, wc
            else:
                t = Track(key, KalmanCV(wc[:2], sigma_a=self.sigma_a, sigma_z=self.sigma_z), det, wc)
                self.tracks[key] = t
            free.discard(key)
            seen.append(t)
        for k in [k for k, t in self.tracks.items() if t.kf.missed > self.max_missed]:
            del self.tracks[k]
        return seen

    def _new_key(self) -> int:
        self._next_key += 1
        return self._next_key
