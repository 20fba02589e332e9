"""Figures of chapter 03: the SINR heat map with buildings, BSs and paths (Figs. 5.1, 5.2, 5.4, 5.6),
and SINR along the flight (Figs. 5.3, 5.5, 5.7). Matplotlib only; no display needed."""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from navlab.envs.connectivity_city import START_POINTS
from navlab.envs.connectivity_city_draw import ALGO_COLORS, draw_scene  # the env draws its own frame
from navlab.envs.radio import Scene, heatmap

if TYPE_CHECKING:
    import pandas as pd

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


def path_figure(scene: Scene, heat, path: Mapping, title: str = ""):
    """A path of one's own over the SINR heat map (with its colour bar) and the SINR along it.
    ``path`` from :func:`navlab.experiments.ch03.path_sinr`."""
    import matplotlib.pyplot as plt

    fig, (ax, ax_s) = plt.subplots(1, 2, figsize=(11, 4.4), gridspec_kw={"width_ratios": [1, 1.2]})
    draw_scene(ax, scene, heat=heat, colorbar=True, paths={"your path": path["points"]})
    ax.set_title(title or "your path", fontsize=9)
    dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path["points"], axis=0).T))])
    ax_s.plot(dist, path["sinr_db"], color="black", lw=1.2)
    ax_s.axhline(path["avg_sinr_db"], color="tab:blue", ls="--", label=f"average {path['avg_sinr_db']:.1f} dB")
    ax_s.set_xlabel("distance along the path (m)")
    ax_s.set_ylabel("SINR (dB)")
    ax_s.grid(alpha=0.3)
    ax_s.legend(fontsize=8)
    warn = "  — crosses a building taller than the UAV!" if path["crosses_tall_building"] else ""
    ax_s.set_title(f"length {path['length_m']:.0f} m, average {path['avg_sinr_db']:.1f} dB, "
                   f"worst {path['worst_sinr_db']:.1f} dB{warn}", fontsize=9)
    fig.tight_layout()
    return fig


def training_curves(histories: Mapping[str, Sequence["pd.DataFrame"]], title: str = ""):
    """Training curves with their spread over seeds: the greedy policy's mean return and the
    number of starts (of 3) it reaches, against training steps; mean line and a band of ± one std
    over the seeds at each evaluation step (thin lines: the seeds). ``histories`` from
    :func:`navlab.experiments.ch03.eval_histories`."""
    import matplotlib.pyplot as plt

    fig, (a_r, a_g) = plt.subplots(1, 2, figsize=(11, 3.6))
    for algo, runs in histories.items():
        if not runs:
            continue
        color = ALGO_COLORS.get(algo)
        steps = np.unique(np.concatenate([r["step"].to_numpy() for r in runs]))
        for ax, col in ((a_r, "mean_return"), (a_g, "starts_reaching_goal")):
            ys = np.array([np.interp(steps, r["step"], r[col], right=np.nan) for r in runs])
            for y in ys:
                ax.plot(steps, y, color=color, lw=0.6, alpha=0.35)
            m = np.nanmean(ys, axis=0)
            s = np.nanstd(ys, axis=0)
            ax.plot(steps, m, color=color, lw=2, label=f"{algo} (mean of {len(runs)} seeds)")
            ax.fill_between(steps, m - s, m + s, color=color, alpha=0.2)
    a_r.set_ylabel("mean return of the greedy policy (3 starts)")
    a_g.set_ylabel("starts reaching the goal (of 3)")
    for ax in (a_r, a_g):
        ax.set_xlabel("training steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title or "training curves (pretrained agents' records), mean ± std over seeds", fontsize=10)
    fig.tight_layout()
    return fig


def add_sinr_colorbar(fig, label: str = "SINR (dB)"):
    """Add one colour bar for the SINR heat maps of a multi-panel figure (e.g. the
    ``trajectories`` figure of :func:`navlab.experiments.ch03.run`, whose panels share the colour
    scale of :func:`draw_scene`) if it has none yet. Returns ``fig``."""
    images = [im for ax in fig.axes for im in ax.get_images()]
    if images and not getattr(fig, "_navlab_sinr_colorbar", False):
        fig.colorbar(images[0], ax=fig.axes, label=label, shrink=0.8)
        fig._navlab_sinr_colorbar = True
    return fig
