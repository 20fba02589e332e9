"""How a :class:`~navlab.envs.gridworld.GridWorld` draws itself (its ``render()`` frame).

Matplotlib only, on the axes given; no pyplot state. ``navlab.plotting.ch01`` builds the
chapter's figures on top of :func:`draw_grid` (figures depend on envs, not the reverse).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np
from matplotlib.colors import ListedColormap

from navlab.envs._render import figure_to_rgb, new_figure

if TYPE_CHECKING:
    from navlab.envs.gridworld import GridWorld

# free, obstacle, cliff, start, goal
KIND_CODE = {".": 0, "#": 1, "C": 2, "S": 3, "G": 4}
KIND_CMAP = ListedColormap(["#f7f7f7", "#6b6b6b", "#1c1c1c", "#9ecae1", "#a1d99b"])
ARROWS = {0: (0, -0.32), 1: (0, 0.32), 2: (-0.32, 0), 3: (0.32, 0)}  # (dx, dy) in plot coords


def grid_figsize(env: "GridWorld") -> tuple[float, float]:
    """The figure size (inches) used for one map."""
    scale = 0.42 if max(env.n_rows, env.n_cols) > 10 else 0.7
    return (max(3.0, env.n_cols * scale), max(2.4, env.n_rows * scale))


def draw_grid(
    ax,
    env: "GridWorld",
    path: Sequence[tuple[int, int]] | None = None,
    agent: tuple[int, int] | None = None,
    q: np.ndarray | None = None,
    title: str | None = None,
):
    """Draw the map on ``ax``; optionally a path, the agent and a Q-table overlay.

    Args:
        env: the grid world.
        path: cells ``(row, col)`` to join with a red line (split at cliff jumps).
        agent: the agent's cell, drawn as an orange dot.
        q: an ``(n_states, 4)`` Q-table; walkable cells are coloured by ``max_a Q`` and carry the
            greedy action as an arrow (as in the paper's Figs. 27 and 30).
        title: the axes title (default: the map's name).
    """
    fig = ax.figure
    codes = np.array([[KIND_CODE[ch] for ch in row] for row in env.rows])
    ax.imshow(codes, cmap=KIND_CMAP, vmin=0, vmax=4, interpolation="nearest")
    if q is not None:
        q = np.asarray(q, dtype=float)
        if q.shape != (env.n_states, 4):
            raise ValueError(f"q must be an (n_states, 4) = ({env.n_states}, 4) table, got shape {q.shape}")
        value = q.max(axis=1).reshape(env.n_rows, env.n_cols)
        walkable = np.isin(codes, (0, 3))
        shown = np.where(walkable, value, np.nan)
        im = ax.imshow(shown, cmap="viridis", alpha=0.75, interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="max_a Q(s, a)")
        greedy = q.argmax(axis=1)
        visited = np.abs(q).sum(axis=1) > 0
        for s in range(env.n_states):
            r, c = env.cell_of(s)
            if walkable[r, c] and visited[s]:
                dx, dy = ARROWS[int(greedy[s])]
                ax.arrow(c - dx / 2, r - dy / 2, dx, dy, head_width=0.18, head_length=0.12,
                         length_includes_head=True, color="white", lw=0.6)
    if path is not None:
        draw_path(ax, path, color="#d62728", label=None)
    if agent is not None:
        ax.plot(agent[1], agent[0], "o", color="#ff7f0e", ms=9, mec="k")
    for cell, text in ((env.start, "S"), (env.goal, "G")):
        ax.text(cell[1], cell[0], text, ha="center", va="center", fontsize=9, weight="bold")
    ax.set_xticks(np.arange(-0.5, env.n_cols, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, env.n_rows, 1), minor=True)
    ax.grid(which="minor", color="#cccccc", lw=0.4)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_title(title or env.name)
    return ax


def draw_path(ax, cells: Sequence[tuple[int, int]], color=None, label=None, offset: float = 0.0) -> None:
    """Join ``cells`` with a line, split where the path jumps (cliff -> start)."""
    if not cells:
        ax.plot([], [], "-", color=color, label=label)
        return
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


def render_frame(env: "GridWorld") -> np.ndarray:
    """The ``(H, W, 3)`` uint8 frame of ``env.render()``."""
    fig = new_figure(grid_figsize(env), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    draw_grid(ax, env, path=env.path if env.render_path else None, agent=env.agent_cell, q=env.render_q)
    return figure_to_rgb(fig)
