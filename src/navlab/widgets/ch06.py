"""Widget panels of chapter 06 (SaferSAC). The callbacks are plain functions (tests call them directly);
the ``*_panel`` functions only wire them to ipywidgets. Exercise checks are in :mod:`navlab.exercises.ch06`.

* :func:`aasp_scene` / :func:`on_obstacle_move`: a drone in a small forest with one obstacle the slider moves
  closer; the LiDAR fan, the zone statistics and the AASP box (Eqs. 6-9) recomputed live.
* :func:`reward_breakdown` / :func:`on_alpha_change`: the five terms of Eq. 2 and R_c for weights α1..α5.
* :func:`perception_errors`: 3D-box error of raw min/max vs IQR+MAD against the noise-free boxes.
* :func:`kalman_speeds`: Kalman speed estimates against the simulator's obstacle speeds.
* :func:`fper_snapshot`: buffer fill and the make-up of one batch after a short SaferSAC run.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd

from navlab.agents.safersac.aasp import solve_aasp, zone_statistics
from navlab.agents.safersac.perception import CameraIntrinsics, ObstacleTracker, detect_semantic
from navlab.envs.aero.ch06 import Ch06Params, lidar_paper_angles, reward_terms
from navlab.envs.aero.sensors import DepthCamera, DepthNoise, Lidar
from navlab.envs.aero.world import World, ForestSpec, forest


def aasp_scene(distance: float = 12.0, lateral_deg: float = -30.0, theta_obs: float = 8.0, dt: float = 0.5,
               forest_seed: int = 4) -> dict:
    """One LiDAR scan at the origin (heading +x) with an obstacle at ``distance`` m, ``lateral_deg`` off the
    heading (paper's sign: negative = left), among a sparse forest; the AASP solution for it.

    Returns dict with ``cylinders``, ``position``, ``yaw``, ``ranges`` (128 rays), ``ray_angles`` (rad, CCW),
    ``sectors`` (32, paper order), ``d_min``, ``rho_left``, ``rho_right``, ``solution`` (:class:`AASPSolution`),
    ``bounds``, ``base``.
    """
    if distance <= 0.5:
        raise ValueError(f"distance must be > 0.5 m (the obstacle's radius), got {distance}")
    if not -90 <= lateral_deg <= 90:
        raise ValueError(f"lateral_deg must lie in [-90, 90] (the LiDAR's 180° fan), got {lateral_deg}")
    trees = forest(forest_seed, ForestSpec(size=60, spacing=14, radius_range=(0.5, 1.0), walls=False,
                                           clear_radius=16)).cylinders
    a = -math.radians(lateral_deg)  # paper's sign -> counter-clockwise world angle
    ob = np.array([[(distance + 0.5) * math.cos(a), (distance + 0.5) * math.sin(a), 0.5, 20.0]])
    world = World(np.vstack([trees, ob]), bounds=(-40, 40, -40, 40))
    lidar = Lidar(128, 180.0, 20.0, 32)
    pos = (0.0, 0.0, 5.0)
    ranges, _ = lidar.scan(world, pos, 0.0)
    sectors = lidar.sectors(ranges)[::-1]
    d_min, rl, rr = zone_statistics(sectors, lidar_paper_angles(), threshold=theta_obs)
    sol = solve_aasp(d_min, rl, rr, theta_obs=theta_obs, dt=dt)
    return {"cylinders": world.cylinders, "position": pos, "yaw": 0.0, "ranges": ranges, "ray_angles": lidar.angles,
            "sectors": sectors, "d_min": d_min, "rho_left": rl, "rho_right": rr, "solution": sol,
            "bounds": sol.as_tuple(), "base": (5.0, -math.pi / 6, math.pi / 6), "theta_obs": theta_obs}


def on_obstacle_move(distance: float, lateral_deg: float = -30.0, theta_obs: float = 8.0) -> tuple[Any, str]:
    """Slider callback: the figure and one line describing the AASP decision."""
    from navlab.plotting import ch06 as plots

    s = aasp_scene(distance, lateral_deg, theta_obs)
    sol = s["solution"]
    fig = plots.aasp_scene(s["cylinders"], s["position"], s["yaw"], s["ranges"], s["ray_angles"], s["bounds"],
                           s["base"], theta_obs)
    state = ("inactive (d_min ≥ θ_obs): base box" if not sol.active else
             ("INFEASIBLE (least-violating box)" if not sol.feasible else "active"))
    text = (f"d_min = {s['d_min']:.2f} m, ρ_left = {s['rho_left']:.2f}, ρ_right = {s['rho_right']:.2f} → {state}; "
            f"v_max = {sol.v_max:.2f} m/s, ω ∈ [{sol.omega_min:.3f}, {sol.omega_max:.3f}] rad/s, J = {sol.objective:.3f}")
    return fig, text


def aasp_panel() -> Any:  # pragma: no cover - ipywidgets wiring
    import ipywidgets as W
    from IPython.display import display

    out = W.Output()
    d = W.FloatSlider(value=12.0, min=1.0, max=20.0, step=0.25, description="distance (m)")
    lat = W.FloatSlider(value=-30.0, min=-90, max=90, step=5, description="angle (°)")
    th = W.FloatSlider(value=8.0, min=5, max=10, step=1, description="θ_obs (m)")
    label = W.Label()

    def update(*_):
        with out:  # inside the Output, so an error shows in the notebook
            fig, text = on_obstacle_move(d.value, lat.value, th.value)
            label.value = text
            out.clear_output(wait=True)
            display(fig)
    for w in (d, lat, th):
        w.observe(update, names="value")
    update()
    return W.VBox([W.HBox([d, lat, th]), label, out]).add_class("navlab-panel")  # found by tests/browser


def reward_breakdown(alphas: Sequence[float] = Ch06Params().alphas, *, d_obs: float = 4.0, progress_m: float = 2.0,
                     d_total: float = 140.0, dist_line: float = 3.0, z: float = 5.0, v_z: float = 0.5,
                     omega: float = 0.2, psi_deg: float = 20.0) -> pd.DataFrame:
    """The five Eq. 2 terms for one step, weighted by ``alphas``; the last row is R_c."""
    if len(alphas) != 5 or any(a < 0 for a in alphas):
        raise ValueError(f"alphas must be 5 non-negative weights α1..α5, got {alphas}")
    p = Ch06Params()
    t = reward_terms(d_prev=d_total, d_now=d_total - progress_m, d_total=d_total, d_obs=d_obs, dist_line=dist_line,
                     z=z, z_goal=p.z_start, z_max=p.z_max, v_z=v_z, vz_max=p.vz_max, omega=omega,
                     omega_max=p.omega_base, psi_deg=psi_deg, d_crash=p.safety_radius)
    signs = {"R_goal": 1, "R_col": -1, "R_pose": -1, "R_vel": -1, "R_yaw": -1}
    rows = [{"term": k, "value": v, "alpha": a, "contribution": signs[k] * a * v}
            for (k, v), a in zip(t.items(), alphas)]
    rows.append({"term": "R_c", "value": np.nan, "alpha": np.nan, "contribution": sum(r["contribution"] for r in rows)})
    return pd.DataFrame(rows)


def on_alpha_change(a1: float, a2: float, a3: float, a4: float, a5: float, **step: float) -> pd.DataFrame:
    return reward_breakdown((a1, a2, a3, a4, a5), **step)


def perception_errors(n_frames: int = 6, seed: int = 0) -> pd.DataFrame:
    """Mean |error| of each box face (m), raw min/max vs IQR+MAD, against the noise-free raw box.

    Frames of a sparse forest from random poses; the noisy camera uses the kit's :class:`DepthNoise`.
    Returns rows ``method, face, error`` (one per detection and face).
    """
    rng = np.random.default_rng(seed)
    world = forest(1, ForestSpec(size=80, spacing=8, radius_range=(0.5, 2.0), walls=False))
    clean, noisy = DepthCamera(64, 36, 90, 30.0), DepthCamera(64, 36, 90, 30.0, noise=DepthNoise())
    K = CameraIntrinsics.from_fov(64, 36, 90, 30.0)
    faces = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]
    rows = []
    for k in range(n_frames):
        pos, yaw = (rng.uniform(-20, 20), rng.uniform(-20, 20), 5.0), rng.uniform(-math.pi, math.pi)
        gt = {d.label: d.box for d in detect_semantic(*clean.render(world, pos, yaw), K, robust=False)}
        fr = noisy.render_frame(world, pos, yaw, rng=np.random.default_rng(seed * 1000 + k))
        for robust, name in ((False, "raw min/max"), (True, "IQR+MAD")):
            for det in detect_semantic(fr.planar, fr.perspective, fr.instance, K, robust=robust):
                if det.label in gt:
                    for f, e in zip(faces, np.abs(det.box - gt[det.label])):
                        rows.append({"method": name, "face": f, "error": float(e)})
    return pd.DataFrame(rows)


def kalman_speeds(n_frames: int = 16, seed: int = 0) -> pd.DataFrame:
    """A camera drifting forward past three static and three moving trunks; Kalman speed per object per frame
    against the simulator's speed (columns: frame, id, true_speed, estimate, dynamic_true, dynamic_estimate)."""
    w = World([(14, 5, 1.0, 20), (20, -6, 0.8, 20), (26, 1, 1.2, 20), (16, -3, 0.7, 20), (22, 8, 0.9, 20),
               (28, -9, 1.0, 20)], velocities=[(0, 0), (0, 0), (0, 0), (0, 1.5), (-1.0, -1.0), (0, 2.5)],
              bounds=(-60, 60, -60, 60))
    cam = DepthCamera(64, 36, 90, 30.0, noise=DepthNoise())
    K = CameraIntrinsics.from_fov(64, 36, 90, 30.0)
    tr = ObstacleTracker(dt=0.5)
    rng = np.random.default_rng(seed)
    pos = np.array([0.0, 0.0, 5.0])
    rows = []
    for f in range(n_frames):
        fr = cam.render_frame(w, pos, 0.0, rng=rng)
        for t in tr.update(detect_semantic(fr.planar, fr.perspective, fr.instance, K), pos, 0.0):
            v = float(np.hypot(*w.velocities[t.key - 1]))
            rows.append({"frame": f, "id": t.key, "true_speed": v, "estimate": float(np.linalg.norm(t.kf.velocity)),
                         "dynamic_true": v > 0, "dynamic_estimate": t.dynamic(tr.v_dynamic, tr.min_updates)})
        w.step(0.5)
        pos = pos + np.array([0.5, 0.0, 0.0])
    return pd.DataFrame(rows)


def fper_snapshot(steps: int = 300, seed: int = 0, batch_size: int = 64) -> dict:
    """Fly ``steps`` random (warm-up) SaferSAC steps on the quick elementary map; buffer fill and one batch."""
    import torch

    from navlab.experiments import ch06 as exp

    torch.set_num_threads(1)
    spec, cfg = exp.AGENTS["safersac"], exp.CONFIG("quick")
    env = exp.make_env(spec, cfg, "intermediate")
    model = exp.build_model(spec, env, cfg, seed)
    model.learning_starts = steps + 1
    model.learn(steps)
    buf = model.replay_buffer
    batch = buf.sample(batch_size)
    names = ("main", "obstacle", "success", "precision")
    return {"sizes": buf.buffer_sizes(), "capacities": buf.buffer_capacities(),
            "batch": {n: int((batch.buffer_ids == i).sum()) for i, n in enumerate(names)},
            "weights": batch.weights.numpy().ravel(), "staged": buf.staged_sizes()}
