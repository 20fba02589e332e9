"""Figures. Everything draws with matplotlib's Agg backend; nothing needs a display."""

import numpy as np


def figure_to_rgb(fig) -> np.ndarray:
    """Render a matplotlib figure to an ``(H, W, 3)`` uint8 array and close it.

    Works for pyplot figures and for bare ``matplotlib.figure.Figure`` objects (which the envs'
    ``render()`` use so that rendering never touches pyplot's global state).
    """
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)  # a no-op for figures pyplot does not manage
    return rgb
