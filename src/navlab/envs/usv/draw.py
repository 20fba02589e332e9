"""How a :class:`~navlab.envs.usv.USVEnv` draws itself (its ``render()`` frame): workspace,
buoys, the other vessels' tracks and the WAM-V path coloured by per-step reward.

Matplotlib only, on the axes given; no pyplot state. ``navlab.plotting.ch04`` builds the chapter's
figures on top of :func:`draw_episode` (figures depend on envs, not the reverse).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import TwoSlopeNorm

from navlab.envs._render import figure_to_rgb, new_figure

if TYPE_CHECKING:
    from navlab.envs.usv.env import USVEnv


def draw_episode(ax, rec: dict, show_colorbar: bool = False):
    """Draw one episode record (:meth:`USVEnv.episode_record`) on ``ax``: workspace, buoys,
    other vessels' tracks (grey, light = early), the WAM-V path coloured by per-step reward
    (blue positive, red negative), start and target. Returns the path's ``LineCollection``
    (``None`` before the first step)."""
    R = rec["workspace_radius"]
    ax.add_patch(circle((0, 0), R, fill=False, ls="--", color="0.6"))
    path, rewards = np.asarray(rec["path"]), np.asarray(rec["rewards"])
    opath = np.asarray(rec["obstacle_path"])
    nb = rec["n_buoys"]
    if opath.ndim == 3 and opath.shape[1]:
        for j in range(nb):
            ax.add_patch(circle(opath[0, j], rec["buoy_radius"] * 2, color="orange"))
        for j in range(nb, opath.shape[1]):
            tr = opath[:, j, :]
            ax.scatter(tr[:, 0], tr[:, 1], c=np.linspace(0.85, 0.3, len(tr)), cmap="gray", vmin=0, vmax=1, s=4)
    lc = None
    if len(path) > 1 and len(rewards):
        segs = np.stack([path[:-1], path[1:]], axis=1)
        vmax = max(float(np.max(np.abs(rewards[:-1]))) if len(rewards) > 1 else 0.1, 1e-3)
        lc = LineCollection(segs, cmap="coolwarm_r", norm=TwoSlopeNorm(0.0, -vmax, vmax), linewidth=2)
        lc.set_array(np.asarray(rewards[: len(segs)]))
        ax.add_collection(lc)
    ax.plot(*rec["start"], "ks", ms=5)
    ax.add_patch(circle(rec["target"], rec["target_radius"], fill=False, color="green"))
    ax.plot(*rec["target"], "g*", ms=10)
    lim = min(R, 110.0) if rec["scenario"] != "CA3" else 150.0
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if show_colorbar and lc is not None:
        ax.figure.colorbar(lc, ax=ax, label="reward per step")
    return lc


def circle(c, r, **kw):
    """A matplotlib ``Circle`` patch at ``c`` (m) of radius ``r`` (m)."""
    from matplotlib.patches import Circle

    return Circle(tuple(c), r, **kw)


def render_frame(env: "USVEnv") -> np.ndarray:
    """The ``(H, W, 3)`` uint8 frame of ``env.render()``."""
    fig = new_figure((5, 5), dpi=80)
    ax = fig.add_subplot(111)
    draw_episode(ax, env.episode_record(), show_colorbar=True)
    last = env.rewards[-1] if env.rewards else 0.0
    ax.set_title(f"{env.cfg.name}  t = {env.steps} s  reward {last:+.3f}  return {sum(env.rewards):+.2f}", fontsize=9)
    fig.tight_layout()
    return figure_to_rgb(fig)
