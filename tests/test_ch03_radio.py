"""The radio model of chapter 03 (thesis Eqs. 1–5) against a plain scalar evaluation and physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.envs.connectivity_city import default_scene
from navlab.envs.radio import (BaseStation, Building, RadioParams, Scene, gain_convention_evidence, heatmap,
                               los_ceiling_db, prepare, radio_map, segment_hits_boxes, sinr_db, sinr_point)


# ---------------------------------------------------------------- a plain, loop-based reference
def _seg_hits_box_scalar(p, q, box, n=2000):
    """Sample the segment densely (independent of the slab test)."""
    x0, x1, y0, y1, h = box
    t = np.arange(1, n) / n
    x, y, z = (p[k] + t * (q[k] - p[k]) for k in range(3))
    return bool(np.any((x0 < x) & (x < x1) & (y0 < y) & (y < y1) & (0 < z) & (z < h)))


def _scalar_sinr_db(point, scene: Scene) -> tuple[float, int]:
    r = scene.radio
    th = math.radians(r.beamwidth_deg)  # the annulus (Eqs. 3-4) is geometry: radians
    eta = 16 * math.pi / (th if r.gain_theta_unit == "rad" else r.beamwidth_deg) ** 2
    c = 10 ** (r.near_field_db / 10)
    powers, phis, dhs, xs, azs = [], [], [], [], []
    for b in scene.base_stations:
        x = math.hypot(point[0] - b.x, point[1] - b.y)
        dh = point[2] - b.height
        phi = math.atan2(abs(dh), x)
        u = math.sin(phi)
        kappa = r.bs_elements if abs(u) < 1e-9 else (
            math.sin(r.bs_elements * math.pi / 2 * u) ** 2 / math.sin(math.pi / 2 * u) ** 2 / r.bs_elements)
        blocked = any(_seg_hits_box_scalar(point, (b.x, b.y, b.height), (*bd.bounds, bd.height))
                      for bd in scene.buildings)
        beta = r.nlos_exponent if blocked else r.los_exponent
        powers.append(r.tx_power_w * eta * kappa * c * (x**2 + dh**2) ** (-beta / 2))
        phis.append(phi), dhs.append(dh), xs.append(x)
        azs.append(math.atan2(b.y - point[1], b.x - point[0]))
    best, best_j = -1.0, -1
    for j in range(len(powers)):
        phi, dh = phis[j], abs(dhs[j])
        if th / 2 < phi < math.pi / 2 - th / 2:
            R = dh / math.tan(phi - th / 2)
        elif phi > math.pi / 2 - th / 2:
            R = dh / math.tan(math.pi / 2 - th)
        else:
            R = math.inf
        rr = dh / math.tan(phi + th / 2) if phi < math.pi / 2 - th / 2 else 0.0
        interf = 0.0
        for k in range(len(powers)):
            if k == j:
                continue
            daz = (azs[k] - azs[j] + math.pi) % (2 * math.pi) - math.pi
            if rr <= xs[k] <= R and (not r.interference_sector or abs(daz) <= th / 2):
                interf += powers[k]
        s = powers[j] / (interf + r.noise_w)
        if s > best:
            best, best_j = s, j
    return 10 * math.log10(best), best_j


def _scene_many_bs() -> Scene:
    # BSs bunched so that interferers fall into the annulus for many points
    return Scene(buildings=default_scene().buildings,
                 base_stations=(BaseStation(60, 330), BaseStation(420, 110), BaseStation(330, 440),
                                BaseStation(480, 480), BaseStation(250, 20), BaseStation(10, 10),
                                BaseStation(40, 40), BaseStation(70, 70), BaseStation(470, 250)))


@pytest.mark.parametrize("sector, unit", [(True, "deg"), (False, "deg"), (True, "rad")])
def test_vectorised_matches_scalar(sector, unit):
    base = _scene_many_bs()
    scene = Scene(base.buildings, base.base_stations,
                  radio=RadioParams(interference_sector=sector, gain_theta_unit=unit))
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 500, 80), rng.uniform(0, 500, 80), np.full(80, 100.0)])
    got, serving = sinr_db(pts, scene, return_serving=True)
    n_interfered = 0
    for i, p in enumerate(pts):
        ref, j = _scalar_sinr_db(p, scene)
        assert got[i] == pytest.approx(ref, abs=1e-6), f"point {p}"
        assert serving[i] == j
        n_interfered += radio_map(p, scene).snr_db[0] - got[i] > 1e-6
    assert n_interfered >= 2, "the test points should exercise the interference path"


def test_los_sinr_falls_with_distance_from_lone_bs():
    scene = Scene(buildings=(), base_stations=(BaseStation(250, 250),))
    # beyond the last ULA null (sin φ = 1/8, x ≈ 630 m) the pattern is monotone; check the first lobe
    # region pattern-free by keeping φ fixed: move along the ray from the BS at 100 m altitude ...
    xs = np.linspace(5, 245, 49)  # from 5 m: straight above the BS (sin φ = 1) is an exact null of Eq. 2
    pts = np.column_stack([250 + xs, np.full_like(xs, 250), np.full_like(xs, 100)])
    res = radio_map(pts, scene)
    assert res.los.all()
    # ... and compare with the distance law alone: SINR + 10 log10 κ must fall strictly
    r = RadioParams()
    phi = np.arctan2(80, xs)
    u = np.sin(phi)
    kappa = np.where(u < 1e-12, 8.0, np.sin(4 * np.pi * u) ** 2 / np.maximum(np.sin(np.pi / 2 * u) ** 2, 1e-300) / 8)
    path_part = res.sinr_db - 10 * np.log10(np.maximum(kappa, 1e-300))
    assert np.all(np.diff(path_part) < 0)
    # and at a fixed elevation angle (so κ fixed), the SINR falls with distance for the real function
    far = np.array([[250 + 80 * k, 250, 20 + 80 * k] for k in (1, 2, 3)], dtype=float)  # φ = 45° each
    s = sinr_db(far, scene)
    assert s[0] > s[1] > s[2]
    assert s[0] - s[1] == pytest.approx(10 * r.los_exponent * math.log10(2), abs=1e-9)


def test_building_lowers_sinr_by_nlos_exponent():
    p = np.array([[250.0, 400.0, 100.0]])
    clear = Scene(buildings=(), base_stations=(BaseStation(250, 250),))
    wall = Scene(buildings=(Building(250, 330, 40, 20, 110),), base_stations=(BaseStation(250, 250),))
    d = math.hypot(150, 80)
    r = RadioParams()
    drop = float(sinr_db(p, clear)[0] - sinr_db(p, wall)[0])
    assert drop == pytest.approx(10 * (r.nlos_exponent - r.los_exponent) * math.log10(d), abs=1e-9)
    assert not radio_map(p, wall).los[0, 0]
    # a low building next to the segment does not block
    low = Scene(buildings=(Building(300, 330, 20, 20, 110),), base_stations=(BaseStation(250, 250),))
    assert radio_map(p, low).los[0, 0]


def test_no_interferer_in_annulus_gives_snr():
    # serving BS straight ahead (north); the other BS behind the UAV (south): outside the sector
    scene = Scene(buildings=(), base_stations=(BaseStation(250, 400), BaseStation(250, 50)))
    p = np.array([[250.0, 300.0, 100.0]])
    res = radio_map(p, scene)
    assert res.serving[0] == 0
    assert res.sinr_db[0] == pytest.approx(res.snr_db[0], abs=1e-12)
    alone = Scene(buildings=(), base_stations=(BaseStation(250, 400),))
    assert res.sinr_db[0] == pytest.approx(sinr_db(p, alone)[0], abs=1e-12)
    # an interferer put inside the annulus (same bearing, farther) does lower the SINR
    inside = Scene(buildings=(), base_stations=(BaseStation(250, 400), BaseStation(250, 440)))
    rr = radio_map(p, inside)
    assert rr.sinr_db[0] < rr.snr_db[0] - 1.0


def test_segment_box_slab_test():
    box = np.array([[0.0, 10.0, 0.0, 10.0, 50.0]])
    assert segment_hits_boxes(np.array([-5, 5, 20.0]), np.array([15, 5, 20.0]), box)[0]
    assert not segment_hits_boxes(np.array([-5, 5, 60.0]), np.array([15, 5, 60.0]), box)[0]
    assert not segment_hits_boxes(np.array([-5, -5, 20.0]), np.array([-1, 15, 20.0]), box)[0]
    # parallel to an axis and entirely outside
    assert not segment_hits_boxes(np.array([20, 0, 20.0]), np.array([20, 10, 20.0]), box)[0]


def test_heatmap_shape_and_finite():
    xs, ys, s = heatmap(default_scene(), 2.0)
    assert s.shape == (250, 250) and xs.shape == (250,)
    assert np.isfinite(s).all()


def test_bad_input_errors():
    scene = default_scene()
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        sinr_db(np.zeros((4, 2)), scene)
    with pytest.raises(ValueError, match="NaN"):
        sinr_db(np.array([[np.nan, 0, 100]]), scene)
    with pytest.raises(ValueError, match="overlaps building 0"):
        Scene(buildings=(Building(100, 100, 50, 50, 90),), base_stations=(BaseStation(110, 90),))
    with pytest.raises(ValueError, match="outside"):
        Scene(buildings=(), base_stations=(BaseStation(600, 90),))
    with pytest.raises(ValueError, match="beamwidth"):
        RadioParams(beamwidth_deg=0)


# ---------------------------------------------------------------- the batched and the per-point paths
@pytest.mark.parametrize("which", ["default", "many_bs", "no_sector_rad"])
def test_batched_path_equals_the_per_point_path(which):
    base = default_scene() if which == "default" else _scene_many_bs()
    radio = RadioParams(interference_sector=False, gain_theta_unit="rad") if which == "no_sector_rad" else RadioParams()
    scene = Scene(base.buildings, base.base_stations, radio=radio)
    rng = np.random.default_rng(11)
    n = 3000
    pts = np.column_stack([rng.uniform(-50, 550, n), rng.uniform(-50, 550, n), rng.uniform(25, 160, n)])
    # include points at the UAV altitude on a lattice (the env's case) and right above a BS
    pts[:200, 2] = 100.0
    pts[0] = (60.0, 330.0, 100.0)
    batched, serving = sinr_db(pts, scene, return_serving=True)
    prep = prepare(scene)
    per_point = [prep.sinr_point(*p) for p in pts.tolist()]
    assert np.max(np.abs(batched - np.array([v for v, _ in per_point]))) <= 1e-9
    assert (serving == np.array([j for _, j in per_point])).all()
    assert sinr_point(*pts[5], scene)[0] == pytest.approx(batched[5], abs=1e-9)
    # chunking does not change anything
    assert np.array_equal(radio_map(pts, scene, chunk=257).sinr_db, batched)


def test_the_default_gain_convention_is_theta_in_degrees():
    r = RadioParams()
    assert r.gain_theta_unit == "deg"
    assert r.uav_gain == pytest.approx(16 * math.pi / 45**2)
    assert RadioParams(gain_theta_unit="rad").uav_gain == pytest.approx(16 * math.pi / (math.pi / 4) ** 2)


def _ceiling_by_elevation_scan(radio: RadioParams, dh: float = 80.0, n: int = 400_000) -> float:
    """Independent of los_ceiling_db: scan the elevation angle, with d = Δγ / sin φ, in plain math."""
    eta = 16 * math.pi / (math.radians(radio.beamwidth_deg) if radio.gain_theta_unit == "rad" else radio.beamwidth_deg) ** 2
    c = 10 ** (radio.near_field_db / 10)
    best = -math.inf
    for i in range(1, n):
        phi = 0.5 * math.pi * i / n
        u = math.sin(phi)
        kappa = math.sin(radio.bs_elements * math.pi / 2 * u) ** 2 / math.sin(math.pi / 2 * u) ** 2 / radio.bs_elements
        snr = radio.tx_power_w * eta * kappa * c * (dh / u) ** (-radio.los_exponent) / radio.noise_w
        best = max(best, snr)
    return 10 * math.log10(best)


def test_los_ceiling_against_an_independent_scan_and_the_issue_numbers():
    deg, x_deg = los_ceiling_db(RadioParams(gain_theta_unit="deg"))
    rad, x_rad = los_ceiling_db(RadioParams(gain_theta_unit="rad"))
    assert deg == pytest.approx(_ceiling_by_elevation_scan(RadioParams(gain_theta_unit="deg")), abs=1e-3)
    assert rad == pytest.approx(_ceiling_by_elevation_scan(RadioParams(gain_theta_unit="rad")), abs=1e-3)
    assert deg == pytest.approx(32.5, abs=0.05) and rad == pytest.approx(67.7, abs=0.05)
    assert rad - deg == pytest.approx(20 * math.log10(180 / math.pi), abs=1e-9)  # (45 / (π/4))² in dB
    assert x_deg == pytest.approx(x_rad) and 30 < x_deg < 60  # the main lobe near the BS
    # the radio model itself never beats the ceiling, and comes within 0.1 dB of it in LoS
    lone = Scene(buildings=(), base_stations=(BaseStation(250, 250),))
    xs = np.linspace(0.5, 245, 5000)
    got = sinr_db(np.column_stack([250 + xs, np.full_like(xs, 250.0), np.full_like(xs, 100.0)]), lone)
    assert got.max() <= deg + 1e-9 and got.max() > deg - 0.1


def test_the_thesis_values_reject_the_radians_and_the_40_dbm_readings():
    from navlab.papers import table

    best = [float(v) for name in ("table5_4", "table5_5", "table5_6")
            for v in table("connectivity_thesis", name)["best_sinr_db"]]
    assert max(best) == 28.65
    rows = {r["reading"]: r for r in gain_convention_evidence(best)}
    assert [r["consistent"] for r in rows.values()] == [True, False, False, False]
    deg = rows["θ in degrees, ρ = 40 W (reproduction default)"]
    assert 0 < deg["gap_db"] < 5  # 32.5 dB: just above 28.65 dB
    assert rows["θ in radians, ρ = 40 W"]["gap_db"] > 35  # 67.7 dB: 39 dB above anything reported
    assert rows["θ in degrees, ρ = 40 dBm = 10 W"]["gap_db"] < 0  # 26.5 dB: below 28.65 dB, impossible
    with pytest.raises(ValueError, match="at least one"):
        gain_convention_evidence([])
