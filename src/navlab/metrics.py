"""Episode outcomes and encounter metrics shared by the navigation chapters.

* Episode outcomes: ``"target_reached"``, ``"collision"``, ``"step_limit"``, ``"exited_workspace"``;
  :func:`outcome_rates` turns a list of them into percentages (the columns of the study's Tables 2-4),
  :func:`success_rate` gives the target-reached fraction.
* :func:`theoretical_mean_velocity`: straight-line start-to-target distance / time to reach it.
* :func:`ttc`: time to collision, Eqs. 13-14 of Neubert et al. (study 001).
* :func:`pet`: post-encroachment time, Eq. 15, from two sampled trajectories.

All positions are in metres, velocities in m/s, times in seconds.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

OUTCOMES: tuple[str, ...] = ("target_reached", "collision", "step_limit", "exited_workspace")
OUTCOME_LABELS: dict[str, str] = {
    "target_reached": "Target Reached %",
    "collision": "Collision %",
    "step_limit": "Step Limit Reached %",
    "exited_workspace": "Exited Workspace %",
}


def _check_outcomes(outcomes: Iterable[str]) -> list[str]:
    out = list(outcomes)
    bad = sorted({o for o in out if o not in OUTCOMES})
    if bad:
        raise ValueError(f"unknown episode outcome(s) {bad}; valid outcomes are: {', '.join(OUTCOMES)}")
    return out


def success_rate(outcomes: Iterable[str]) -> float:
    """Fraction (0..1) of episodes whose outcome is ``"target_reached"``; NaN for no episodes."""
    out = _check_outcomes(outcomes)
    return float(np.mean([o == "target_reached" for o in out])) if out else float("nan")


def outcome_rates(outcomes: Iterable[str], labels: bool = True) -> dict[str, float]:
    """Percentage of episodes per outcome, in the study's column order (they sum to 100)."""
    out = _check_outcomes(outcomes)
    n = max(len(out), 1)
    rates = {o: 100.0 * sum(x == o for x in out) / n for o in OUTCOMES}
    return {OUTCOME_LABELS[k]: v for k, v in rates.items()} if labels else rates


def theoretical_mean_velocity(start: Sequence[float], target: Sequence[float], time_to_target: float) -> float:
    """The study's "theoretical mean velocity": |target - start| / time to reach the target (m/s)."""
    if time_to_target <= 0:
        raise ValueError(f"time_to_target must be > 0 s, got {time_to_target}")
    return float(np.linalg.norm(np.asarray(target, float) - np.asarray(start, float)) / time_to_target)


