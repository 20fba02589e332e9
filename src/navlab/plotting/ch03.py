"""Figures of chapter 03: the SINR heat map with buildings, BSs and paths (Figs. 5.1, 5.2, 5.4, 5.6),
and SINR along the flight (Figs. 5.3, 5.5, 5.7). Matplotlib only; no display needed."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from navlab.envs.connectivity_city import GOAL, GOAL_RADIUS, START_POINTS
from navlab.envs.radio import Scene, heatmap

ALGO_COLORS = {"DQN": "tab:red", "A2C": "tab:cyan", "UAV": "white"}


def draw_scene(ax, scene: Scene, heat: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
               paths: Mapping[str, np.ndarray] | None = None, colorbar: bool = True,
               vmin: float = 0.0, vmax: float = 70.0, title: str | None = None):
    """Draw the SINR heat map (dB), buildings (red: taller than the UAV, orange: flown over), BSs
    (white triangles), starts, goal disc and ``paths`` (name -> (T, 2) positions in m) on ``ax``.

    Returns the image artist of the heat map.
    """
    import matplotlib.patches as mpatches

    xs, ys, sinr = heat if heat is not None else heatmap(scene, 2.0)
    w, h = scene.size
    im = ax.imshow(sinr, origin="lower", extent=(0, w, 0, h), cmap="viridis", vmin=vmin, vmax=vmax,
                   interpolation="nearest")
    for b in scene.buildings:
        x0, x1, y0, y1 = b.bounds
        tall = b.height > scene.uav_height
        ax.add_patch(mpatches.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=tall, alpha=0.85 if tall else 1,
                                        fc="0.25", ec="red" if tall else "orange", lw=2))
        ax.text(b.x, b.y, f"{b.height:g} m", ha="center", va="center", color="white", fontsize=7)
    bs = scene.bs_array()
    ax.scatter(bs[:, 0], bs[:, 1], marker="^", s=90, c="white", edgecolors="black", zorder=5, label="BS")
    st = np.asarray(START_POINTS)
    ax.scatter(st[:, 0], st[:, 1], marker="o", s=40, c="yellow", edgecolors="black", zorder=5, clip_on=False)
    ax.add_patch(mpatches.Circle(GOAL, GOAL_RADIUS, fill=False, ec="yellow", lw=2, ls="--"))
    for name, p in (paths or {}).items():
        p = np.asarray(p)
        if len(p):
            key = name.split()[0]
            ax.plot(p[:, 0], p[:, 1], "-o", ms=2.5, lw=1.8, color=ALGO_COLORS.get(key), label=name)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title, fontsize=9)
    if paths:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.7)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label="SINR (dB)", shrink=0.8)
    return im


def heatmap_figure(scene: Scene, heat=None, title: str = "SINR at the UAV altitude (our model, Eqs. 1–5)"):
    """One heat-map figure of ``scene``."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5.2))
    draw_scene(ax, scene, heat=heat, title=title)
    fig.tight_layout()
    return fig


def trajectories_figure(scene: Scene, runs: Sequence[Mapping], heat=None):
    """Paths per start (one panel per start, like Figs. 5.2/5.4/5.6).

    ``runs``: dicts with ``start`` (index), ``algorithm``, ``seed``, ``path`` ((T, 2) m)."""
    import matplotlib.pyplot as plt

    heat = heat if heat is not None else heatmap(scene, 2.0)
    starts = sorted({r["start"] for r in runs})
    fig, axes = plt.subplots(1, len(starts), figsize=(4.6 * len(starts), 4.6), squeeze=False)
    for ax, s in zip(axes[0], starts):
        paths = {f"{r['algorithm']} seed {r['seed']}": r["path"] for r in runs if r["start"] == s}
        x, y = START_POINTS[s]
        draw_scene(ax, scene, heat=heat, paths=paths, colorbar=False, title=f"start [{x:g}, {y:g}]")
    fig.tight_layout()
    return fig


def sinr_figure(runs: Sequence[Mapping]):
    """SINR (dB) along the flight, per start (Figs. 5.3/5.5/5.7). ``runs`` as for
    :func:`trajectories_figure` plus ``sinr`` ((T,) dB) and ``distance`` (T,) m flown."""
    import matplotlib.pyplot as plt

    starts = sorted({r["start"] for r in runs})
    fig, axes = plt.subplots(1, len(starts), figsize=(4.6 * len(starts), 3.4), squeeze=False, sharey=True)
    for ax, s in zip(axes[0], starts):
        for r in runs:
            if r["start"] != s:
                continue
            ax.plot(r["distance"], r["sinr"], lw=1.4, alpha=0.85,
                    color=ALGO_COLORS.get(r["algorithm"]), label=f"{r['algorithm']} seed {r['seed']}")
        x, y = START_POINTS[s]
        ax.set_title(f"start [{x:g}, {y:g}]", fontsize=9)
        ax.set_xlabel("distance flown (m)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("SINR (dB)")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    return fig
