"""Chapter 02's DQN: the small depth CNN, the SB3 model of a config, and its loss on a fixed replay batch.

The network: SB3's ``CnnPolicy`` with a small three-layer CNN (:class:`SmallDepthCNN`, 16-32-32 filters, 64
features) instead of NatureCNN, so that an agent file is ~0.5 MB rather than ~1.8 MB; the paper's own network
(Fig. 22, 227 × 227 × 3 input) is not specified further.

The loss helpers (:func:`replay_batch`, :func:`td_loss`, :func:`sb3_loss_on_batch`) check the notebook's
exercise against SB3 and give the training history (:func:`history_callback`: TD loss and mean max Q every
``log_every`` steps, Figs. 33-34).

Agent files name the feature extractor by its import path: the shipped agents say
``navlab.experiments.ch02.SmallDepthCNN`` (the class lived there before this module), which
:mod:`navlab.experiments.ch02` re-exports, so both paths load the same class.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from navlab.experiments.ch02_config import Ch02Config, as_config

__all__ = ["SmallDepthCNN", "build_model", "replay_batch", "td_loss", "sb3_loss_on_batch", "history_callback"]


class SmallDepthCNN(BaseFeaturesExtractor):
    """Three conv layers (16, 32, 32 filters; kernels 8/4/3 and strides 4/2/1 as in NatureCNN) and
    a linear layer to ``features_dim`` features. Input (1, H, W) uint8, scaled to [0, 1] by SB3."""

    def __init__(self, observation_space, features_dim: int = 64):
        super().__init__(observation_space, features_dim)
        n_in = observation_space.shape[0]
        self.cnn = nn.Sequential(
            nn.Conv2d(n_in, 16, 8, stride=4), nn.ReLU(),
            nn.Conv2d(16, 32, 4, stride=2), nn.ReLU(),
            nn.Conv2d(32, 32, 3, stride=1), nn.ReLU(), nn.Flatten())
        with torch.no_grad():
            n_flat = self.cnn(torch.as_tensor(observation_space.sample()[None]).float()).shape[1]
        self.linear = nn.Sequential(nn.Linear(n_flat, features_dim), nn.ReLU())

    def forward(self, obs):
        return self.linear(self.cnn(obs))


def build_model(env: Any, cfg: Ch02Config | str | None, seed: int, learning_rate: float | None = None):
    """An SB3 DQN with the config's settings (one torch thread).

    ``cfg``: a :class:`~navlab.experiments.ch02_config.Ch02Config`, or a budget name (the exercises and
    ``benchmarks/bench_ch02.py`` call it so)."""
    from stable_baselines3 import DQN

    torch.set_num_threads(1)
    c = as_config(cfg)
    return DQN(
        "CnnPolicy", env,
        learning_rate=c.learning_rate if learning_rate is None else learning_rate,
        buffer_size=c.buffer_size, learning_starts=c.learning_starts,
        batch_size=c.batch_size, gamma=c.gamma, train_freq=c.train_freq,
        target_update_interval=c.target_update_interval,
        exploration_fraction=c.exploration_fraction, exploration_final_eps=c.exploration_final_eps,
        optimize_memory_usage=c.optimize_memory,
        replay_buffer_kwargs=dict(handle_timeout_termination=False) if c.optimize_memory else None,
        policy_kwargs=dict(features_extractor_class=SmallDepthCNN, features_extractor_kwargs=dict(features_dim=64)),
        seed=seed, device="cpu", verbose=0,
    )


# ----------------------------------------------------------------------------------------------
# the DQN loss (the notebook's exercise is checked against SB3 with these)
def replay_batch(model: Any, batch_size: int, seed: int = 0):
    """A fixed batch from the model's replay buffer (the same ``seed`` gives the same batch).

    Returns SB3's ``ReplayBufferSamples`` of ``batch_size`` rows (observations (B, 1, H, W) uint8 tensors,
    actions (B, 1), rewards and dones (B, 1)), read through
    :func:`navlab.agents.sb3.internals.replay_samples` (SB3 has no public call for given rows)."""
    from navlab.agents.sb3.internals import replay_samples

    buf = model.replay_buffer
    n = buf.size()
    if n == 0:
        raise ValueError("the replay buffer is empty: collect some steps first (model.learn)")
    idx = np.random.default_rng(seed).integers(0, n, size=batch_size)
    state = torch.random.get_rng_state()
    try:
        return replay_samples(buf, idx, model)
    finally:
        torch.random.set_rng_state(state)


def td_loss(model: Any, batch: Any) -> tuple[float, float]:
    """SB3 DQN's loss on ``batch`` computed step by step (Algorithm 3, Eq. 3):

    ``y = r + γ·(1 − done)·max_a' Q_target(s', a')``, loss = Huber(Q(s, a) − y) (SB3 uses the
    smooth-L1 loss, i.e. Huber with δ = 1, where the paper writes the square error). Also returns
    the batch's mean ``max_a Q(s, a)`` (Fig. 34's quantity).
    """
    import torch.nn.functional as F

    with torch.no_grad():
        next_q = model.q_net_target(batch.next_observations).max(dim=1).values.reshape(-1, 1)
        target = batch.rewards + (1 - batch.dones) * model.gamma * next_q
        q_all = model.q_net(batch.observations)
        q = torch.gather(q_all, 1, batch.actions.long())
        loss = F.smooth_l1_loss(q, target)
    return float(loss), float(q_all.max(dim=1).values.mean())


def sb3_loss_on_batch(model: Any, batch: Any) -> float:
    """The loss SB3's own ``DQN.train`` computes on ``batch`` (its gradient step is undone).

    SB3's replay buffer is made to return ``batch``, ``train(1 step)`` runs, and the logged
    ``train/loss`` is read; the weights, optimizer state, update counter and logger are restored
    afterwards (:func:`navlab.agents.sb3.checkpoint.rolled_back`).
    """
    from stable_baselines3.common.logger import configure

    from navlab.agents.sb3.checkpoint import rolled_back

    with rolled_back(model):
        model.set_logger(configure(None, []))
        original = model.replay_buffer.sample
        model.replay_buffer.sample = lambda *a, **k: batch
        try:
            model.train(gradient_steps=1, batch_size=int(batch.observations.shape[0]))
            return float(model.logger.name_to_value["train/loss"])
        finally:
            model.replay_buffer.sample = original


def _td_probe(model: Any, t: int) -> tuple[float, float]:
    """The history's probe: TD loss and mean max Q on the replay batch of 256 drawn with seed ``t``."""
    return td_loss(model, replay_batch(model, 256, seed=t))


def history_callback(every: int, keep_at: int, desc: str, progress: bool, restore: bool = True):
    """The training history: every ``every`` steps the TD loss and mean max-Q on a fixed-seed replay batch of
    256 (rows ``(timestep, loss, max_q)``); at ``keep_at`` steps a copy of the weights, restored at the end of
    training unless ``restore=False`` (a chunked run restores them once, at its end). An SB3 callback
    (:class:`navlab.agents.sb3.callbacks.ProbeRecorder`) with ``history`` and ``kept``."""
    from navlab.agents.sb3.callbacks import ProbeRecorder

    return ProbeRecorder(_td_probe, every, keep_at, desc=desc, progress=progress, restore=restore)
