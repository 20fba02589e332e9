"""What assignment A4 (actor-critic on chapter 03's city) calls: the city a student's A2C trains in
(:data:`A4_OMEGA`, :func:`a4_env`), the settings of the graded run (:class:`A2CSettings`,
:data:`A4_SETTINGS`), the actor and critic networks every answer uses (:func:`make_actor`,
:func:`make_critic`), the kit's evaluation of a trained actor (:func:`evaluate_actor`,
:func:`random_policy_score`) and the grade of a training loop (:data:`A4_TARGET`,
:func:`grade_a2c_training`).

The env is :class:`navlab.envs.connectivity_city.ConnectivityCity` (chapter 03's 500 m city, its
three base stations and buildings, Eq. 6's reward) with the 8 headings of Table 4.1 (``"discrete"``),
so that the policy is a categorical distribution, and the weights ω = (0.8, 0.2): at chapter 03's
(0.5, 0.5) a short A2C run learns to leave the map (``docs/ch03.md``), which is a finding of that
chapter but not a fair first target for a student's own loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from navlab.course.grading import TrainingTarget
from navlab.envs.connectivity_city import ConnectivityCity

__all__ = ["A2CSettings", "A4_EVAL_EPISODES", "A4_OMEGA", "A4_SETTINGS", "A4_TARGET", "a4_env", "evaluate_actor",
           "grade_a2c_training", "make_actor", "make_critic", "random_policy_score"]

#: (ω1, ω2) of Eq. 6 in A4's city: progress weighs 0.8, the link quality 0.2
A4_OMEGA: tuple[float, float] = (0.8, 0.2)
#: evaluation episodes per trained actor (cycling over Table 5.1's three starts)
A4_EVAL_EPISODES = 30


def a4_env() -> ConnectivityCity:
    """A fresh discrete-heading city with A4's weights; the start is one of Table 5.1's three, drawn
    at each reset."""
    return ConnectivityCity("discrete", start="random", omega=A4_OMEGA)


@dataclass(frozen=True)
class A2CSettings:
    """The hyperparameters of A4's A2C (CleanRL's / SB3's names where they exist).

    Attributes:
        total_steps: env steps of one training run (over all envs).
        n_envs: envs stepped side by side (one rollout has ``n_envs · n_steps`` transitions).
        n_steps: steps per env in one rollout, before each gradient step.
        gamma: discount γ.
        learning_rate: Adam's step size (actor and critic together).
        ent_coef: weight of the entropy bonus.
        vf_coef: weight of the critic loss in the total loss.
        max_grad_norm: gradients are clipped to this global norm.
        hidden: units of the hidden layer of each network.
    """

    total_steps: int = 8_000
    n_envs: int = 8
    n_steps: int = 8
    gamma: float = 0.99
    learning_rate: float = 1e-3
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    hidden: int = 64


#: the settings the hidden test trains a student's loop with (3 seeds of 8 000 steps)
A4_SETTINGS = A2CSettings()

#: the grade: the trained (stochastic) policy's mean return over 30 evaluation episodes, per seed;
#: mean − std above 3. The random policy scores −0.59 (it leaves the map within a few steps); the worked
#: solution 9.77 ± 0.77 over seeds 0-2. Measured on the kit's 2-core container, December 2026.
A4_TARGET = TrainingTarget(threshold=3.0, seeds=(0, 1, 2), what="mean return of 30 evaluation flights")


def make_actor(env: Any | None = None, hidden: int = A4_SETTINGS.hidden):
    """The actor: observation (B, 20) float32 → logits (B, 8) of the categorical policy (one tanh layer)."""
    from torch import nn

    env = env if env is not None else a4_env()
    return nn.Sequential(nn.Linear(int(env.observation_space.shape[0]), hidden), nn.Tanh(),
                         nn.Linear(hidden, int(env.action_space.n)))


def make_critic(env: Any | None = None, hidden: int = A4_SETTINGS.hidden):
    """The critic: observation (B, 20) float32 → state value V(s), shape (B, 1)."""
    from torch import nn

    env = env if env is not None else a4_env()
    return nn.Sequential(nn.Linear(int(env.observation_space.shape[0]), hidden), nn.Tanh(), nn.Linear(hidden, 1))


def _fly(choose: Callable[[np.ndarray], int], episodes: int) -> np.ndarray:
    env = a4_env()
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(options={"start": k % 3})
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(int(choose(obs)))
            total += r
            done = terminated or truncated
        returns.append(total)
    return np.asarray(returns)


def evaluate_actor(actor: Any, episodes: int = A4_EVAL_EPISODES, seed: int = 0, greedy: bool = False) -> np.ndarray:
    """Flights of ``actor``'s policy from Table 5.1's starts in turn: one return per episode.

    By default the actions are *sampled* from the policy (the stochastic policy A2C optimises; a
    seeded generator makes the flights repeatable); ``greedy=True`` takes the most likely action."""
    import torch

    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(int(seed))

    def choose(obs):
        with torch.no_grad():
            logits = actor(torch.as_tensor(np.asarray(obs, dtype=np.float32)).unsqueeze(0))[0]
        if greedy:
            return int(logits.argmax())
        return int(torch.multinomial(torch.softmax(logits, dim=-1), 1, generator=gen))

    return _fly(choose, episodes)


def random_policy_score(seed: int = 0, episodes: int = A4_EVAL_EPISODES) -> float:
    """The uniform random policy's mean return on the same flights (the floor A4's target sits above)."""
    rng = np.random.default_rng(seed)
    return float(_fly(lambda obs: int(rng.integers(8)), episodes).mean())


def grade_a2c_training(train_a2c: Callable[[A2CSettings, int], Any], settings: A2CSettings = A4_SETTINGS,
                       target: TrainingTarget = A4_TARGET):
    """Train ``train_a2c(settings, seed)`` once per seed of ``target`` and decide the target.

    ``train_a2c`` returns the trained actor, or a tuple whose first item is it. Each actor's score
    is :func:`evaluate_actor`'s mean return. Returns ``(scores, decision)``.
    """
    return target.grade(train_a2c, settings, evaluate_actor)
