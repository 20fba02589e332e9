"""How a :class:`~navlab.envs.connectivity_city.ConnectivityCity` draws itself (its ``render()``
frame): the SINR heat map, buildings, BSs, starts, goal region and paths.

Matplotlib only, on the axes given; no pyplot state. ``navlab.plotting.ch03`` builds the chapter's
figures on top of :func:`draw_scene` (figures depend on envs, not the reverse).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import numpy as np

from navlab.envs._render import figure_to_rgb, new_figure
from navlab.envs.connectivity_city import GOAL, GOAL_RADIUS, START_POINTS
from navlab.envs.radio import Scene, heatmap

if TYPE_CHECKING:
    from navlab.envs.connectivity_city import ConnectivityCity

ALGO_COLORS = {"DQN": "tab:red", "A2C": "tab:cyan", "UAV": "white"}


def draw_scene(ax, scene: Scene, heat: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
               paths: Mapping[str, np.ndarray] | None = None, colorbar: bool = True,
               vmin: float = 0.0, vmax: float = 35.0, title: str | None = None, goal_shape: str = "box"):
    """Draw the SINR heat map (dB; colours span [vmin, vmax], default the reward's [0, 35] dB),
    buildings (red: taller than the UAV, orange: flown over), BSs (white triangles), starts, the goal
    region (``goal_shape`` "box" or "disc") and ``paths`` (name -> (T, 2) positions in m) on ``ax``.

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
    if goal_shape == "disc":
        ax.add_patch(mpatches.Circle(GOAL, GOAL_RADIUS, fill=False, ec="yellow", lw=2, ls="--"))
    else:
        ax.add_patch(mpatches.Rectangle((GOAL[0] - GOAL_RADIUS, GOAL[1] - GOAL_RADIUS), 2 * GOAL_RADIUS,
                                        2 * GOAL_RADIUS, fill=False, ec="yellow", lw=2, ls="--", clip_on=True))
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


def render_frame(env: "ConnectivityCity") -> np.ndarray:
    """The ``(H, W, 3)`` uint8 frame of ``env.render()``: the scene and the UAV's path so far
    (before the first ``reset()``, the scene alone)."""
    fig = new_figure((5, 5), dpi=80)
    ax = fig.add_subplot(1, 1, 1)
    draw_scene(ax, env.scene, heat=env.heat(), paths={"UAV": np.asarray(env.path).reshape(-1, 2)}, colorbar=False,
               goal_shape=env.config.goal_shape)
    return figure_to_rgb(fig)
