"""Figures of chapter 01: grid worlds with paths and Q-tables, learning curves.

(This module was ``navlab.plotting.gridworld``; it is named by its chapter like the others.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

# No matplotlib.use() here: choosing a backend at import switched notebook 01 from `%matplotlib inline` to Agg,
# so its figures never showed in JupyterLab (found by tests/deploy). Headless runs pick Agg by themselves.
import matplotlib.pyplot as plt
import numpy as np

from navlab.envs._render import figure_to_rgb  # noqa: F401  (re-exported for old callers)
from navlab.envs.gridworld_draw import draw_grid, draw_path, grid_figsize

if TYPE_CHECKING:
    import pandas as pd

    from navlab.envs.gridworld import GridWorld

ALGO_COLORS = {"q_learning": "#d62728", "sarsa": "#1f77b4", "bfs": "#2ca02c"}


def plot_grid(
    env: "GridWorld",
    path: Sequence[tuple[int, int]] | None = None,
    agent: tuple[int, int] | None = None,
    q: np.ndarray | None = None,
    paths: Mapping[str, Sequence[tuple[int, int]]] | None = None,
    ax=None,
    title: str | None = None,
):
    """Draw the map; optionally a path, the agent, a Q-table overlay and several labelled paths.

    The map, ``path``, ``agent`` and ``q`` are drawn by the env's own
    :func:`navlab.envs.gridworld_draw.draw_grid` (the same drawing as ``GridWorld.render()``).

    Args:
        env: the grid world.
        path: cells ``(row, col)`` to join with a line.
        agent: the agent's cell, drawn as a dot.
        q: an ``(n_states, 4)`` Q-table; cells are coloured by ``max_a Q`` and carry the greedy
            action as an arrow (as in the paper's Figs. 27 and 30).
        paths: ``label -> cells``, each drawn in its own colour (``q_learning``, ``sarsa``, ``bfs``).
        ax: axes to draw on (a new figure when ``None``).
    Returns:
        The figure.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=grid_figsize(env))
    else:
        fig = ax.figure
    draw_grid(ax, env, path=None, agent=None, q=q, title=title)
    offsets = np.linspace(-0.15, 0.15, len(paths)) if paths and len(paths) > 1 else [0.0]
    for (label, cells), off in zip((paths or {}).items(), offsets):
        # offset each path a little so that overlapping paths stay visible
        reached = bool(cells) and tuple(cells[-1]) == tuple(env.goal)
        text = f"{label}: {len(cells) - 1} steps" if reached else f"{label}: misses the goal"
        draw_path(ax, cells, color=ALGO_COLORS.get(label, None), label=text, offset=off)
    if path is not None:
        draw_path(ax, path, color="#d62728", label=None)
    if agent is not None:
        ax.plot(agent[1], agent[0], "o", color="#ff7f0e", ms=9, mec="k")
    if paths:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=len(paths), fontsize=8, frameon=False)
    return fig


def plot_learning_curves(histories: Mapping[str, Sequence["pd.DataFrame"]], title: str = "", window: int = 10):
    """Return and steps per episode, mean over seeds with a min–max band (cf. Figs. 26 and 29).

    Args:
        histories: algorithm name → one history frame per seed (columns ``return``, ``steps``).
        window: moving-average window applied to each seed's curve before averaging.
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    for algo, runs in histories.items():
        for ax, col in zip(axes, ("return", "steps")):
            curves = np.array([_smooth(h[col].to_numpy(float), window) for h in runs])
            x = np.arange(1, curves.shape[1] + 1)
            color = ALGO_COLORS.get(algo)
            ax.plot(x, curves.mean(axis=0), color=color, label=f"{algo} (mean of {len(runs)} seeds)")
            ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=color, alpha=0.18, lw=0)
    axes[0].set_ylabel("return per episode")
    axes[1].set_ylabel("steps per episode")
    for ax in axes:
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title + f"  (moving average over {window} episodes; band: min–max over seeds)", fontsize=10)
    fig.tight_layout()
    return fig


def _smooth(y: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(y) < window:
        return y
    kernel = np.ones(window) / window
    head = np.cumsum(y[: window - 1]) / np.arange(1, window)
    return np.concatenate([head, np.convolve(y, kernel, mode="valid")])


def plot_values_beside_cliff(env: "GridWorld", values: "pd.DataFrame", title: str = ""):
    """Left: the map with the greedy paths of q_* (Q-learning) and of the best ε-greedy policy
    (SARSA). Right: the state value max_a q(s, ·) of each column, one line per row above the
    cliff (solid: the row right beside it), for both. ``values`` from
    :func:`navlab.experiments.ch01.values_beside_cliff`."""
    fig, (ax_map, ax_v) = plt.subplots(1, 2, figsize=(12, 3.8), gridspec_kw={"width_ratios": [1, 1.3]})
    paths = values.attrs.get("paths", {})
    lengths = ", ".join(f"{a} {len(p) - 1}" for a, p in paths.items())
    plot_grid(env, paths=paths, ax=ax_map, title=f"greedy paths ({lengths} steps)")
    rows = sorted(values["row"].unique())
    for algo in ("q_learning", "sarsa"):
        for r in rows:
            sub = values[values["row"] == r]
            beside = r == rows[-1]
            ax_v.plot(sub["col"], sub[algo], color=ALGO_COLORS[algo], ls="-" if beside else ":",
                      lw=2 if beside else 1, marker="o" if beside else None, ms=3,
                      label=f"{algo}, row {r}" + (" (beside the cliff)" if beside else ""))
    ax_v.set_xlabel("column")
    ax_v.set_ylabel("value max_a q(s, a)")
    ax_v.grid(alpha=0.3)
    ax_v.legend(fontsize=7, ncol=2)
    ax_v.set_title(title or f"exact values at ε = {values.attrs.get('epsilon', float('nan')):g}", fontsize=10)
    fig.tight_layout()
    return fig


def clip_return_axis(fig, after_episode: int = 50, margin: float = 0.1):
    """Zoom the return axis of a :func:`plot_learning_curves` figure (its first axes) onto the
    curves after ``after_episode`` episodes, so that the gap between the algorithms — a few units
    per episode on the cliff world, against early returns of −1000 — is visible. Returns ``fig``;
    the title says the axis is clipped."""
    ax = fig.axes[0]
    ys = [np.asarray(line.get_ydata(), float)[int(after_episode):] for line in ax.get_lines()]
    ys = [y for y in ys if y.size]
    if not ys:
        return fig
    lo, hi = min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)
    pad = margin * max(hi - lo, 1.0)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_title(f"return axis clipped to episodes > {after_episode}", fontsize=8)
    return fig
