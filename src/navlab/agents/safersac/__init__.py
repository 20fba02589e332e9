"""SaferSAC (study 000): adaptive action space (AASP), four-buffer prioritized replay (FPER), SAC subclass.

Public API: :func:`adaptive_bounds` (Eqs. 6-9), :func:`map_action`/:func:`ray_map` (Eq. 10),
:class:`FPERReplayBuffer`, :class:`PERReplayBuffer`, :class:`SaferSAC` with :class:`AASPConfig`,
:class:`ObstacleSetExtractor`, :class:`SaferSACObservation` (perception → the paper's state vector).
"""

from navlab.agents.safersac.aasp import (AASPInfeasibleError, AASPSolution, adaptive_bounds, adaptive_bounds_batch,
                                         map_action, ray_map, solve_aasp, zone_statistics)
from navlab.agents.safersac.fper import FPERReplayBuffer, PERReplayBuffer
from navlab.agents.safersac.algorithm import AASPConfig, LossRecorder, SaferSAC
from navlab.agents.safersac.observation import ObsLayout, SaferSACObservation
from navlab.agents.safersac.extractor import ObstacleSetExtractor

__all__ = [
    "AASPInfeasibleError", "AASPSolution", "adaptive_bounds", "adaptive_bounds_batch", "map_action", "ray_map",
    "solve_aasp", "zone_statistics", "FPERReplayBuffer", "PERReplayBuffer", "AASPConfig", "LossRecorder", "SaferSAC",
    "ObsLayout", "SaferSACObservation", "ObstacleSetExtractor",
]
