"""Drawing grid worlds, paths, Q-tables and learning curves (chapter 01)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from navlab.plotting import figure_to_rgb  # noqa: F401  (re-exported: GridWorld.render uses it)

if TYPE_CHECKING:
    import pandas as pd

    from navlab.envs.gridworld import GridWorld

# free, obstacle, cliff, start, goal
_KIND_CODE = {".": 0, "#": 1, "C": 2, "S": 3, "G": 4}
_KIND_CMAP = ListedColormap(["#f7f7f7", "#6b6b6b", "#1c1c1c", "#9ecae1", "#a1d99b"])
_ARROWS = {0: (0, -0.32), 1: (0, 0.32), 2: (-0.32, 0), 3: (0.32, 0)}  # (dx, dy) in plot coords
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
        scale = 0.42 if max(env.n_rows, env.n_cols) > 10 else 0.7
        fig, ax = plt.subplots(figsize=(max(3.0, env.n_cols * scale), max(2.4, env.n_rows * scale)))
    else:
        fig = ax.figure
    codes = np.array([[_KIND_CODE[ch] for ch in row] for row in env.rows])
    ax.imshow(codes, cmap=_KIND_CMAP, vmin=0, vmax=4, interpolation="nearest")
    if q is not None:
        value = q.max(axis=1).reshape(env.n_rows, env.n_cols).astype(float)
        walkable = np.isin(codes, (0, 3))
        shown = np.where(walkable, value, np.nan)
        im = ax.imshow(shown, cmap="viridis", alpha=0.75, interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="max_a Q(s, a)")
        greedy = q.argmax(axis=1)
        visited = np.abs(q).sum(axis=1) > 0
        for s in range(env.n_states):
            r, c = env.cell_of(s)
            if walkable[r, c] and visited[s]:
                dx, dy = _ARROWS[int(greedy[s])]
                ax.arrow(c - dx / 2, r - dy / 2, dx, dy, head_width=0.18, head_length=0.12,
                         length_includes_head=True, color="white", lw=0.6)
    offsets = np.linspace(-0.15, 0.15, len(paths)) if paths and len(paths) > 1 else [0.0]
    for (label, cells), off in zip((paths or {}).items(), offsets):
        # offset each path a little so that overlapping paths stay visible
        reached = bool(cells) and tuple(cells[-1]) == tuple(env.goal)
        text = f"{label}: {len(cells) - 1} steps" if reached else f"{label}: misses the goal"
        _draw_path(ax, cells, color=ALGO_COLORS.get(label, None), label=text, offset=off)
    if path is not None:
        _draw_path(ax, path, color="#d62728", label=None)
    if agent is not None:
        ax.plot(agent[1], agent[0], "o", color="#ff7f0e", ms=9, mec="k")
    for ch, text in (("S", "S"), ("G", "G")):
        cell = env.start if ch == "S" else env.goal
        ax.text(cell[1], cell[0], text, ha="center", va="center", fontsize=9, weight="bold")
    ax.set_xticks(np.arange(-0.5, env.n_cols, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, env.n_rows, 1), minor=True)
    ax.grid(which="minor", color="#cccccc", lw=0.4)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    if paths:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=len(paths), fontsize=8, frameon=False)
    ax.set_title(title or env.name)
    return fig


def _draw_path(ax, cells: Sequence[tuple[int, int]], color=None, label=None, offset: float = 0.0) -> None:
    if not cells:
        ax.plot([], [], "-", color=color, label=label)
        return
    # split at jumps (cliff -> start) so the line does not cross the map
    segments, current = [], [cells[0]]
    for a, b in zip(cells, cells[1:]):
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) > 1:
            segments.append(current)
            current = []
        current.append(b)
    segments.append(current)
    for i, seg in enumerate(segments):
        arr = np.array(seg, dtype=float) + offset
        ax.plot(arr[:, 1], arr[:, 0], "-", color=color, lw=2.2, alpha=0.9,
                label=label if i == 0 else None)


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
