"""Turning a matplotlib figure into the ``(H, W, 3)`` uint8 frame that ``render()`` returns.

The envs draw their own frames (``render_mode="rgb_array"``) on bare ``matplotlib.figure.Figure``
objects, so rendering never touches pyplot's global state and ``navlab.envs`` never imports
``navlab.plotting`` (figures depend on envs, not the reverse; see ``shared/architecture.md``).
Matplotlib is imported only when a frame is drawn.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np


def new_figure(figsize: tuple[float, float] = (5.0, 5.0), dpi: float = 80) -> Any:
    """A bare (pyplot-free) ``matplotlib.figure.Figure`` to draw one frame on."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=dpi)


def figure_to_rgb(fig: Any) -> np.ndarray:
    """Render a matplotlib figure to an ``(H, W, 3)`` uint8 array and close it.

    Works for pyplot figures and for bare ``matplotlib.figure.Figure`` objects.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:  # a pyplot figure must be closed; for a bare Figure this is a no-op
        pyplot.close(fig)
    return rgb
