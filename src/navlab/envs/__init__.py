"""Lightweight simulators, one per study, all with the Gymnasium API."""

from navlab.envs.connectivity_city import ConnectivityCity
from navlab.envs.gridworld import GridRewards, GridWorld, MapError
from navlab.envs.usv import USVEnv, USVParams

__all__ = ["ConnectivityCity", "GridRewards", "GridWorld", "MapError", "USVEnv", "USVParams"]
