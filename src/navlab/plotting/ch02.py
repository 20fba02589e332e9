"""Figures of chapter 02 (DQN from depth images; the ultrasonic filter)."""

from __future__ import annotations

import math
from typing import Any, Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from navlab.envs.aero.world import World

POLICY_COLOURS = {"random": "tab:gray", "straight": "tab:orange", "reactive": "tab:green", "dqn": "tab:blue"}


def training_curves(hist: pd.DataFrame):
    """TD loss and mean max-Q on replay batches vs env steps: mean over seeds ± std (Figs. 33–34)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    if hist.empty:
        for ax in axes:
            ax.text(0.5, 0.5, "no training history", ha="center", va="center", transform=ax.transAxes)
        return fig
    for ax, col, title in ((axes[0], "loss", "TD loss (Huber) on replay batches"),
                           (axes[1], "max_q", "mean max Q on replay batches")):
        g = hist.groupby("timestep")[col]
        m, s = g.mean(), g.std(ddof=0).fillna(0.0)
        ax.plot(m.index, m.values, color="tab:blue", label=f"mean over {hist['seed'].nunique()} seed(s)")
        ax.fill_between(m.index, m - s, m + s, color="tab:blue", alpha=0.25, label="± std")
        ax.set_xlabel("env steps (iterations)")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def depth_with_grid(depth: np.ndarray, cells: np.ndarray, params: Any, ax=None, action: int | None = None):
    """First-person depth image with the 5 × 5 action grid and each cell's reward (Figs. 35–36)."""
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.2, 3.2))
    H, W = depth.shape
    n = params.grid
    im = ax.imshow(depth, cmap="viridis_r", vmin=0, vmax=params.max_range)
    rb, cb = np.linspace(0, H, n + 1).round(), np.linspace(0, W, n + 1).round()
    for r in rb:
        ax.axhline(r - 0.5, color="w", lw=0.7)
    for c in cb:
        ax.axvline(c - 0.5, color="w", lw=0.7)
    for j in range(n):
        for i in range(n):
            bold = action is not None and action == j * n + i
            ax.text((cb[i] + cb[i + 1]) / 2 - 0.5, (rb[j] + rb[j + 1]) / 2 - 0.5, f"{cells[j, i]:.2f}",
                    ha="center", va="center", fontsize=8, color="r" if bold else "w",
                    fontweight="bold" if bold else None)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"depth (yellow = near), cell reward = share of pixels ≥ {params.far_m:g} m", fontsize=9)
    if fig is not None:
        fig.colorbar(im, ax=ax, label="depth (m)", fraction=0.03)
        fig.tight_layout()
        return fig
    return ax


def draw_world(ax, world: World) -> None:
    from matplotlib.patches import Circle, Polygon

    colours = {2: "#2e7d32", 3: "#616161", 4: "#c62828"}
    for k, (cx, cy, r, _h) in enumerate(world.cylinders):
        ax.add_patch(Circle((cx, cy), r, color=colours.get(int(world.classes[k]), "k")))
    for bx, by, hl, hw, yaw, _h in world.boxes:
        c, s = math.cos(yaw), math.sin(yaw)
        ax.add_patch(Polygon([(bx + c * dx - s * dy, by + s * dx + c * dy)
                              for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))], color=colours[3]))
    xmin, xmax, ymin, ymax = world.bounds
    ax.set_xlim(xmin - 2, xmax + 2)
    ax.set_ylim(ymin - 2, ymax + 2)
    ax.set_aspect("equal")


