"""Figures of chapter 03: the SINR heat map with buildings, BSs and paths (Figs. 5.1, 5.2, 5.4, 5.6),
and SINR along the flight (Figs. 5.3, 5.5, 5.7). Matplotlib only; no display needed."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from navlab.envs.connectivity_city import START_POINTS
from navlab.envs.connectivity_city_draw import ALGO_COLORS, draw_scene  # the env draws its own frame
from navlab.envs.radio import Scene, heatmap

__all__ = ["ALGO_COLORS", "draw_scene", "heatmap_figure", "trajectories_figure", "sinr_figure"]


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


def flights_figure(scene: Scene, runs: Sequence[dict], heat=None, title: str = ""):
    """Heat map with the flights (left) and SINR along each flight (right)."""
    import matplotlib.pyplot as plt

    from navlab.envs.radio import heatmap

    heat = heat if heat is not None else heatmap(scene, 4.0)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})
    draw_scene(a0, scene, heat=heat, paths={f"{r['algorithm']}": r["path"] for r in runs}, title=title)
    for r in runs:
        a1.plot(r["distance"], r["sinr"], color=ALGO_COLORS[r["algorithm"]],
                label=f"{r['algorithm']}: avg {r['avg_sinr_db']:.1f} dB, {r['flight_distance_m']:.0f} m, "
                      f"{'goal' if r['reached_goal'] else 'no goal'}")
    a1.set_xlabel("distance flown (m)")
    a1.set_ylabel("SINR (dB)")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.tight_layout()
    return fig


def flights_summary(runs: Sequence[dict]) -> str:
    """One line per flight."""
    return "\n".join(f"{r['algorithm']}: avg SINR {r['avg_sinr_db']:.2f} dB (worst {r['worst_sinr_db']:.2f}, "
                     f"best {r['best_sinr_db']:.2f}), {r['flight_distance_m']:.0f} m, "
                     f"goal {'reached' if r['reached_goal'] else 'NOT reached'}, {r['collisions']} collisions"
                     for r in runs)
