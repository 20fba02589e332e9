"""Figures of ch05: the camera view, the rhomboid runs (Figs. 11-12), the λ frontier, convergence,
training curves (Fig. 10) and the classifier trade-off (Fig. 8)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from navlab.envs.servo import ServoParams, TrackingRun

__all__ = ["plot_camera_view", "plot_rhomboid", "plot_lambda_frontier", "plot_convergence", "plot_training",
           "plot_tradeoff", "moving_average"]


def plot_camera_view(corners_px: np.ndarray, desired_px: np.ndarray, params: ServoParams,
                     command: np.ndarray | None = None, ax: Any = None, title: str = "camera image"):
    """The image plane: the four projected corners (p0..p3), the desired ones, the error vector and
    (optionally) the commanded world velocity as an arrow (world x right, world y up in the image)."""
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.2, 4))
    cam = params.camera
    ax.set_xlim(0, cam.width)
    ax.set_ylim(cam.height, 0)
    ax.set_aspect("equal")
    c = np.asarray(corners_px)
    d = np.asarray(desired_px)
    ax.fill(*np.vstack([d, d[:1]]).T, fill=False, ec="tab:blue", lw=1.5, label="desired p0-p3")
    ax.fill(*np.vstack([c, c[:1]]).T, fill=False, ec="tab:cyan", lw=2, label="projected p0-p3")
    for k, (u, v) in enumerate(c):
        ax.annotate(f"p{k}", (u, v), fontsize=7, color="tab:cyan")
    ref, roi = d.mean(0), c.mean(0)
    ax.annotate("", xy=roi, xytext=ref, arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.5))
    ax.plot(*ref, "+", color="tab:blue", ms=12)
    if command is not None:
        a = np.asarray(command) * 200  # 0.5 m/s → 100 px
        ax.annotate("", xy=(ref[0] + a[0], ref[1] - a[1]), xytext=ref,
                    arrowprops=dict(arrowstyle="-|>", color="tab:green", lw=2))
        ax.plot([], [], color="tab:green", label="command (world)")
    ax.plot([], [], color="tab:red", label="error e")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=7)
    return fig if fig is not None else ax.figure


def plot_rhomboid(runs: Mapping[str, TrackingRun], params: ServoParams, member: int = 0):
    """Figs. 11-12: pixel error per axis, commands, and the paths of the vehicle and the target."""
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.6))
    t = None
    for name, run in runs.items():
        if t is None:
            t = np.arange(run.error_px.shape[0]) * params.dt
            axes[3].plot(run.target[:, member, 0], run.target[:, member, 1], "k--", lw=1, label="target")
        style = "-" if name == "classic" else ":"
        label = "classic λ=0.75" if name == "classic" else f"RL seed {name[2:]}"
        axes[0].plot(t, run.error_px[:, member, 0], style, lw=1, label=label)
        axes[1].plot(t, run.error_px[:, member, 1], style, lw=1, label=label)
        axes[2].plot(t, np.linalg.norm(run.commands[:, member], axis=1), style, lw=1, label=label)
        axes[3].plot(run.vehicle[:, member, 0], run.vehicle[:, member, 1], style, lw=1, label=label)
    for ax, lab in zip(axes[:3], ["e_x (px)", "e_y (px)", "|command| (m/s)"]):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(lab)
    axes[3].set_aspect("equal")
    axes[3].set_xlabel("x (m)")
    axes[3].set_ylabel("y (m)")
    axes[3].legend(fontsize=7)
    axes[0].legend(fontsize=7)
    fig.suptitle("Rhomboid run (ours): the target walks at 0.5 m/s and stops 5 s at each corner")
    fig.tight_layout()
    return fig


def plot_lambda_frontier(sweep: pd.DataFrame, rows: pd.DataFrame | None = None):
    """Classic IBVS over λ: error std (mean of both axes) against command roughness, RL seeds on top."""
    fig, ax = plt.subplots(figsize=(6, 4))
    s = sweep.sort_values("gain")
    y = 0.5 * (s.ex_std_px + s.ey_std_px)
    ax.plot(s.smoothness_mps_per_step, y, "o-", label="classic IBVS (λ grid)")
    for g, xx, yy in zip(s.gain, s.smoothness_mps_per_step, y):
        ax.annotate(f"{g:g}", (xx, yy), fontsize=7, xytext=(3, 3), textcoords="offset points")
    if rows is not None:
        rl = rows[rows.approach == "RL"].groupby("seed").mean(numeric_only=True)
        if len(rl):
            ax.plot(rl.smoothness_mps_per_step, 0.5 * (rl.ex_std_px + rl.ey_std_px), "r*", ms=12, label="RL (per seed)")
    ax.set_xlabel("mean |Δ command| per step (m/s)  ← smoother")
    ax.set_ylabel("error std, mean of x and y (px)  ← tighter")
    ax.set_title("Rhomboid: tracking error vs smoothness")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_convergence(conv: Mapping[str, np.ndarray], dt: float):
    """Mean error norm (log scale) from the validation starts, static target, no noise."""
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for name, e in conv.items():
        t = np.arange(len(e)) * dt
        ax.semilogy(t, np.maximum(e, 1e-6), "-" if name == "classic" else ":",
                    label="classic λ=0.75" if name == "classic" else f"RL seed {name[2:]}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mean |e| (px)")
    ax.set_title("Static bucket, noiseless: exponential convergence vs a learned bias")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def moving_average(x: Sequence[float], n: int = 100) -> np.ndarray:
    x = np.asarray(x, float)
    if len(x) == 0:
        return x
    n = max(1, min(n, len(x)))
    c = np.cumsum(np.insert(x, 0, 0.0))
    head = c[1:n] / np.arange(1, n)
    return np.concatenate([head, (c[n:] - c[:-n]) / n])


def plot_training(curves: Mapping[int, Sequence[Sequence[float]]], window: int = 100,
                  zero_shift: float | None = None):
    """Fig. 10: episode return and the critic's summed Q per episode, moving average of ``window`` episodes.

    ``zero_shift`` (the mean ``shaping_0`` of the start distribution,
    :func:`navlab.experiments.ch05.reset_shaping_stats`) adds each seed's return curve moved by it, dashed: the
    expected curve under ``first_shaping="zero"`` (the curves are recorded under ``"reset_state"``; the two differ
    only in each episode's first reward, by its ``shaping_0``, and the record keeps no per-episode start, so only
    the mean shift can be drawn).
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for seed, curve in curves.items():
        arr = np.asarray(curve, float)
        if arr.size == 0:
            continue
        ep = np.arange(1, len(arr) + 1)
        line, = axes[0].plot(ep, moving_average(arr[:, 1], window), label=f"seed {seed}")
        if zero_shift is not None:
            axes[0].plot(ep, moving_average(arr[:, 1], window) + zero_shift, ls="--", color=line.get_color(),
                         label=f"seed {seed}, shaping₋₁ = 0 (expected)")
        axes[1].plot(ep, moving_average(arr[:, 3], window), label=f"seed {seed}")
    if zero_shift is not None:
        axes[0].axhline(0.0, color="0.5", lw=0.8)
    axes[0].set_ylabel("episode return")
    axes[1].set_ylabel("accumulated Q per episode")
    for ax in axes:
        ax.set_xlabel("episode")
        ax.legend(fontsize=8)
    fig.suptitle(f"RL-IBVS training (ours), moving average of {window} episodes")
    fig.tight_layout()
    return fig


def plot_tradeoff(ours: pd.DataFrame, paper: pd.DataFrame | None = None):
    """Fig. 8: mean F1 against ms per image, ours (this machine) and the paper's (UAV computer)."""
    fig, axes = plt.subplots(1, 2 if paper is not None else 1, figsize=(11 if paper is not None else 5.5, 4))
    axes = np.atleast_1d(axes)
    for ax, tab, title in zip(axes, [ours, paper], ["ours (this machine)", "paper (Table 4, UAV computer)"]):
        if tab is None:
            continue
        f1 = tab[["f1_c1", "f1_c2"]].mean(axis=1)
        t = tab["ms_per_image"] if "ms_per_image" in tab else tab["test_ms_per_image"]
        ax.scatter(t, f1)
        for name, xx, yy in zip(tab["classifier"], t, f1):
            ax.annotate(name, (xx, yy), fontsize=8, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("ms per image")
        ax.set_ylabel("test F1 (mean of both classes)")
        ax.set_title(title)
    fig.tight_layout()
    return fig
