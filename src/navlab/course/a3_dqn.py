"""What assignment A3 (DQN on chapter 02's forest world) calls: the small world a student's DQN
trains on (:data:`A3_ENV`, :func:`a3_env`), the settings of the graded run (:class:`DQNSettings`,
:data:`A3_SETTINGS`), the Q-network every answer uses (:func:`make_q_network`, :func:`obs_tensor`),
the kit's evaluation of a trained network on fixed forests (:func:`evaluate_q_network`,
:func:`random_policy_returns`) and the grade of a training loop (:data:`A3_TARGET`,
:func:`grade_dqn_training`).

The world is :class:`navlab.envs.aero.AeroForestEnv` (chapter 02's depth-image flight, §4.3 of Tu &
Juang 2023) at a small size, so that a DQN written in plain PyTorch learns in 2 000 steps on a CPU:
a 16 × 9 depth image, a 3 × 3 action grid (9 actions) and flights of at most 60 steps. The reward is
chapter 02's: the share of free pixels in the chosen cell, −1 on a collision (which ends the flight).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from navlab.course.grading import TrainingTarget
from navlab.envs.aero import AeroForestEnv, AeroForestParams

__all__ = ["A3_ENV", "A3_EVAL_STARTS", "A3_SETTINGS", "A3_TARGET", "DQNSettings", "a3_env", "evaluate_q_network",
           "grade_dqn_training", "make_q_network", "obs_tensor", "random_policy_returns"]

#: the small forest world of A3: 16 × 9 depth image, 3 × 3 actions, flights of at most 60 steps
A3_ENV = AeroForestParams(width=16, height=9, grid=3, max_steps=60)
#: fixed evaluation forests (``reset(options={"start": k})``), disjoint from chapter 02's (0.. and 10 000..)
A3_EVAL_STARTS: tuple[int, ...] = tuple(range(50_000, 50_010))


def a3_env() -> AeroForestEnv:
    """A fresh env of :data:`A3_ENV` (a new random forest at each ``reset``)."""
    return AeroForestEnv(A3_ENV)


@dataclass(frozen=True)
class DQNSettings:
    """The hyperparameters of A3's DQN (CleanRL's ``dqn.py`` names where they exist).

    Attributes:
        total_steps: env steps of one training run.
        learning_starts: steps of random actions before the first gradient step.
        buffer_size: replay capacity (transitions).
        batch_size: transitions per gradient step.
        gamma: discount γ.
        learning_rate: Adam's step size.
        train_freq: one gradient step every ``train_freq`` env steps.
        target_update: copy the online net into the target net every ``target_update`` env steps.
        tau: the copy's weight (1: a hard copy).
        eps_start, eps_end, exploration_fraction: ε falls linearly from ``eps_start`` to
            ``eps_end`` over the first ``exploration_fraction · total_steps`` steps, then stays.
        hidden: units of the Q-network's hidden layer.
    """

    total_steps: int = 2_000
    learning_starts: int = 200
    buffer_size: int = 2_000
    batch_size: int = 32
    gamma: float = 0.9
    learning_rate: float = 1e-3
    train_freq: int = 4
    target_update: int = 200
    tau: float = 1.0
    eps_start: float = 1.0
    eps_end: float = 0.05
    exploration_fraction: float = 0.5
    hidden: int = 64

    def epsilon(self, step: int) -> float:
        """ε at env step ``step`` (the linear schedule)."""
        span = max(1.0, self.exploration_fraction * self.total_steps)
        return float(max(self.eps_end, self.eps_start + (self.eps_end - self.eps_start) * step / span))


#: the settings the hidden test trains a student's loop with (3 seeds of 2 000 steps)
A3_SETTINGS = DQNSettings()

#: the grade: greedy return on the 10 evaluation forests, per seed; mean − std above 35. The random
#: policy scores 12.0 there; the worked solution 54.2 ± 5.5 over seeds 0-2 (a flight is worth at most 60).
#: Measured on the kit's 2-core container, December 2026.
A3_TARGET = TrainingTarget(threshold=35.0, seeds=(0, 1, 2), what="greedy return on A3's 10 evaluation forests")


def obs_tensor(obs: np.ndarray):
    """A (1, H, W) uint8 observation, or a (B, 1, H, W) batch, as a float32 torch tensor of shape
    (B, 1, H, W) (a batch axis is added to a single observation). Values stay 0-255: the network of
    :func:`make_q_network` scales them."""
    import torch

    x = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
    return x.unsqueeze(0) if x.ndim == 3 else x


def make_q_network(env: Any | None = None, hidden: int = A3_SETTINGS.hidden, seed: int | None = None):
    """The Q-network of A3: pixels / 255, flattened, one hidden ReLU layer, one output per action.

    Input (B, 1, H, W) float32 (0-255), output (B, n_actions). With ``seed`` the initial weights are
    drawn from ``torch.manual_seed(seed)``'s generator (the global one is seeded; the loop seeds it
    anyway)."""
    import torch
    from torch import nn

    env = env if env is not None else a3_env()
    n_in = int(np.prod(env.observation_space.shape))
    if seed is not None:
        torch.manual_seed(int(seed))

    class Scale(nn.Module):
        def forward(self, x):
            return x / 255.0

    return nn.Sequential(Scale(), nn.Flatten(), nn.Linear(n_in, hidden), nn.ReLU(),
                         nn.Linear(hidden, int(env.action_space.n)))


def _fly(policy: Callable[[np.ndarray], int], starts: Sequence[int]) -> np.ndarray:
    env = a3_env()
    returns = []
    for start in starts:
        obs, _ = env.reset(options={"start": int(start)})
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(int(policy(obs)))
            total += r
            done = terminated or truncated
        returns.append(total)
    return np.asarray(returns)


def evaluate_q_network(q_net: Any, starts: Sequence[int] = A3_EVAL_STARTS) -> np.ndarray:
    """Greedy flights (argmax Q) of ``q_net`` on the fixed forests ``starts``: one return per start."""
    import torch

    torch.set_num_threads(1)

    def policy(obs):
        with torch.no_grad():
            return int(q_net(obs_tensor(obs)).argmax(dim=1)[0])

    return _fly(policy, starts)


def random_policy_returns(seed: int = 0, starts: Sequence[int] = A3_EVAL_STARTS) -> np.ndarray:
    """The uniform random policy's returns on the same forests (the floor A3's target sits above)."""
    rng = np.random.default_rng(seed)
    return _fly(lambda obs: int(rng.integers(A3_ENV.grid**2)), starts)


def grade_dqn_training(train_dqn: Callable[[DQNSettings, int], Any], settings: DQNSettings = A3_SETTINGS,
                       target: TrainingTarget = A3_TARGET):
    """Train ``train_dqn(settings, seed)`` once per seed of ``target`` and decide the target.

    ``train_dqn`` returns the trained Q-network, or a tuple whose first item is it. Each network is
    flown greedily on :data:`A3_EVAL_STARTS`; its score is the mean return. Returns
    ``(scores, decision)``: one score per seed and the :class:`navlab.claims.Decision`.
    """
    return target.grade(train_dqn, settings, evaluate_q_network)
