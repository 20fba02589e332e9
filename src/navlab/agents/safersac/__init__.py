"""SaferSAC (study 000): adaptive action space (AASP), four-buffer prioritized replay (FPER), SAC subclass.

Public API: :func:`adaptive_bounds` (Eqs. 6-9), :func:`map_action`/:func:`ray_map` (Eq. 10),
:class:`FPERReplayBuffer`, :class:`PERReplayBuffer`, :class:`SaferSAC`, :class:`ObstacleSetExtractor`.
"""

from navlab.agents.safersac.aasp import (AASPInfeasibleError, AASPSolution, adaptive_bounds, adaptive_bounds_batch,
                                         map_action, ray_map, solve_aasp, zone_statistics)

__all__ = [
    "AASPInfeasibleError", "AASPSolution", "adaptive_bounds", "adaptive_bounds_batch", "map_action", "ray_map",
    "solve_aasp", "zone_statistics",
]
