"""The cellular link of a UAV flying over a city: SINR from base stations (thesis Eqs. 1–5).

The connectivity thesis (``shared/papers/004``, Section 3.2, Table 4.2) models the downlink a UAV
receives from ground base stations (BSs) as

    SINR = ρ η(θ) κ(φ) c (x² + Δγ²)^(−β/2) / (I + τ²)                          (Eq. 1)

with a UAV directional antenna of gain η(θ) = 16π/θ², a three-sector BS antenna whose sectors are
8-element uniform linear arrays (ULA) with the array factor κ (Eq. 2), a pathloss exponent β that is
2.1 in line of sight (LoS) and 4 when a building blocks the UAV–BS segment (NLoS), a near-field
pathloss c and noise power τ². The interference I sums the BSs that lie inside the ground annulus
the UAV's antenna illuminates when pointed at its serving BS (Eqs. 3–4). The UAV is served by the
best BS, and the SINR is reported in dB (Eq. 5).

Two evaluation paths compute the same numbers (a test holds them to 1e-9 dB of each other on random
points, and both to an independent loop-based implementation of Eqs. 1–5):

* the **batched** path, :func:`radio_map` / :func:`sinr_db`: N UAV positions at once, numpy-vectorised
  over points in chunks, with explicit loops over the few BSs and buildings (about 2M points per CPU
  second on one core; ``benchmarks/bench_ch03.py`` prints the figure);
* the **per-point** path, :meth:`PreparedScene.sinr_point`: one position in plain Python floats
  (``math``), for the env's step, where numpy's per-call overhead would dominate.

Choices the thesis leaves open, and what this module does (each is repeated where the code makes it):

* **Units: θ in η = 16π/θ².** Table 4.2 gives θ = 45°. The reproduction default
  (``RadioParams.gain_theta_unit = "deg"``) puts θ = 45 into η = 16π/θ² *as the number in degrees*
  (η ≈ 0.0248, −16.0 dB), as the thesis's SINR levels imply: with it the best SINR one BS can give in
  line of sight (:func:`los_ceiling_db`) is 32.5 dB, just above the thesis's best values
  (28.65 / 24.91 / 20.08 dB, Tables 5.4–5.6), whereas with θ in radians (η = 16π/(π/4)² ≈ 81.5,
  +19.1 dB; ``gain_theta_unit = "rad"``, the physically consistent option, kept) it is 67.7 dB, 39 dB
  above anything the thesis reports (:func:`gain_convention_evidence`). The annulus of Eqs. 3–4 is
  geometry and always uses θ as an angle, π/4 rad. Powers are linear watts inside, dB only at the end.
  ``c = −38.4 dB`` is used as the linear factor 10^(−3.84).
* **"Vertical distance" x.** Eq. 1 calls x_{i,j} the "vertical distance" but adds the height
  difference Δγ separately, so x must be the *horizontal* (ground-plane) distance between the UAV's
  ground projection and the BS; (x² + Δγ²)^(1/2) is then the 3-D distance. The elevation angle of
  the UAV seen from the BS is φ = arctan(Δγ / x) (Eq. 2 text; Δλ there is the same height difference).
* **Sector orientation.** Each BS has three ideal 120° sectors with boresights at azimuths
  ``sector_azimuth_deg`` (default 0°, 120°, 240°, measured counter-clockwise from +x). Each sector
  is a vertical 8-element ULA with zero electrical downtilt whose vertical pattern is Eq. 2 with φ
  the elevation angle; the azimuth pattern inside a sector is flat. With ideal sectors the
  orientation decides only *which* sector serves a point (reported in :class:`RadioResult`), not the
  gain. κ(0) = A_t (the broadside limit of Eq. 2).
* **The annulus test (Eqs. 3–4).** When the UAV points its antenna at serving BS j, BS k ≠ j
  interferes if its horizontal distance x_k from the UAV lies in [r_j, R_j] (Eqs. 3–4 with φ_j,
  Δγ_j) *and* its azimuth is within ±θ/2 of BS j's azimuth (the annulus "with an angle of θ"; set
  ``interference_sector=False`` for the full ring). Inside the annulus an interferer is received
  with the same antenna gain η and its own κ(φ_k), pathloss exponent β_k (its own LoS test) and
  distance; outside it contributes nothing (side lobes neglected).
* **Association.** "The UAV connects to the BS with a better signal": for each point the SINR is
  computed with each BS as the serving one (each with its own annulus) and the largest is kept.
* **LoS test.** A building is an axis-aligned box from the ground to its height; the link is NLoS
  when the straight 3-D segment UAV–BS passes through any box (slab test, vectorised over points,
  BSs and buildings).
* **Floor.** Exactly at a null of the ULA pattern the signal is 0; SINR is floored at
  ``SINR_FLOOR_DB`` (−100 dB) so the dB value stays finite.
"""

