"""The paper's state vector from chapter 06's raw sensors: a Gymnasium wrapper around SaferSAC's perception.

``SaferSACObservation(env)`` turns the raw ``Dict`` observation of :class:`navlab.envs.aero.ch06.SaferSACNavEnv`
into one flat ``Box`` (the layout :class:`ObsLayout` names, read by :class:`~.extractor.ObstacleSetExtractor`
and, for the LiDAR slice, by AASP)::

    [ self (6) | lidar (32) | dynamic N_d × 8 | static N_s × 7 ]

* dynamic row: direction unit vector (3, body frame x fwd / y right / z down), distance / camera range,
  relative speed |v_obs - v_uav| / 10 m/s (clipped to 1), size (width, height, thickness) / 10 m (clipped to 2);
* static row: direction (3), distance / range, size (3) / 10 m;
* rows sorted by distance, nearest first; unused rows are all zeros (the extractor masks them).

A detection is dynamic when its Kalman track says so (:class:`~.perception.ObstacleTracker`).
``detector="semantic"`` is SaferSAC's depth-semantic module; ``"udepth"`` is the "w/o SI" ablation (depth only).
``N_d = 5`` and ``N_s = 10`` are our choice (the paper only names them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.agents.safersac.perception import CameraIntrinsics, ObstacleTracker, detect_semantic, detect_udepth

__all__ = ["ObsLayout", "SaferSACObservation"]


@dataclass(frozen=True)
class ObsLayout:
    n_self: int = 6
    n_lidar: int = 32
    n_dynamic: int = 5
    n_static: int = 10
    dyn_features: int = 8
    stat_features: int = 7

    @property
    def lidar_slice(self) -> tuple[int, int]:
        return (self.n_self, self.n_self + self.n_lidar)

    @property
    def dyn_slice(self) -> tuple[int, int]:
        a = self.n_self + self.n_lidar
        return (a, a + self.n_dynamic * self.dyn_features)

    @property
    def stat_slice(self) -> tuple[int, int]:
        a = self.dyn_slice[1]
        return (a, a + self.n_static * self.stat_features)

    @property
    def size(self) -> int:
        return self.stat_slice[1]


class SaferSACObservation(gym.Wrapper):
    """Raw ch06 sensors → the flat SaferSAC state (see module docstring). Stateful: one tracker per episode."""

    def __init__(self, env: gym.Env, *, detector: str = "semantic", layout: ObsLayout = ObsLayout()):
        super().__init__(env)
        if detector not in ("semantic", "udepth"):
            raise ValueError(f"detector must be 'semantic' or 'udepth' (w/o SI), got {detector!r}")
        base = env.unwrapped
        p = base.params
        self.detector, self.layout = detector, layout
        if p.lidar_sectors != layout.n_lidar:
            raise ValueError(f"layout expects {layout.n_lidar} LiDAR sectors, env has {p.lidar_sectors}")
        self.cam = CameraIntrinsics.from_fov(p.camera_size[0], p.camera_size[1], p.camera_fov_deg, p.camera_range)
        self.tracker = ObstacleTracker(dt=p.dt)
        lo = np.zeros(layout.size, np.float32)
        hi = np.full(layout.size, 2.0, np.float32)
        lo[:6], hi[:6] = base.observation_space["self"].low, base.observation_space["self"].high
        a, b = layout.dyn_slice
        lo[a:b], lo[layout.stat_slice[0]:layout.stat_slice[1]] = -1.0, -1.0
        hi[layout.lidar_slice[0]:layout.lidar_slice[1]] = 1.0
        self.observation_space = spaces.Box(lo, hi, (layout.size,), np.float32)
        self.last_tracks: list = []

    def _encode(self, raw: dict[str, np.ndarray]) -> np.ndarray:
        L, cam = self.layout, self.cam
        pose = raw["pose"].astype(float)
        pos, yaw, v_uav = pose[:3], float(pose[3]), pose[4:6]
        if self.detector == "semantic":
            dets = detect_semantic(raw["planar"], raw["perspective"], raw["segmentation"], cam)
        else:
            dets = detect_udepth(raw["planar"], raw["perspective"], cam, camera_height=float(pos[2]))
        tracks = self.tracker.update(dets, pos, yaw)
        self.last_tracks = tracks
        dyn, stat = [], []
        for t in sorted(tracks, key=lambda t: t.detection.distance):
            d = t.detection
            size = np.clip(d.size / 10.0, 0, 2)
            dist = min(d.distance / cam.max_range, 1.0)
            if t.dynamic(self.tracker.v_dynamic, self.tracker.min_updates):
                rel = min(float(np.linalg.norm(t.kf.velocity - v_uav)) / 10.0, 1.0)
                dyn.append(np.concatenate([d.direction, [dist, rel], size]))
            else:
                stat.append(np.concatenate([d.direction, [dist], size]))
        D = np.zeros((L.n_dynamic, L.dyn_features))
        S = np.zeros((L.n_static, L.stat_features))
        for k, row in enumerate(dyn[: L.n_dynamic]):
            D[k] = row
        for k, row in enumerate(stat[: L.n_static]):
            S[k] = row
        out = np.concatenate([raw["self"], raw["lidar"], D.ravel(), S.ravel()]).astype(np.float32)
        return np.clip(out, self.observation_space.low, self.observation_space.high)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        raw, info = self.env.reset(**kwargs)
        self.tracker.reset()
        return self._encode(raw), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        raw, r, term, trunc, info = self.env.step(action)
        return self._encode(raw), r, term, trunc, info
