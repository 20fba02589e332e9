"""Figures. Everything draws with matplotlib's Agg backend; nothing needs a display.

``plotting`` depends on ``envs`` (each env draws its own ``render()`` frame in the envs layer and
the chapter figures reuse those drawings), never the reverse; see ``shared/architecture.md``.
"""

from navlab.envs._render import figure_to_rgb

__all__ = ["figure_to_rgb"]
