"""Order-invariant obstacle-set features extractor for SB3 (the paper's "two-layer CNN" per obstacle set).

Each obstacle set (dynamic ``N_d × 8``, static ``N_s × 7``) goes through two 1×1 convolutions over the
obstacle axis (a shared two-layer network per row: the paper's "two-layer convolutional neural network"),
then a max over the rows that hold an obstacle (all-zero rows are padding and masked out), giving 16 and 32
features. The max makes the result independent of the rows' order; an empty set gives zeros. The self
state (6) and the LiDAR (32) pass through, so the features are ``6 + 32 + 16 + 32 = 86`` numbers.
"""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from navlab.agents.safersac.observation import ObsLayout

__all__ = ["ObstacleSetExtractor", "SetEncoder"]


class SetEncoder(nn.Module):
    """Two 1×1 convolutions (ReLU) over the rows of a set, masked max over rows.

    A 1×1 convolution over the obstacle axis is a linear layer applied to every row with shared weights;
    we write it as ``nn.Linear`` on the last axis (the same function, faster on a CPU).
    """

    def __init__(self, in_features: int, out_features: int, hidden: int = 32):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_features, hidden), nn.ReLU(), nn.Linear(hidden, out_features), nn.ReLU())

    def forward(self, rows: th.Tensor) -> th.Tensor:  # rows: (B, N, F)
        mask = (rows.abs().sum(dim=-1, keepdim=True) > 0).float()  # (B, N, 1)
        h = self.net(rows)  # (B, N, out) >= 0
        return (h * mask).max(dim=1).values  # padding rows contribute 0; empty set -> 0


class ObstacleSetExtractor(BaseFeaturesExtractor):
    """SB3 features extractor for :class:`~.observation.ObsLayout` observations (flat Box)."""

    def __init__(self, observation_space: spaces.Box, n_dynamic: int = 5, n_static: int = 10,
                 dyn_out: int = 16, stat_out: int = 32):
        self.layout = ObsLayout(n_dynamic=n_dynamic, n_static=n_static)
        if observation_space.shape != (self.layout.size,):
            raise ValueError(f"ObstacleSetExtractor expects a flat observation of {self.layout.size} numbers "
                             f"(layout {self.layout}), got shape {observation_space.shape}")
        super().__init__(observation_space, features_dim=self.layout.lidar_slice[1] + dyn_out + stat_out)
        self.dyn = SetEncoder(self.layout.dyn_features, dyn_out)
        self.stat = SetEncoder(self.layout.stat_features, stat_out)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        L = self.layout
        head = obs[:, : L.lidar_slice[1]]
        dyn = obs[:, L.dyn_slice[0]:L.dyn_slice[1]].reshape(-1, L.n_dynamic, L.dyn_features)
        stat = obs[:, L.stat_slice[0]:L.stat_slice[1]].reshape(-1, L.n_static, L.stat_features)
        return th.cat([head, self.dyn(dyn), self.stat(stat)], dim=1)
