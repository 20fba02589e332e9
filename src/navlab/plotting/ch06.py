"""Chapter 06 figures (SaferSAC). Every function takes plain data and returns a matplotlib Figure."""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

COLORS = {"safersac": "tab:blue", "sac": "tab:orange", "td3": "tab:green"}


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, **kw)


def _smooth(y: np.ndarray, k: int) -> np.ndarray:
    if len(y) < k or k <= 1:
        return y
    return np.convolve(y, np.ones(k) / k, mode="valid")


def training_curves(records: Mapping[str, Sequence[Any]], title: str = "training episode return (ours)") -> Figure:
    """Episode return against training step per agent (mean over seeds' moving averages), stage borders dashed."""
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot(111)
    for name, recs in records.items():
        for i, r in enumerate(recs):
            ep = np.asarray([(t, ret) for t, ret, _ in r.extra.get("train_episodes", [])], float).reshape(-1, 2)
            if len(ep) == 0:
                continue
            k = max(1, len(ep) // 15)
            ax.plot(ep[k - 1:, 0] if k > 1 else ep[:, 0], _smooth(ep[:, 1], k), color=COLORS.get(name),
                    alpha=0.9 if i == 0 else 0.4, label=r.extra.get("label", name) if i == 0 else None)
        if recs:
            for s in recs[0].extra.get("stage_start", [])[1:]:
                ax.axvline(s, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("training step")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    _legend(ax)
    fig.tight_layout()
    return fig


def actor_loss(records: Mapping[str, Sequence[Any]], title: str = "actor loss over training (ours; cf. Fig. 6)") -> Figure:
    """Actor loss against training step per agent, stage borders dashed.

    A record's ``extra["actor_loss"]`` is either the full history (rows ``[t, loss]``) or, as stored since the
    histories are compacted, binned rows ``[t, mean, std]``: then the mean is the line and ± std the band.
    """
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot(111)
    for name, recs in records.items():
        for i, r in enumerate(recs):
            rows = r.extra.get("actor_loss", [])
            width = len(rows[0]) if len(rows) else 2
            a = np.asarray(rows, float).reshape(-1, width)
            if not len(a):
                continue
            ax.plot(a[:, 0], a[:, 1], color=COLORS.get(name), lw=0.8, alpha=0.9 if i == 0 else 0.4,
                    label=r.extra.get("label", name) if i == 0 else None)
            if width >= 3:
                sd = np.nan_to_num(a[:, 2])
                ax.fill_between(a[:, 0], a[:, 1] - sd, a[:, 1] + sd, color=COLORS.get(name), alpha=0.15 if i == 0 else 0.07,
                                lw=0)
        if recs:
            for s in recs[0].extra.get("stage_start", [])[1:]:
                ax.axvline(s, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("training step")
    ax.set_ylabel("actor loss (bin mean ± std)")
    ax.set_title(title)
    _legend(ax)
    fig.tight_layout()
    return fig


def sr_bars(summary: pd.DataFrame, methods: Sequence[str], paper: pd.DataFrame | None = None,
            title: str = "success rate per map (ours, Wilson 95 % intervals)") -> Figure:
    """Grouped bars of our SR per map and method; the paper's SR as black ticks when given."""
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot(111)
    maps = list(dict.fromkeys(summary["map"]))
    w = 0.8 / max(len(methods), 1)
    for j, m in enumerate(methods):
        for i, mp in enumerate(maps):
            row = summary[(summary["method"] == m) & (summary["map"] == mp)]
            if row.empty:
                continue
            r = row.iloc[0]
            x = i + (j - (len(methods) - 1) / 2) * w
            ax.bar(x, r["SR"], w * 0.9, color=list(COLORS.values())[j % 3], label=m if i == 0 else None)
            ax.errorbar(x, r["SR"], yerr=[[max(r["SR"] - r["SR_low"], 0.0)], [max(r["SR_high"] - r["SR"], 0.0)]],
                        color="k", capsize=2)
            if paper is not None:
                p = paper[(paper["method"] == m) & (paper["map"] == mp)]
                if len(p) and np.isfinite(p.iloc[0]["SR"]):
                    ax.plot([x - w / 2, x + w / 2], [p.iloc[0]["SR"]] * 2, color="k", lw=2,
                            label="paper" if (i == 0 and j == 0) else None)
    ax.set_xticks(range(len(maps)), maps)
    ax.set_ylabel("SR (%)")
    ax.set_ylim(0, 105)
    ax.set_title(title)
    _legend(ax)
    fig.tight_layout()
    return fig


def aasp_scene(cylinders: np.ndarray, position: Sequence[float], yaw: float, ranges: np.ndarray, ray_angles: np.ndarray,
               bounds: Sequence[float], base: Sequence[float], theta_obs: float, title: str = "") -> Figure:
    """Top-down view with the LiDAR fan (left) and the AASP action box against the base box (right).

    ``ray_angles``: the scan's angles relative to the heading (rad, counter-clockwise); ``bounds`` and ``base``:
    ``(v_max, ω_min, ω_max)`` in the paper's sign (positive ω = right turn).
    """
    fig = Figure(figsize=(8.5, 3.8))
    ax, bx = fig.add_subplot(121), fig.add_subplot(122)
    from matplotlib.patches import Circle, Rectangle

    x0, y0 = position[0], position[1]
    for x, y, r, *_ in cylinders:
        ax.add_patch(Circle((x, y), r, color="tab:green", alpha=0.7))
    ang = yaw + np.asarray(ray_angles)
    near = np.asarray(ranges) < theta_obs
    for a, d, n in zip(ang, ranges, near):
        ax.plot([x0, x0 + d * math.cos(a)], [y0, y0 + d * math.sin(a)], color="tab:red" if n else "0.7", lw=0.6)
    ax.add_patch(Circle((x0, y0), theta_obs, fill=False, ls="--", color="tab:red"))
    ax.plot(x0, y0, "o", color="tab:blue")
    ax.arrow(x0, y0, 3 * math.cos(yaw), 3 * math.sin(yaw), width=0.25, color="tab:blue")
    ax.set_xlim(x0 - 22, x0 + 22)
    ax.set_ylim(y0 - 22, y0 + 22)
    ax.set_aspect("equal")
    ax.set_title(title or "LiDAR fan (red: within θ_obs)")
    vb, wb = base[0], base[2]
    bx.add_patch(Rectangle((-wb, 0.5), 2 * wb, vb - 0.5, fill=False, ls="--", color="0.4", label="base box A"))
    bx.add_patch(Rectangle((bounds[1], 0.5), bounds[2] - bounds[1], bounds[0] - 0.5, alpha=0.35, color="tab:blue",
                           label="AASP box A^m"))
    bx.set_xlim(-2.2 * wb, 2.2 * wb)
    bx.set_ylim(0, vb * 1.1)
    bx.set_xlabel("yaw rate ω (rad/s, + = right)")
    bx.set_ylabel("v_xy (m/s)")
    bx.legend(fontsize=8, loc="upper right")
    bx.set_title(f"v_max={bounds[0]:.2f}, ω ∈ [{bounds[1]:.2f}, {bounds[2]:.2f}]")
    fig.tight_layout()
    return fig


def box_errors(errors: pd.DataFrame, title: str = "3D box error against the noise-free box (ours)") -> Figure:
    """Mean absolute box-face error (m) per face, raw min/max vs IQR+MAD (``errors``: method, face, error)."""
    fig = Figure(figsize=(6.5, 3.2))
    ax = fig.add_subplot(111)
    faces = list(dict.fromkeys(errors["face"]))
    methods = list(dict.fromkeys(errors["method"]))
    w = 0.8 / len(methods)
    for j, m in enumerate(methods):
        vals = [errors[(errors["method"] == m) & (errors["face"] == f)]["error"].mean() for f in faces]
        ax.bar(np.arange(len(faces)) + (j - (len(methods) - 1) / 2) * w, vals, w * 0.9, label=m)
    ax.set_xticks(range(len(faces)), faces)
    ax.set_ylabel("mean |error| (m)")
    ax.set_title(title)
    _legend(ax)
    fig.tight_layout()
    return fig


def buffer_fill(sizes: Mapping[str, int], capacities: Mapping[str, int], batch: Mapping[str, int],
                title: str = "FPER: buffer fill and batch composition") -> Figure:
    fig = Figure(figsize=(7, 3))
    ax, bx = fig.add_subplot(121), fig.add_subplot(122)
    names = list(sizes)
    ax.bar(names, [capacities[n] for n in names], color="0.85", label="capacity")
    ax.bar(names, [sizes[n] for n in names], color="tab:blue", label="held")
    ax.set_ylabel("transitions")
    _legend(ax)
    vals = [batch.get(n, 0) for n in names]
    bx.pie([v for v in vals if v > 0], labels=[n for n, v in zip(names, vals) if v > 0], autopct="%d%%")
    bx.set_title("one batch")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def trajectories(cylinders: np.ndarray, moving: np.ndarray, paths: Mapping[str, Sequence[np.ndarray]], half: float,
                 title: str = "") -> Figure:
    """Flown paths of several agents over one map (top-down)."""
    from matplotlib.patches import Circle

    fig = Figure(figsize=(5, 5))
    ax = fig.add_subplot(111)
    for (x, y, r, *_), m in zip(cylinders, moving):
        ax.add_patch(Circle((x, y), r, color="tab:red" if m else "tab:green", alpha=0.6))
    for j, (name, ps) in enumerate(paths.items()):
        for i, p in enumerate(ps):
            ax.plot(p[:, 0], p[:, 1], color=list(COLORS.values())[j % 3], label=name if i == 0 else None)
            ax.plot(*p[-1, :2], "x", color=list(COLORS.values())[j % 3])
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    _legend(ax)
    ax.set_title(title)
    return fig