def trajectories(world: World, flights: Mapping[str, Any]):
    """Top view of one start with each policy's flight (a cross marks a collision)."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    draw_world(ax, world)
    for name, f in flights.items():
        tr = f.trajectory
        ax.plot(tr[:, 0], tr[:, 1], color=POLICY_COLOURS.get(name, None), lw=1.3,
                label=f"{name}: {f.distance:.0f} m{' (collided)' if f.collided else ''}")
        if f.collided:
            ax.plot(tr[-1, 0], tr[-1, 1], "x", color=POLICY_COLOURS.get(name, "k"), ms=9, mew=2)
    ax.plot([0], [0], "k^", ms=8)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("top view, fixed start 0", fontsize=10)
    fig.tight_layout()
    return fig


def distance_by_policy(ev: pd.DataFrame):
    """Distance flown before a collision (or the 300-step limit) per policy: per-seed means and spread."""
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    order = [p for p in ("random", "straight", "reactive", "dqn") if p in set(ev["policy"])]
    for x, pol in enumerate(order):
        per_seed = ev[ev["policy"] == pol].groupby("seed")["distance_m"].mean()
        ax.bar(x, per_seed.mean(), yerr=per_seed.std(ddof=0), color=POLICY_COLOURS[pol], alpha=0.8, capsize=4)
        ax.plot(np.full(len(per_seed), x), per_seed.values, "k.", ms=5)
    ax.set_xticks(range(len(order)), order)
    ax.set_ylabel("mean distance before collision (m)")
    ax.set_title("ours: mean over fixed starts; dots = seeds, bars ± std", fontsize=9)
    fig.tight_layout()
    return fig


def table1_side_by_side(us: pd.DataFrame):
    """Error % and cost time per distance: ours (both filter readings) beside the paper's Table 1."""
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.3))
    paper = us.drop_duplicates("dist_real_cm").sort_values("dist_real_cm")
    for ref, mk in (("output", "o-"), ("median", "s--")):
        u = us[us["reference"] == ref].sort_values("dist_real_cm")
        axes[0].errorbar(u["dist_real_cm"], u["error_pct"], yerr=u["error_pct_std"].fillna(0), fmt=mk, ms=4,
                         capsize=3, label=f"ours, previous = {ref}")
    axes[0].plot(paper["dist_real_cm"], paper["paper_error_pct"], "k^:", label="paper (Table 1)")
    axes[0].axhline(1.5, color="r", lw=0.8, ls="--", label="1.5 % claim")
    axes[1].plot(paper["dist_real_cm"], paper["paper_cost_time_s"], "k^:", label="paper (Table 1)")
    u = us[us["reference"] == "output"].sort_values("dist_real_cm")
    axes[1].plot(u["dist_real_cm"], u["cost_time_s"], "o-", ms=4, label="ours (simulated, 5 pings)")
    axes[1].axhline(0.2, color="r", lw=0.8, ls="--", label="0.2 s claim")
    for ax in axes:
        ax.axvspan(400, 460, color="0.9", zorder=0)
        ax.set_xlabel("real distance (cm); grey: beyond the 400 cm spec")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("error (%)")
    axes[1].set_ylabel("time per filtered reading (s)")
    fig.tight_layout()
    return fig


def tracking(trace_output: pd.DataFrame, trace_median: pd.DataFrame):
    """An approaching object: true distance, ping medians and the two filters' outputs."""
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(trace_output["time_s"], trace_output["true_cm"], "k-", label="true distance")
    ax.plot(trace_output["time_s"], trace_output["median_cm"], ".", color="0.6", label="median of 5 pings")
    ax.plot(trace_output["time_s"], trace_output["output_cm"], "-", color="tab:blue", label="filter, previous = output")
    ax.plot(trace_median["time_s"], trace_median["output_cm"], "--", color="tab:red", label="filter, previous = median")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance (cm)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def first_person_views(rgb: np.ndarray, depth: np.ndarray, max_range: float):
    """The colour image (§4.3's state) beside the depth image (§4.2's) of one pose, as Figs. 35-36 show them.

    ``rgb``: (H, W, 3) uint8; ``depth``: (H, W) perspective range in m (near = bright)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 2.8))
    axes[0].imshow(rgb)
    axes[0].set_title("RGB camera (§4.3: 'the RGB image is the current state')")
    im = axes[1].imshow(depth, cmap="gray_r", vmin=0, vmax=max_range)
    axes[1].set_title("depth camera (§4.2, §6: the chapter's state)")
    fig.colorbar(im, ax=axes[1], label="range (m)", fraction=0.03)
    for ax in axes:
        ax.set_xticks([]), ax.set_yticks([])
    fig.tight_layout()
    return fig


def state_comparison(df: pd.DataFrame):
    """Mean distance flown per seed on the depth state and on the RGB state (:func:`~navlab.experiments.ch02.state_comparison`)."""
    fig, ax = plt.subplots(figsize=(4.5, 3))
    states = list(dict.fromkeys(df["state"]))
    for i, s in enumerate(states):
        v = df[df["state"] == s]["mean_distance_m"].to_numpy()
        ax.scatter(np.full(len(v), i), v, color="C0" if s == "depth" else "C3", zorder=3)
        ax.hlines(v.mean(), i - 0.25, i + 0.25, color="k")
    ax.set_xticks(range(len(states)), [f"{s} state" for s in states])
    ax.set_xlim(-0.6, len(states) - 0.4)
    ax.set_ylabel("mean distance before a collision (m)")
    ax.set_title("DQN on the depth vs the RGB state (one dot per seed)")
    fig.tight_layout()
    return fig
