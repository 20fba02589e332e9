"""Figures of chapter 04: reward-coloured trajectories (Figs. 7, 9, 12), box plots (8a, 10a, 13a),
speed-clearance scatter (8b, 10b, 13b), TTC-PET scatter (11, 14) and the reward field."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from navlab.envs.usv.draw import draw_episode  # the env draws its own frame; the figures reuse it

__all__ = ["draw_episode", "trajectories", "boxplots", "speed_clearance", "ttc_pet", "reward_field", "side_by_side_figure",
           "success_rates", "training_curves"]

MARKERS = {"1": "o", "2": "^", "3": "s"}  # gamma_OA index -> marker (as the paper's symbols)
COLOURS = {"1": "tab:red", "2": "tab:green", "3": "tab:blue"}  # gamma_TC index -> colour


def _style(name: str) -> tuple[str, str]:
    parts = name.split("_")
    if len(parts) >= 3:
        return MARKERS.get(parts[1], "o"), COLOURS.get(parts[2], "k")
    return "o", "k"


def trajectories(records: Sequence[dict], title: str = "", ncols: int = 4) -> Figure:
    """Up to ``ncols`` episodes side by side, path coloured by reward (Figs. 7, 9, 12)."""
    recs = list(records)[:ncols]
    fig = Figure(figsize=(3.2 * max(len(recs), 1), 3.4))
    for k, rec in enumerate(recs):
        ax = fig.add_subplot(1, max(len(recs), 1), k + 1)
        draw_episode(ax, rec, show_colorbar=(k == len(recs) - 1))
        ax.set_title(f"episode {k}: {len(rec['rewards'])} steps", fontsize=9)
    if not recs:
        fig.add_subplot(111).text(0.5, 0.5, "no episodes", ha="center")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def boxplots(episodes: pd.DataFrame, title: str = "") -> Figure:
    """Box plots of minimum obstacle distance and theoretical mean velocity over successful
    episodes, one box per agent, mean marked with a red cross (Figs. 8a, 10a, 13a)."""
    ok = episodes[episodes["outcome"] == "target_reached"]
    names = list(dict.fromkeys(episodes["name"]))
    fig = Figure(figsize=(11, 3.6))
    for k, (col, label) in enumerate([("min_distance", "minimum obstacle distance [m]"),
                                      ("mean_velocity", "theoretical mean velocity [m/s]")]):
        ax = fig.add_subplot(1, 2, k + 1)
        data = [ok.loc[ok["name"] == n, col].dropna().to_numpy() for n in names]
        ax.boxplot([d if len(d) else [np.nan] for d in data], showfliers=False)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=60, fontsize=8)
        ax.plot(range(1, len(names) + 1), [d.mean() if len(d) else np.nan for d in data], "rx")
        ax.set_ylabel(label)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def speed_clearance(summary: pd.DataFrame, title: str = "") -> Figure:
    """Mean velocity over mean minimum distance, one point per agent (Figs. 8b, 10b, 13b);
    marker = gamma_OA (o 0.1, ^ 1, s 5), colour = gamma_TC (red 0.025, green 0.05, blue 0.1)."""
    fig = Figure(figsize=(5, 4))
    ax = fig.add_subplot(111)
    for _, row in summary.iterrows():
        m, c = _style(row["name"])
        face = "none" if row["name"].endswith("_D1") else c
        ax.scatter(row["min_distance"], row["mean_velocity"], marker=m, edgecolors=c, facecolors=face, s=60,
                   hatch="xx" if row["name"].endswith("_D2") else None)
        ax.annotate(row["name"], (row["min_distance"], row["mean_velocity"]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    ax.set_xlabel("mean minimum obstacle distance [m]")
    ax.set_ylabel("mean theoretical velocity [m/s]")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def ttc_pet(episodes: pd.DataFrame, names: Sequence[str] | None = None, title: str = "") -> Figure:
    """Minimum TTC against PET per episode, for dynamic encounters (Figs. 11, 14)."""
    fig = Figure(figsize=(5, 4))
    ax = fig.add_subplot(111)
    names = list(names) if names is not None else list(dict.fromkeys(episodes["name"]))
    shown = 0
    for n in names:
        g = episodes[episodes["name"] == n]
        g = g[np.isfinite(g["pet"]) & np.isfinite(g["min_ttc"]) & (g["min_ttc"] > 0)]
        m, c = _style(n)
        ax.scatter(g["pet"], g["min_ttc"], marker=m, color=c, alpha=0.6, s=20, label=f"{n} ({len(g)})")
        shown += len(g)
    ax.set_xlabel("PET [s] (Eq. 15)")
    ax.set_ylabel("minimum TTC [s] (Eqs. 13-14)")
    if shown:
        ax.set_yscale("log")
        ax.legend(fontsize=7, ncol=2)
    else:
        ax.text(0.5, 0.5, "no encounter with crossing paths\n(PET undefined in every episode)",
                ha="center", va="center", transform=ax.transAxes)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def reward_field(field: dict, title: str = "") -> Figure:
    """Per-step reward over the map (from :func:`navlab.widgets.ch04.reward_field`)."""
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot(111)
    r = field["reward"]
    vmax = max(float(np.nanmax(np.abs(r))), 1e-6)
    im = ax.pcolormesh(field["x"], field["y"], r, cmap="coolwarm_r", norm=TwoSlopeNorm(0.0, -vmax, vmax), shading="auto")
    fig.colorbar(im, ax=ax, label="R_TC + R_OA per step")
    ob = np.asarray(field["obstacles"]).reshape(-1, 2)
    if len(ob):
        ax.plot(ob[:, 0], ob[:, 1], "ko", ms=4)
    ax.plot(*field["target"], "g*", ms=12)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or field.get("title", ""))
    fig.tight_layout()
    return fig


def side_by_side_figure(paths: dict[str, list[dict]], max_episodes: int = 4):
    """One row of trajectories per agent (at most ``max_episodes`` columns)."""
    from matplotlib.figure import Figure


    names = list(paths)
    k = min(max(len(p) for p in paths.values()), max_episodes)
    fig = Figure(figsize=(2.8 * k, 2.9 * len(names)))
    for r, n in enumerate(names):
        for c in range(min(k, len(paths[n]))):
            ax = fig.add_subplot(len(names), k, r * k + c + 1)
            draw_episode(ax, paths[n][c])
            ax.set_title(f"{n}, ep {c}", fontsize=8)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("")
            ax.set_ylabel("")
    fig.tight_layout()
    return fig


def success_rates(episodes: pd.DataFrame, names: Sequence[str] | None = None, outcome: str = "target_reached",
                  title: str = "", paper: pd.Series | None = None) -> Figure:
    """Bar chart of each agent's rate of ``outcome`` (percent, pooled over its seeds and episodes)
    with its Wilson 95 % interval as error bar, so that a difference inside the intervals is seen
    as one. ``paper`` (name → percent) adds the paper's values as black ticks, labelled as the paper's."""
    from navlab.claims import wilson_interval

    names = list(names) if names is not None else list(dict.fromkeys(episodes["name"]))
    k = [int((episodes.loc[episodes["name"] == n, "outcome"] == outcome).sum()) for n in names]
    n = [int((episodes["name"] == nm).sum()) for nm in names]
    rate = np.array([100.0 * a / b if b else np.nan for a, b in zip(k, n)])
    ci = np.array([wilson_interval(a, b) if b else (np.nan, np.nan) for a, b in zip(k, n)]) * 100.0
    fig = Figure(figsize=(max(6.0, 0.7 * len(names) + 2), 3.6))
    ax = fig.subplots()
    x = np.arange(len(names))
    ax.bar(x, rate, color=[_style(nm)[1] for nm in names], alpha=0.7,
           yerr=np.clip(np.vstack([rate - ci[:, 0], ci[:, 1] - rate]), 0.0, None),  # rounding can dip below 0
           capsize=3, label="ours (Wilson 95 % interval)")
    if paper is not None:
        pv = [float(paper.get(nm, np.nan)) for nm in names]
        ax.scatter(x, pv, marker="_", s=300, color="black", zorder=5, label="paper")
    ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel(f"{outcome.replace('_', ' ')} (%)")
    ax.set_ylim(0, 105)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"{outcome} per agent; n = {min(n) if n else 0}–{max(n) if n else 0} episodes", fontsize=9)
    fig.tight_layout()
    return fig


def training_curves(curves: pd.DataFrame, metric: str = "success", title: str = "") -> Figure:
    """PPO training curves with their spread over seeds: one panel per γ_OA row of the grid
    (C_1_*, C_2_*, C_3_*), one line per agent coloured by γ_TC (red 0.025, green 0.05, blue 0.1).

    ``curves`` has columns ``name, seed, timestep`` and ``metric`` (``"success"``: success rate on the
    validation variations, ``"return"``: mean return), as :func:`navlab.experiments.ch04.training_curves`
    returns. The line is the mean over seeds at each evaluation, the band mean ± std (with two or
    more seeds), and the legend gives the number of seeds."""
    if metric not in ("success", "return"):
        raise ValueError(f"metric must be 'success' or 'return', got {metric!r}")
    fig = Figure(figsize=(12, 3.4))
    axes = fig.subplots(1, 3, sharey=True)
    if curves is None or not len(curves):
        for ax in axes:
            ax.text(0.5, 0.5, "no training curve recorded", ha="center", va="center", transform=ax.transAxes)
        fig.suptitle(title)
        return fig
    for k, (ax, row) in enumerate(zip(axes, "123")):
        names = sorted({n for n in curves["name"] if n.split("_")[1] == row})
        for name in names:
            g = curves[curves["name"] == name]
            stats = g.groupby("timestep")[metric].agg(["mean", "std", "count"]).reset_index()
            y = stats["mean"] * (100.0 if metric == "success" else 1.0)
            s = stats["std"].fillna(0.0) * (100.0 if metric == "success" else 1.0)
            colour = _style(name)[1]
            n_seeds = g["seed"].nunique()
            ax.plot(stats["timestep"], y, color=colour, marker=MARKERS[row], ms=3, label=f"{name} (n={n_seeds})")
            if n_seeds >= 2:
                ax.fill_between(stats["timestep"], y - s, y + s, color=colour, alpha=0.15, linewidth=0)
        ax.set_title(f"γ_OA = {[0.1, 1, 5][k]} (C_{row}_*)", fontsize=9)
        ax.set_xlabel("PPO timesteps")
        ax.grid(alpha=0.3)
        if names:
            ax.legend(fontsize=7)
    axes[0].set_ylabel("validation success (%)" if metric == "success" else "validation mean return")
    if metric == "success":
        axes[0].set_ylim(-3, 103)
    fig.suptitle(title or "PPO training curves (mean ± std over seeds)")
    fig.tight_layout()
    return fig