from __future__ import annotations

import math
from dataclasses import asdict, astuple, dataclass, field, fields
from typing import NamedTuple, Sequence

import numpy as np

from navlab.envs import _validate as check

SINR_FLOOR_DB = -100.0


@dataclass(frozen=True)
class Building:
    """An axis-aligned box building standing on the ground.

    Attributes:
        x, y: centre of the footprint, m.
        width: extent along x, m. depth: extent along y, m.
        height: roof height, m (Table 5.1: 80–110 m).
    """

    x: float
    y: float
    width: float
    depth: float
    height: float

    def __post_init__(self) -> None:
        for name in ("x", "y"):
            check.set_field(self, name, check.number("Building", name, getattr(self, name)))
        for name in ("width", "depth", "height"):
            try:
                value = check.number("Building", name, getattr(self, name), low=0.0, low_open=True)
            except ValueError:
                raise ValueError(f"building {name} (Building.{name}) must be a finite number > 0 m, "
                                 f"got {getattr(self, name)!r}") from None
            check.set_field(self, name, value)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) of the footprint, m."""
        return (self.x - self.width / 2, self.x + self.width / 2,
                self.y - self.depth / 2, self.y + self.depth / 2)


@dataclass(frozen=True)
class BaseStation:
    """A ground base station. ``x, y`` in m; ``height`` of its antenna, m (Table 5.1: 20 m)."""

    x: float
    y: float
    height: float = 20.0

    def __post_init__(self) -> None:
        for name in ("x", "y"):
            check.set_field(self, name, check.number("BaseStation", name, getattr(self, name)))
        check.set_field(self, "height", check.number("BaseStation", "height", self.height, low=0.0))


@dataclass(frozen=True)
class RadioParams:
    """The signal model parameters of Table 4.2 (thesis values as defaults).

    Attributes:
        tx_power_w: BS transmit power ρ, W (40 W).
        beamwidth_deg: UAV antenna beamwidth θ, degrees (45°); radians in Eqs. 3–4 (geometry).
        los_exponent: β_L (2.1). nlos_exponent: β_N (4).
        near_field_db: near-field pathloss c, dB (−38.4 dB).
        noise_w: noise power τ², W (8·10⁻¹³ W).
        bs_elements: A_t, elements of each sector's ULA (8).
        sector_azimuth_deg: boresights of the three ideal sectors (open choice, see module doc).
        interference_sector: restrict the interference annulus to ±θ/2 in azimuth (open choice).
        gain_theta_unit: the unit of θ inside η = 16π/θ²: ``"deg"`` (the reproduction default:
            θ = 45 put in as a number, η ≈ 0.0248; the thesis's SINR values require it, see
            :func:`gain_convention_evidence`) or ``"rad"`` (θ = π/4, η ≈ 81.5, 35.1 dB higher: the
            physically consistent reading, kept as an option; the release before issue 12 used it).
    """

    tx_power_w: float = 40.0
    beamwidth_deg: float = 45.0
    los_exponent: float = 2.1
    nlos_exponent: float = 4.0
    near_field_db: float = -38.4
    noise_w: float = 8e-13
    bs_elements: int = 8
    sector_azimuth_deg: tuple[float, float, float] = (0.0, 120.0, 240.0)
    interference_sector: bool = True
    gain_theta_unit: str = "deg"

    def __post_init__(self) -> None:
        o = "RadioParams"
        if not (check._is_real(self.beamwidth_deg) and 0 < self.beamwidth_deg < 180):
            raise ValueError(f"beamwidth_deg must be in (0, 180) degrees, got {self.beamwidth_deg!r}")
        for name in ("tx_power_w", "noise_w", "los_exponent", "nlos_exponent"):
            check.number(o, name, getattr(self, name), low=0.0, low_open=True)
        check.number(o, "near_field_db", self.near_field_db)
        check.choice(o, "gain_theta_unit", self.gain_theta_unit, ("rad", "deg"))
        try:
            check.integer(o, "bs_elements", self.bs_elements, low=1)
        except ValueError:
            raise ValueError(f"bs_elements must be a positive integer, got {self.bs_elements!r}") from None
        check.set_field(self, "sector_azimuth_deg", check.numbers(o, "sector_azimuth_deg", self.sector_azimuth_deg, 3))
        check.flag(o, "interference_sector", self.interference_sector)

    @property
    def theta_rad(self) -> float:
        """θ in radians (the thesis gives degrees; the formulas need radians)."""
        return math.radians(self.beamwidth_deg)

    @property
    def uav_gain(self) -> float:
        """η(θ) = 16π/θ² (linear), θ in degrees (the default, ``gain_theta_unit == "deg"``) or radians."""
        theta = self.theta_rad if self.gain_theta_unit == "rad" else self.beamwidth_deg
        return 16.0 * math.pi / theta**2

    @property
    def near_field_linear(self) -> float:
        """c as a linear factor: 10^(c_dB/10)."""
        return 10.0 ** (self.near_field_db / 10.0)


@dataclass(frozen=True)
class Scene:
    """The city: area, buildings, base stations, UAV altitude and the radio parameters.

    Raises ``ValueError`` naming the problem when a BS stands inside a building footprint or
    outside the area, or a building leaves the area.
    """

    buildings: tuple[Building, ...]
    base_stations: tuple[BaseStation, ...]
    size: tuple[float, float] = (500.0, 500.0)
    uav_height: float = 100.0
    radio: RadioParams = field(default_factory=RadioParams)

    def __post_init__(self) -> None:
        object.__setattr__(self, "buildings", tuple(self.buildings))
        object.__setattr__(self, "base_stations", tuple(self.base_stations))
        for i, b in enumerate(self.buildings):
            if not isinstance(b, Building):
                raise TypeError(f"Scene.buildings[{i}] must be a Building, got {type(b).__name__}")
        for k, bs in enumerate(self.base_stations):
            if not isinstance(bs, BaseStation):
                raise TypeError(f"Scene.base_stations[{k}] must be a BaseStation, got {type(bs).__name__}")
        if not isinstance(self.radio, RadioParams):
            raise TypeError(f"Scene.radio must be a RadioParams, got {type(self.radio).__name__}")
        check.set_field(self, "size", check.numbers("Scene", "size", self.size, 2, low=0.0, low_open=True))
        check.set_field(self, "uav_height", check.number("Scene", "uav_height", self.uav_height, low=0.0, low_open=True))
        w, h = self.size
        if not self.base_stations:
            raise ValueError("a scene needs at least one base station")
        for i, b in enumerate(self.buildings):
            x0, x1, y0, y1 = b.bounds
            if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
                raise ValueError(f"building {i} (footprint x {x0:g}–{x1:g}, y {y0:g}–{y1:g} m) "
                                 f"leaves the {w:g} m × {h:g} m area")
        for k, bs in enumerate(self.base_stations):
            if not (0 <= bs.x <= w and 0 <= bs.y <= h):
                raise ValueError(f"base station {k} at ({bs.x:g}, {bs.y:g}) m is outside the "
                                 f"{w:g} m × {h:g} m area")
            if bs.height >= self.uav_height:
                raise ValueError(f"base station {k} is {bs.height:g} m high, not below the UAV "
                                 f"altitude {self.uav_height:g} m")
            for i, b in enumerate(self.buildings):
                x0, x1, y0, y1 = b.bounds
                if x0 <= bs.x <= x1 and y0 <= bs.y <= y1:
                    raise ValueError(f"base station {k} at ({bs.x:g}, {bs.y:g}) m overlaps building {i} "
                                     f"(footprint x {x0:g}–{x1:g}, y {y0:g}–{y1:g} m)")

    def boxes(self) -> np.ndarray:
        """(B, 5) array of buildings: x0, x1, y0, y1, height (m)."""
        if not self.buildings:
            return np.zeros((0, 5))
        return np.array([(*b.bounds, b.height) for b in self.buildings], dtype=float)

    def bs_array(self) -> np.ndarray:
        """(J, 3) array of BS positions x, y, z (m)."""
        return np.array([(s.x, s.y, s.height) for s in self.base_stations], dtype=float)

    def to_params(self) -> dict:
        """A JSON-able description (recorded with pretrained agents), generated from the fields:
        every field of the scene; buildings as ``[x, y, width, depth, height]`` and BSs as
        ``[x, y, height]`` (their fields in order); ``radio`` with every field of
        :class:`RadioParams`."""
        out: dict = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("buildings", "base_stations"):
                out[f.name] = [list(astuple(item)) for item in value]
            elif f.name == "radio":
                out[f.name] = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(value).items()}
            else:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def with_base_stations(self, positions: Sequence[Sequence[float]]) -> "Scene":
        """The same scene with BSs at ``positions`` ((x, y) or (x, y, z) in m)."""
        stations = tuple(BaseStation(*map(float, p)) for p in positions)
        return Scene(self.buildings, stations, self.size, self.uav_height, self.radio)


class RadioResult(NamedTuple):
    """Everything :func:`radio_map` computes, per point (N,) unless noted.

    sinr_db: SINR of the best association, dB (Eq. 5).
    serving: index of the serving BS.
    sector: index (0–2) of the serving sector of that BS.
    snr_db: signal-to-noise ratio of the serving link (no interference), dB.
    los: (N, J) bool, True where the UAV–BS segment is clear of buildings.
    """

    sinr_db: np.ndarray
    serving: np.ndarray
    sector: np.ndarray
    snr_db: np.ndarray
    los: np.ndarray


def segment_hits_boxes(p: np.ndarray, q: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Whether segments p→q pass through axis-aligned boxes (slab test, vectorised).

    Args:
        p, q: (..., 3) segment end points (broadcastable to each other), m.
        boxes: (B, 5) rows x0, x1, y0, y1, height; a box spans z from 0 to height.

    Returns:
        (..., B) bool. A segment touching only a face counts as not blocked (strict interior test),
        so a UAV flying exactly at roof height clears the roof.
    """
    p = np.asarray(p, dtype=float)[..., None, :]
    q = np.asarray(q, dtype=float)[..., None, :]
    if boxes.shape[0] == 0:
        return np.zeros(np.broadcast_shapes(p.shape, q.shape)[:-2] + (0,), dtype=bool)
    lo = np.stack([boxes[:, 0], boxes[:, 2], np.zeros(len(boxes))], axis=-1)  # (B, 3)
    hi = np.stack([boxes[:, 1], boxes[:, 3], boxes[:, 4]], axis=-1)
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - p) / d
        t2 = (hi - p) / d
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    # a component of d that is zero: the segment is inside the slab for all t, or never
    parallel = d == 0
    inside = (p > lo) & (p < hi)
    tmin = np.where(parallel, np.where(inside, -np.inf, np.inf), tmin)
    tmax = np.where(parallel, np.where(inside, np.inf, -np.inf), tmax)
    enter = np.maximum(tmin.max(axis=-1), 0.0)
    leave = np.minimum(tmax.min(axis=-1), 1.0)
    return leave > enter


