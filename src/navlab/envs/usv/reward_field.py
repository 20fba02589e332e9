"""The reward of chapter 04's study (Eqs. 9-12) over a scenario's map and along scripted paths.

The maths behind notebook 04's reward panel (``navlab.widgets.ch04``): it needs only the simulator's
reward terms (:func:`navlab.envs.usv.reward_terms`) and scenario layouts, so it lives beside them.

* :func:`reward_field` — the per-step reward R_TC + R_OA at every point of a scenario variation;
* :func:`scripted_returns` — the per-episode return of the straight path and a few detours.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from navlab.envs.usv.reward import RewardConfig, reward_terms
from navlab.envs.usv.scenarios import sample_layout, scenario_config


def reward_field(gamma_oa: float, gamma_tc: float, delta: float = 5.0, beta: float = 25.0,
                 scenario: str = "CA1", course_deg: float | None = None, layout_seed: int = 3,
                 resolution: int = 81) -> dict:
    """The reward R_TC + R_OA (Eqs. 10, 11) over the map of one scenario variation.

    Args:
        gamma_oa, gamma_tc, delta, beta: the weights (validated by :class:`~navlab.envs.usv.RewardConfig`).
        scenario: "CA1" | "CA2" | "CA3" (dynamic obstacles are frozen at their start positions).
        course_deg: the WAM-V's course over ground in degrees (world frame); ``None`` means the
            start->target direction.
        layout_seed: which scenario variation (buoy placement) to draw.
        resolution: grid points per axis.

    Returns:
        dict with ``x, y`` (1-D, m), ``reward, target_course, obstacle_avoidance`` (2-D, per step),
        ``obstacles`` (k, 2), ``target``, ``start``, ``title``.
    """
    cfg = RewardConfig(gamma_oa=gamma_oa, gamma_tc=gamma_tc, delta=delta, beta=beta)
    if resolution < 5:
        raise ValueError(f"resolution must be >= 5 grid points, got {resolution}")
    sc = scenario_config(scenario)
    lay = sample_layout(sc, np.random.default_rng(layout_seed))
    obstacles = np.vstack([lay.buoys, lay.vessel_pos]).reshape(-1, 2)
    half = min(sc.workspace_radius, 110.0)
    x = np.linspace(-half, half, resolution)
    y = np.linspace(-half, half, resolution)
    X, Y = np.meshgrid(x, y)
    course = np.arctan2(*(lay.target - lay.start)[::-1]) if course_deg is None else np.deg2rad(course_deg)
    bearing = np.arctan2(lay.target[1] - Y, lay.target[0] - X)
    chi = course - bearing
    d = np.hypot(X[..., None] - obstacles[:, 0], Y[..., None] - obstacles[:, 1])
    terms = reward_terms(chi, d, cfg)
    total = terms.target_course + terms.obstacle_avoidance
    outside = np.hypot(X, Y) > sc.workspace_radius
    total = np.where(outside, np.nan, total)
    return {"x": x, "y": y, "reward": total, "target_course": terms.target_course,
            "obstacle_avoidance": terms.obstacle_avoidance, "obstacles": obstacles, "target": lay.target,
            "start": lay.start,
            "title": f"{scenario}: γ_OA={gamma_oa:g}, γ_TC={gamma_tc:g}, δ={delta:g}, β={beta:g}"}


# --------------------------------------------------------------------------- returns of scripted paths
#: Lateral offsets (m) of the scripted paths of :func:`scripted_returns` at the midpoint (0: straight).
SCRIPTED_OFFSETS = (0.0, 15.0, 30.0, 50.0)


def scripted_returns(gamma_oa: float, gamma_tc: float, delta: float = 5.0, beta: float = 25.0,
                     scenario: str = "CA1", layout_seed: int = 3, speed: float = 1.5,
                     collision_distance: float = 3.0) -> pd.DataFrame:
    """The per-episode return (Eqs. 9–12) of a few scripted paths from start to target under the
    given weights, on the layout :func:`reward_field` draws (obstacles frozen at their start).

    Paths: the straight line and detours through a point offset sideways from the midpoint by
    :data:`SCRIPTED_OFFSETS` m (to the side with more room), flown at ``speed`` m/s, one reward per
    1 s step. A path that passes within ``collision_distance`` m of an obstacle ends there with the
    collision penalty −γ_TF; otherwise it ends at the target with +γ_TE. Columns: ``path, steps,
    min_distance_m, sum_R_TC, sum_R_OA, terminal, return, outcome``. A scripted path is not a policy:
    the read-out shows which routes the weights pay for, not what PPO would learn."""
    cfg = RewardConfig(gamma_oa=gamma_oa, gamma_tc=gamma_tc, delta=delta, beta=beta)
    if speed <= 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    sc = scenario_config(scenario)
    lay = sample_layout(sc, np.random.default_rng(layout_seed))
    obstacles = np.vstack([lay.buoys, lay.vessel_pos]).reshape(-1, 2)
    start, target = np.asarray(lay.start, float), np.asarray(lay.target, float)
    axis = (target - start) / np.linalg.norm(target - start)
    normal = np.array([-axis[1], axis[0]])
    mid = (start + target) / 2
    side = 1.0
    if len(obstacles):  # detour on the side with fewer obstacles near the middle
        side = -1.0 if np.sum((obstacles - mid) @ normal > 0) > np.sum((obstacles - mid) @ normal < 0) else 1.0
    rows = []
    for off in SCRIPTED_OFFSETS:
        wps = np.array([start, mid + side * off * normal, target]) if off else np.array([start, target])
        seg = np.diff(wps, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        s = np.arange(speed, cum[-1] + speed, speed).clip(max=cum[-1])
        pts = np.column_stack([np.interp(s, cum, wps[:, 0]), np.interp(s, cum, wps[:, 1])])
        prev = np.vstack([start, pts[:-1]])
        vel = pts - prev
        course = np.arctan2(vel[:, 1], vel[:, 0])
        bearing = np.arctan2(target[1] - prev[:, 1], target[0] - prev[:, 0])
        d = (np.hypot(pts[:, None, 0] - obstacles[:, 0], pts[:, None, 1] - obstacles[:, 1])
             if len(obstacles) else np.full((len(pts), 1), np.inf))
        dmin = d.min(axis=1)
        hit = np.flatnonzero(dmin < collision_distance)
        n = int(hit[0]) + 1 if len(hit) else len(pts)
        outcome = "collision" if len(hit) else "target_reached"
        terms = reward_terms(course[:n] - bearing[:n], d[:n], cfg, speed=np.hypot(vel[:n, 0], vel[:n, 1]))  # 1 s steps
        terminal = reward_terms(0.0, [np.inf], cfg, outcome=outcome).terminal
        r_tc, r_oa = float(np.sum(terms.target_course)), float(np.sum(terms.obstacle_avoidance))
        rows.append({"path": "straight" if not off else f"detour {off:g} m", "steps": n,
                     "min_distance_m": float(dmin[:n].min()), "sum_R_TC": r_tc, "sum_R_OA": r_oa,
                     "terminal": float(terminal), "return": r_tc + r_oa + float(terminal), "outcome": outcome})
    return pd.DataFrame(rows)
