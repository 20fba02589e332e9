"""The study's WAM-V collision-avoidance simulator (pymunk physics, Eq. 1 thrust allocation: QP or SLSQP).

Public API::

    from navlab.envs.usv import USVEnv, USVParams, RewardConfig, reward_terms
    env = USVEnv(USVParams(scenario="CA1", reward=RewardConfig.from_name("C_2_1")))
"""

from navlab.envs.usv.allocation import (ALLOCATION_MODES, AllocationParams, QPAllocator, ThrustAllocator,
                                        ThrusterLayout, allocation_cost, make_allocator)
from navlab.envs.usv.disturbances import Disturbance, DisturbanceParams
from navlab.envs.usv.env import HullParams, USVEnv, USVParams
from navlab.envs.usv.reward import (
    GAMMA_OA_GRID,
    GAMMA_TC_GRID,
    OUTCOMES,
    RewardConfig,
    RewardConfigError,
    RewardTerms,
    grid_names,
    reward_terms,
)
from navlab.envs.usv.scenarios import SCENARIOS, ScenarioConfig, buoy_positions, sample_layout, scenario_config

__all__ = [
    "ALLOCATION_MODES", "AllocationParams", "QPAllocator", "ThrustAllocator", "ThrusterLayout", "allocation_cost",
    "make_allocator", "Disturbance", "DisturbanceParams",
    "HullParams", "USVEnv", "USVParams", "GAMMA_OA_GRID", "GAMMA_TC_GRID", "OUTCOMES", "RewardConfig",
    "RewardConfigError", "RewardTerms", "grid_names", "reward_terms", "SCENARIOS", "ScenarioConfig",
    "buoy_positions", "sample_layout", "scenario_config",
]