def ttc(p1: np.ndarray, v1: np.ndarray, p2: np.ndarray, v2: np.ndarray, approaching_only: bool = True) -> np.ndarray:
    """Time to collision, Eqs. 13-14: ``TTC = d / |v_rel|`` with
    ``d = |p1 - p2|`` and ``v_rel = (v1 - v2) . (p1 - p2) / d``.

    Args:
        p1, v1, p2, v2: positions (m) and velocities (m/s), shape ``(..., 2)``; broadcast.
        approaching_only: the paper writes ``|v_rel|``, which is finite for ships that move
            apart too. With ``True`` (default) TTC is ``inf`` unless the ships close in
            (``v_rel < 0``), the usual reading of "time to collision"; ``False`` gives Eq. 13 literally.

    Returns:
        TTC in seconds, shape ``(...)``; ``inf`` where there is no closing speed, 0 where d = 0.
    """
    p1, v1, p2, v2 = (np.asarray(x, dtype=float) for x in (p1, v1, p2, v2))
    dp = p1 - p2
    d = np.linalg.norm(dp, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_rel = np.where(d > 0, np.sum((v1 - v2) * dp, axis=-1) / np.where(d > 0, d, 1.0), 0.0)  # Eq. 14
        out = np.where(np.abs(v_rel) > 1e-12, d / np.abs(v_rel), np.inf)  # Eq. 13
        if approaching_only:
            out = np.where(v_rel < -1e-12, out, np.inf)
        out = np.where(d == 0, 0.0, out)
    return out if out.ndim else float(out)


def pet(
    path1: np.ndarray,
    path2: np.ndarray,
    times: np.ndarray | None = None,
    zone_radius: float = 5.0,
) -> float:
    """Post-encroachment time, Eq. 15: ``PET = t_entry(2) - t_exit(1)``.

    The conflict zone is the disc of ``zone_radius`` around the point where the two paths come
    closest in space (regardless of time; among equally close points, the one the ships pass
    closest in time). Ship 1 is the one that leaves the zone first; PET is
    the time from its exit until the other ship enters. Overlapping occupancy gives 0.

    Args:
        path1, path2: sampled positions, shape ``(T, 2)`` (m), at the same ``times``.
        times: sample times, shape ``(T,)`` (s); default ``0, 1, 2, ...``.
        zone_radius: conflict-zone radius (m).

    Returns:
        PET in seconds, or NaN when the paths never come within ``zone_radius`` of each other
        (PET is undefined without a shared conflict zone).
    """
    a, b = np.asarray(path1, float), np.asarray(path2, float)
    if a.ndim != 2 or a.shape[1] != 2 or b.shape != a.shape:
        raise ValueError(f"paths must both have shape (T, 2), got {a.shape} and {b.shape}")
    t = np.arange(len(a), dtype=float) if times is None else np.asarray(times, float)
    if t.shape != (len(a),):
        raise ValueError(f"times must have shape ({len(a)},), got {t.shape}")
    if zone_radius <= 0:
        raise ValueError("zone_radius must be > 0 m")
    dist = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    # the conflict point: where the paths come closest in space; ties (overlapping paths, e.g.
    # head-on on one line) are broken by the smallest time gap between the two ships
    closest = dist <= dist.min() + 1e-6
    gap = np.where(closest, np.abs(t[:, None] - t[None, :]), np.inf)
    i, j = np.unravel_index(np.argmin(gap), gap.shape)
    if dist[i, j] > zone_radius:
        return float("nan")
    centre = 0.5 * (a[i] + b[j])
    in1 = np.linalg.norm(a - centre, axis=1) <= zone_radius
    in2 = np.linalg.norm(b - centre, axis=1) <= zone_radius
    if not in1.any() or not in2.any():
        return float("nan")
    e1, x1 = t[in1].min(), t[in1].max()
    e2, x2 = t[in2].min(), t[in2].max()
    if x1 <= e2:
        return float(e2 - x1)
    if x2 <= e1:
        return float(e1 - x2)
    return 0.0


def spl(success: Sequence[float], shortest: Sequence[float], path: Sequence[float]) -> float:
    """Success weighted by Path Length: ``SPL = (1/N) Σ s_i · l_i / max(l_i, p_i)``.

    Args:
        success: ``s_i`` in {0, 1} (bool or 0/1), shape ``(N,)``.
        shortest: ``l_i``, the ideal shortest path length (m, > 0), shape ``(N,)``.
        path: ``p_i``, the length actually flown (m, >= 0), shape ``(N,)``.

    Returns:
        SPL in [0, 1]; NaN for no episodes.
    """
    s = np.asarray(success, dtype=float).ravel()
    l_ = np.asarray(shortest, dtype=float).ravel()
    p = np.asarray(path, dtype=float).ravel()
    if not (s.shape == l_.shape == p.shape):
        raise ValueError(f"spl: success, shortest and path must have equal lengths, got {s.size}, {l_.size}, {p.size}")
    if s.size == 0:
        return float("nan")
    if not np.all((s == 0) | (s == 1)):
        raise ValueError("spl: success values must be 0/1 (or booleans)")
    if np.any(~np.isfinite(l_)) or np.any(l_ <= 0):
        raise ValueError("spl: shortest path lengths must be finite and > 0 m")
    if np.any(~np.isfinite(p)) or np.any(p < 0):
        raise ValueError("spl: path lengths must be finite and >= 0 m")
    return float(np.mean(s * l_ / np.maximum(l_, p)))