def ula_gain(phi: np.ndarray, elements: int) -> np.ndarray:
    """κ(φ) of Eq. 2: (1/A_t)·sin²(A_t π/2 · sin φ) / sin²(π/2 · sin φ), φ in radians.

    φ is the elevation angle of the UAV seen from the BS (0 = horizon = broadside of the vertical
    array). At sin φ = 0 the ratio is 0/0; its limit A_t is used.
    """
    u = np.sin(phi)
    den = np.sin(0.5 * np.pi * u) ** 2
    num = np.sin(0.5 * elements * np.pi * u) ** 2
    small = den < 1e-15
    return np.where(small, float(elements), num / (elements * np.where(small, 1.0, den)))


def annulus_radii(phi: np.ndarray, dh: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Outer and inner radius (R, r) of the illuminated ground annulus, Eqs. 3 and 4 (m).

    φ: |elevation| of the serving BS (rad); dh: |height difference| (m); θ: beamwidth (rad).
    Eq. 3: R = |Δ|/tan(|φ|−θ/2) if θ/2 < |φ| < π/2−θ/2; |Δ|/tan(π/2−θ) if |φ| > π/2−θ/2; ∞ otherwise.
    Eq. 4: r = |Δ|/tan(|φ|+θ/2) if |φ| < π/2−θ/2; 0 otherwise.
    Eq. 3 is used as printed, including tan(π/2−θ) (not θ/2) in its second case.
    """
    phi = np.abs(phi)
    dh = np.abs(dh)
    half = theta / 2
    mid = (phi > half) & (phi < np.pi / 2 - half)
    steep = phi >= np.pi / 2 - half
    with np.errstate(divide="ignore"):
        R = np.where(mid, dh / np.tan(np.where(mid, phi - half, 1.0)), np.inf)
        R = np.where(steep, dh / np.tan(np.pi / 2 - theta), R)
        r = np.where(phi < np.pi / 2 - half, dh / np.tan(np.minimum(phi + half, np.pi / 2)), 0.0)
    return R, r


def _los_blocked(px: np.ndarray, py: np.ndarray, pz: np.ndarray, bx: float, by: float, bz: float,
                 box: Sequence[float]) -> np.ndarray:
    """Batched slab test of the segments P → B (P (N,) arrays, B one BS) against one box (x0, x1, y0,
    y1, height); the same arithmetic as :func:`segment_hits_boxes` and the per-point path."""
    x0, x1, y0, y1, top = box
    enter = np.zeros(len(px))
    leave = np.ones(len(px))
    for p, q, lo, hi in ((px, bx, x0, x1), (py, by, y0, y1), (pz, bz, 0.0, top)):
        d = q - p
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - p) / d
            t2 = (hi - p) / d
        tmin = np.minimum(t1, t2)
        tmax = np.maximum(t1, t2)
        par = d == 0
        if par.any():  # parallel to this slab: inside it for all t, or never
            inside = (p > lo) & (p < hi)
            tmin = np.where(par, np.where(inside, -np.inf, np.inf), tmin)
            tmax = np.where(par, np.where(inside, np.inf, -np.inf), tmax)
        np.maximum(enter, tmin, out=enter)
        np.minimum(leave, tmax, out=leave)
    return leave > enter


def radio_map(points: np.ndarray, scene: Scene, chunk: int = 16_384) -> RadioResult:
    """Evaluate Eqs. 1–5 at ``points`` (the batched path: many points/UAVs at once).

    Args:
        points: (N, 3) UAV positions x, y, z in m (a single (3,) point is accepted).
        scene: the buildings, BSs and radio parameters.
        chunk: points per numpy pass (keeps the temporaries in cache).

    Returns:
        A :class:`RadioResult` with per-point SINR (dB), serving BS, sector, SNR (dB) and LoS flags.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be an (N, 3) array of x, y, z in metres, got shape {np.shape(points)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contain NaN or infinite coordinates")
    n = len(pts)
    n_bs = len(scene.base_stations)
    out_sinr = np.empty(n)
    out_snr = np.empty(n)
    out_serving = np.empty(n, dtype=np.int64)
    out_sector = np.empty(n, dtype=np.int64)
    out_los = np.empty((n, n_bs), dtype=bool)
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        res = _radio_chunk(pts[s:e], scene)
        out_sinr[s:e], out_serving[s:e], out_sector[s:e], out_snr[s:e], out_los[s:e] = res
    return RadioResult(out_sinr, out_serving, out_sector, out_snr, out_los)


def _radio_chunk(pts: np.ndarray, scene: Scene):
    rp = scene.radio
    prep = prepare(scene)
    px, py, pz = (np.ascontiguousarray(pts[:, i]) for i in range(3))
    n = len(pts)
    n_bs = len(prep.bs)
    DX, DY, X, POWER, R, r = [], [], [], [], [], []
    los = np.empty((n, n_bs), dtype=bool)
    th, cot = prep.tan_half, prep.cot_half
    for j, (bx, by, bz) in enumerate(prep.bs):
        dx = px - bx  # from BS to UAV
        dy = py - by
        dh = pz - bz  # height difference Δγ (UAV above BS)
        hx2 = dx * dx + dy * dy
        x = np.sqrt(hx2)  # horizontal distance (the thesis's "vertical distance")
        adh = np.abs(dh)
        dist2 = hx2 + dh * dh  # squared 3-D distance
        blocked = np.zeros(n, dtype=bool)
        for box in prep.boxes:
            x0, x1, y0, y1, _ = box
            # only the segments whose bounding box meets the open footprint can hit it
            cand = ~(((px <= x0) & (bx <= x0)) | ((px >= x1) & (bx >= x1))
                     | ((py <= y0) & (by <= y0)) | ((py >= y1) & (by >= y1)))
            idx = np.flatnonzero(cand)
            if len(idx):
                blocked[idx] |= _los_blocked(px[idx], py[idx], pz[idx], bx, by, bz, box)
        los[:, j] = ~blocked
        # κ(φ), Eq. 2, with sin φ = |Δγ| / d (φ = arctan(|Δγ| / x)); its 0/0 limit A_t at sin φ = 0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = adh / np.sqrt(dist2)
        u[dist2 == 0] = 0.0
        den = np.sin(0.5 * np.pi * u)
        den *= den
        num = np.sin(prep.half_at_pi * u)
        num *= num
        small = den < 1e-15
        den[small] = 1.0
        kappa = num / (rp.bs_elements * den)
        kappa[small] = float(rp.bs_elements)
        # Eq. 1 numerator, W: pathloss exponent β_L in LoS, β_N where a building blocks the link
        loss = dist2 ** (-rp.los_exponent / 2)
        if blocked.any():
            loss[blocked] = dist2[blocked] ** (-rp.nlos_exponent / 2)
        power = prep.k_power * kappa * loss
        # Eqs. 3-4: the annulus lit when the UAV antenna is aimed at this BS, with tan φ = |Δγ| / x and
        # tan(φ ∓ θ/2) = (tan φ ∓ tan(θ/2)) / (1 ± tan φ tan(θ/2))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = adh / x
            t[x == 0] = np.inf
            steep = t >= cot  # φ ≥ π/2 − θ/2
            mid = (t > th) & ~steep  # θ/2 < φ < π/2 − θ/2
            Rj = np.full(n, np.inf)
            Rj[mid] = adh[mid] * (1.0 + t[mid] * th) / (t[mid] - th)
            Rj[steep] = adh[steep] / prep.tan_steep  # Eq. 3's second case, as printed
            rj = adh * (1.0 - t * th) / (t + th)
            rj[steep] = 0.0
        DX.append(dx), DY.append(dy), X.append(x), POWER.append(power), R.append(Rj), r.append(rj)
    best = np.full(n, -1.0)
    serving = np.zeros(n, dtype=np.int64)
    p_serv = np.zeros(n)
    dxs = np.zeros(n)
    dys = np.zeros(n)
    for j in range(n_bs):
        interference = np.zeros(n)
        for k in range(n_bs):
            if k == j:  # the serving BS is not its own interferer
                continue
            ring = (X[k] >= r[j]) & (X[k] <= R[j])
            if rp.interference_sector:  # |azimuth(k) − azimuth(j)| ≤ θ/2, as cos ≥ cos(θ/2)
                ring &= (DX[j] * DX[k] + DY[j] * DY[k]) >= prep.cos_half * (X[j] * X[k])
            if ring.any():
                interference[ring] += POWER[k][ring]
        interference += rp.noise_w
        sinr_j = POWER[j] / interference  # Eq. 1, BS j serving
        better = sinr_j > best  # association to the best BS (the first one on a tie, like argmax)
        best = np.where(better, sinr_j, best)
        serving[better] = j
        p_serv = np.where(better, POWER[j], p_serv)
        dxs = np.where(better, DX[j], dxs)
        dys = np.where(better, DY[j], dys)
    floor = 10 ** (SINR_FLOOR_DB / 10)
    sinr_db_ = 10 * np.log10(np.maximum(best, floor))  # Eq. 5
    snr_db = 10 * np.log10(np.maximum(p_serv / rp.noise_w, floor))
    # which of the three ideal sectors serves: the one whose boresight is closest to BS -> UAV
    # (largest cosine between the boresight and the direction BS -> UAV)
    bores = np.radians(np.asarray(rp.sector_azimuth_deg))
    sector = np.zeros(n, dtype=np.int64)
    best_cos = np.full(n, -np.inf)
    for i, b in enumerate(bores):
        cos_i = dxs * math.cos(b) + dys * math.sin(b)
        up = cos_i > best_cos
        best_cos = np.where(up, cos_i, best_cos)
        sector[up] = i
    return sinr_db_, serving, sector, snr_db, los


# --------------------------------------------------------------------------- the per-point path
@dataclass(frozen=True)
class PreparedScene:
    """The constants of Eqs. 1–5 for one scene, as plain Python floats, and the per-point SINR.

    Built once per scene by :func:`prepare` (cached). :meth:`sinr_point` is the same computation as
    :func:`radio_map` for one position, without numpy (about 10 µs instead of about 200 µs for
    three BSs and three buildings)."""

    bs: tuple[tuple[float, float, float], ...]
    boxes: tuple[tuple[float, float, float, float, float], ...]
    k_power: float  # ρ·η·c, W
    noise: float
    los_exponent: float
    nlos_exponent: float
    elements: int
    half_at_pi: float  # A_t·π/2
    theta: float  # rad
    cos_half: float  # cos(θ/2)
    tan_half: float  # tan(θ/2)
    cot_half: float  # tan(π/2 − θ/2)
    tan_steep: float  # tan(π/2 − θ), Eq. 3's second case
    sector: bool

    def sinr_point(self, x: float, y: float, z: float) -> tuple[float, int]:
        """(SINR in dB, serving BS index) at one UAV position (m); equals :func:`radio_map`."""
        th, cot = self.tan_half, self.cot_half
        n = len(self.bs)
        dxs, dys, xs, powers, Rs, rs = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
        pi2 = 0.5 * math.pi
        for j, (bx, by, bz) in enumerate(self.bs):
            dx = x - bx
            dy = y - by
            dh = z - bz
            hx = math.sqrt(dx * dx + dy * dy)
            adh = abs(dh)
            d2 = hx * hx + dh * dh
            blocked = False
            for (x0, x1, y0, y1, top) in self.boxes:
                # quick rejection: the segment's bounding box misses the open footprint
                if (x <= x0 and bx <= x0) or (x >= x1 and bx >= x1) or (y <= y0 and by <= y0) or (y >= y1 and by >= y1):
                    continue
                if _slab_hit(x, y, z, bx, by, bz, x0, x1, y0, y1, top):
                    blocked = True
                    break
            u = adh / math.sqrt(d2) if d2 > 0 else 0.0  # sin φ
            den = math.sin(pi2 * u) ** 2
            if den < 1e-15:
                kappa = float(self.elements)
            else:
                kappa = math.sin(self.half_at_pi * u) ** 2 / (self.elements * den)
            powers[j] = self.k_power * kappa * d2 ** (-(self.nlos_exponent if blocked else self.los_exponent) / 2)
            t = adh / hx if hx > 0 else math.inf  # tan φ
            if th < t < cot:
                R = adh * (1.0 + t * th) / (t - th)
            elif t >= cot:
                R = adh / self.tan_steep
            else:
                R = math.inf
            rr = adh * (1.0 - t * th) / (t + th) if t < cot else 0.0
            dxs[j], dys[j], xs[j], Rs[j], rs[j] = dx, dy, hx, R, rr
        best, best_j = -1.0, 0
        for j in range(n):
            interference = 0.0
            for k in range(n):
                if k == j:
                    continue
                if rs[j] <= xs[k] <= Rs[j] and (not self.sector or
                                                 dxs[j] * dxs[k] + dys[j] * dys[k] >= self.cos_half * (xs[j] * xs[k])):
                    interference += powers[k]
            s = powers[j] / (interference + self.noise)
            if s > best:
                best, best_j = s, j
        return 10.0 * math.log10(max(best, _FLOOR_LINEAR)), best_j


_FLOOR_LINEAR = 10 ** (SINR_FLOOR_DB / 10)


def _slab_hit(px: float, py: float, pz: float, qx: float, qy: float, qz: float,
              x0: float, x1: float, y0: float, y1: float, top: float) -> bool:
    """Scalar slab test of the segment p → q against one box (the arithmetic of :func:`_los_blocked`)."""
    enter, leave = 0.0, 1.0
    for p, q, lo, hi in ((px, qx, x0, x1), (py, qy, y0, y1), (pz, qz, 0.0, top)):
        d = q - p
        if d == 0.0:
            if not (lo < p < hi):
                return False
            continue
        t1 = (lo - p) / d
        t2 = (hi - p) / d
        if t1 > t2:
            t1, t2 = t2, t1
        if t1 > enter:
            enter = t1
        if t2 < leave:
            leave = t2
        if leave <= enter:
            return False
    return leave > enter


_PREPARED: dict = {}


def prepare(scene: Scene) -> PreparedScene:
    """The :class:`PreparedScene` of ``scene`` (cached per scene; scenes are immutable)."""
    hit = _PREPARED.get(scene)
    if hit is None:
        rp = scene.radio
        theta = rp.theta_rad
        hit = PreparedScene(
            bs=tuple(tuple(map(float, b)) for b in scene.bs_array()),
            boxes=tuple(tuple(map(float, b)) for b in scene.boxes()),
            k_power=rp.tx_power_w * rp.uav_gain * rp.near_field_linear,
            noise=float(rp.noise_w), los_exponent=float(rp.los_exponent), nlos_exponent=float(rp.nlos_exponent),
            elements=int(rp.bs_elements), half_at_pi=0.5 * rp.bs_elements * math.pi, theta=theta,
            cos_half=math.cos(theta / 2), tan_half=math.tan(theta / 2), cot_half=1.0 / math.tan(theta / 2),
            tan_steep=math.tan(math.pi / 2 - theta), sector=bool(rp.interference_sector))
        if len(_PREPARED) > 64:
            _PREPARED.clear()
        _PREPARED[scene] = hit
    return hit


def sinr_point(x: float, y: float, z: float, scene: Scene) -> tuple[float, int]:
    """(SINR dB, serving BS) at one position: the per-point path (:meth:`PreparedScene.sinr_point`)."""
    return prepare(scene).sinr_point(float(x), float(y), float(z))


# --------------------------------------------------------------------------- the ceiling argument
def los_ceiling_db(radio: RadioParams | None = None, height_difference: float = 80.0) -> tuple[float, float]:
    """The best SINR one BS can give in line of sight, and the horizontal distance where it does.

    Without interference and in LoS, Eq. 1 is ρ η κ(φ) c d^(−β_L) / τ² with d the 3-D distance and
    φ = arctan(Δγ / x). Interference and NLoS only lower it, so no flight can beat this value. It is
    maximised over x ∈ [0, 5 000] m (a dense grid, refined by ``scipy.optimize.minimize_scalar``).

    Args:
        radio: the parameters (default Table 4.2 with the reproduction's θ convention).
        height_difference: UAV height − BS height, m (Table 4.2: 100 − 20 = 80 m).

    Returns:
        ``(ceiling_db, x_m)``.
    """
    from scipy.optimize import minimize_scalar

    rp = radio or RadioParams()
    dh = float(height_difference)
    if not dh > 0:
        raise ValueError(f"height_difference must be > 0 m, got {height_difference!r}")

    def snr_db(x):
        x = np.asarray(x, dtype=float)
        phi = np.arctan2(dh, x)
        lin = (rp.tx_power_w * rp.uav_gain * ula_gain(phi, rp.bs_elements) * rp.near_field_linear
               * (x * x + dh * dh) ** (-rp.los_exponent / 2) / rp.noise_w)
        return 10 * np.log10(np.maximum(lin, 1e-300))

    grid = np.linspace(0.0, 5000.0, 500_001)
    i = int(np.argmax(snr_db(grid)))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    opt = minimize_scalar(lambda v: -float(snr_db(v)), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    x_best = float(opt.x) if -opt.fun >= snr_db(grid[i]) else float(grid[i])
    return float(snr_db(x_best)), x_best


def gain_convention_evidence(thesis_best_db: Sequence[float], margin_db: float = 10.0,
                             height_difference: float = 80.0) -> "list[dict]":
    """Which reading of Table 4.2 the thesis's best SINR values allow, one row per reading.

    Rule: a reading is *consistent* when its line-of-sight ceiling (:func:`los_ceiling_db`) is at or
    above every best SINR the thesis reports (no flight can beat it) and no more than ``margin_db``
    above the largest (each of the thesis's flights crosses the city with three BSs in it; our own
    flights, under either reading, come within a few dB of the ceiling, so a gap of tens of dB would
    need every point of a 500 m flight to be shadowed or interfered). Readings: θ in degrees or in
    radians inside η, and ρ = 40 W or 40 dBm (10 W).

    Returns:
        a list of dicts ``{"reading", "eta", "ceiling_db", "gap_db", "consistent", "why"}``.
    """
    best = [float(v) for v in thesis_best_db]
    if not best:
        raise ValueError("thesis_best_db must hold at least one value")
    top = max(best)
    rows = []
    for label, unit, power in (("θ in degrees, ρ = 40 W (reproduction default)", "deg", 40.0),
                               ("θ in radians, ρ = 40 W", "rad", 40.0),
                               ("θ in degrees, ρ = 40 dBm = 10 W", "deg", 10.0),
                               ("θ in radians, ρ = 40 dBm = 10 W", "rad", 10.0)):
        rp = RadioParams(gain_theta_unit=unit, tx_power_w=power)
        ceiling, _ = los_ceiling_db(rp, height_difference)
        gap = ceiling - top
        if gap < 0:
            ok, why = False, f"the thesis's best {top:g} dB exceeds the ceiling by {-gap:.1f} dB: impossible"
        elif gap > margin_db:
            ok, why = False, f"the ceiling is {gap:.1f} dB above the thesis's best {top:g} dB (> {margin_db:g} dB)"
        else:
            ok, why = True, f"the ceiling is {gap:.1f} dB above the thesis's best {top:g} dB"
        rows.append({"reading": label, "eta": rp.uav_gain, "ceiling_db": ceiling, "gap_db": gap,
                     "consistent": ok, "why": why})
    return rows


def sinr_db(points: np.ndarray, scene: Scene, return_serving: bool = False):
    """SINR in dB at UAV positions (Eqs. 1–5), vectorised.

    Args:
        points: (N, 3) x, y, z in metres.
        scene: a :class:`Scene`.
        return_serving: also return the (N,) index of the serving BS (association to the best BS).

    Returns:
        (N,) SINR in dB, or ``(sinr_db, serving)``.
    """
    res = radio_map(points, scene)
    return (res.sinr_db, res.serving) if return_serving else res.sinr_db


def heatmap(scene: Scene, resolution: float = 2.0, height: float | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SINR (dB) on a grid over the whole area at the UAV altitude.

    Args:
        resolution: grid step, m (2 m gives 250 × 250 = 62 500 points on 500 m × 500 m).
        height: altitude, m (default: the scene's UAV height).

    Returns:
        ``(xs, ys, sinr)`` with xs (nx,), ys (ny,) the cell centres and sinr (ny, nx) in dB.
    """
    if resolution <= 0:
        raise ValueError(f"resolution must be positive metres, got {resolution!r}")
    w, h = scene.size
    xs = np.arange(resolution / 2, w, resolution)
    ys = np.arange(resolution / 2, h, resolution)
    gx, gy = np.meshgrid(xs, ys)
    z = scene.uav_height if height is None else height
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
    return xs, ys, sinr_db(pts, scene).reshape(gy.shape)
