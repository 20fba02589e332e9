"""Old name of :mod:`navlab.plotting.ch01` (kept so that imports not yet updated keep working).

Import from ``navlab.plotting.ch01``; this alias goes once ``experiments/ch01.py`` and
``widgets/ch01.py`` import the new name.
"""

from navlab.plotting.ch01 import ALGO_COLORS, figure_to_rgb, plot_grid, plot_learning_curves  # noqa: F401

__all__ = ["ALGO_COLORS", "figure_to_rgb", "plot_grid", "plot_learning_curves"]
