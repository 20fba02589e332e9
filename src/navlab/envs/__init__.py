"""Lightweight simulators, one per study, all with the Gymnasium API."""

from navlab.envs.gridworld import GridRewards, GridWorld, MapError

__all__ = ["GridRewards", "GridWorld", "MapError"]
