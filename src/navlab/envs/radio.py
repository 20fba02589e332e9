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

Everything is vectorised over points: :func:`sinr_db` evaluates N UAV positions at once (the
62 500-point heat map of the 500 m × 500 m area at 2 m takes about 0.2 s on one core).

Choices the thesis leaves open, and what this module does (each is repeated where the code makes it):

* **Units.** Table 4.2 gives θ = 45° in degrees; every formula here works in radians, so
  η = 16π/θ² uses θ = π/4 rad (η ≈ 81.5, 19.1 dBi). Powers are linear watts inside, dB only at the end.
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
        beamwidth_deg: UAV antenna beamwidth θ, degrees (45°); converted to radians for η and Eqs. 3–4.
        los_exponent: β_L (2.1). nlos_exponent: β_N (4).
        near_field_db: near-field pathloss c, dB (−38.4 dB).
        noise_w: noise power τ², W (8·10⁻¹³ W).
        bs_elements: A_t, elements of each sector's ULA (8).
        sector_azimuth_deg: boresights of the three ideal sectors (open choice, see module doc).
        interference_sector: restrict the interference annulus to ±θ/2 in azimuth (open choice).
        gain_theta_unit: the unit of θ inside η = 16π/θ²: ``"rad"`` (physically meaningful, the
            default) or ``"deg"`` (θ = 45 put in as a number: η ≈ 0.025, 35.1 dB lower; offered to
            show how far the thesis's SINR levels could come from this unit choice).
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
    gain_theta_unit: str = "rad"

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
        """η(θ) = 16π/θ² (linear), θ in radians (or in degrees if ``gain_theta_unit == "deg"``)."""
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


def radio_map(points: np.ndarray, scene: Scene) -> RadioResult:
    """Evaluate Eqs. 1–5 at ``points``.

    Args:
        points: (N, 3) UAV positions x, y, z in m (a single (3,) point is accepted).
        scene: the buildings, BSs and radio parameters.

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
    rp = scene.radio
    theta = rp.theta_rad
    bs = scene.bs_array()  # (J, 3)
    diff = pts[:, None, :] - bs[None, :, :]  # (N, J, 3), from BS to UAV
    x = np.hypot(diff[..., 0], diff[..., 1])  # horizontal distance (the thesis's "vertical distance")
    dh = diff[..., 2]  # height difference Δγ (UAV above BS)
    phi = np.arctan2(np.abs(dh), x)  # elevation angle seen from the BS, rad
    azimuth = np.arctan2(-diff[..., 1], -diff[..., 0])  # direction UAV -> BS, rad

    blocked = segment_hits_boxes(pts[:, None, :], bs[None, :, :], scene.boxes()).any(axis=-1)
    beta = np.where(blocked, rp.nlos_exponent, rp.los_exponent)
    dist2 = x**2 + dh**2
    # Eq. 1 numerator for every BS, as if the UAV antenna were aimed at it (gain η)
    power = (rp.tx_power_w * rp.uav_gain * ula_gain(phi, rp.bs_elements)
             * rp.near_field_linear * dist2 ** (-beta / 2))  # (N, J), W

    # Eqs. 3-4: the annulus illuminated when aimed at serving BS j (axis 1), tested on BS k (axis 2)
    R, r = annulus_radii(phi, dh, theta)  # (N, J)
    in_ring = (x[:, None, :] >= r[:, :, None]) & (x[:, None, :] <= R[:, :, None])
    if rp.interference_sector:
        daz = np.angle(np.exp(1j * (azimuth[:, None, :] - azimuth[:, :, None])))
        in_ring &= np.abs(daz) <= theta / 2
    n_bs = bs.shape[0]
    in_ring &= ~np.eye(n_bs, dtype=bool)[None]  # the serving BS is not its own interferer
    interference = (in_ring * power[:, None, :]).sum(axis=-1)  # (N, J)

    sinr = power / (interference + rp.noise_w)  # Eq. 1, for each candidate serving BS
    serving = np.argmax(sinr, axis=1)  # association to the best BS
    rows = np.arange(len(pts))
    best = sinr[rows, serving]
    floor = 10 ** (SINR_FLOOR_DB / 10)
    sinr_db_ = 10 * np.log10(np.maximum(best, floor))  # Eq. 5
    snr_db = 10 * np.log10(np.maximum(power[rows, serving] / rp.noise_w, floor))
    # which of the three ideal sectors serves: the one whose boresight is closest to BS -> UAV
    az_bs_to_uav = np.arctan2(diff[rows, serving, 1], diff[rows, serving, 0])
    bores = np.radians(np.asarray(rp.sector_azimuth_deg))
    off = np.abs(np.angle(np.exp(1j * (az_bs_to_uav[:, None] - bores[None, :]))))
    sector = np.argmin(off, axis=1)
    return RadioResult(sinr_db_, serving, sector, snr_db, ~blocked)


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
