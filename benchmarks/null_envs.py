"""Null envs: the observation and action spaces of a real env, and a ``step()`` that costs nothing.

A speed baseline for the training loops: an agent trained on a null env pays only for itself (networks,
replay buffer, SB3's loop), so ``rate(agent on the real env) / rate(SB3 on the null env)`` is the share of
training time that is *learning* rather than simulation and perception.

* :class:`NullEnv` — a fixed observation (drawn once from the space with a fixed seed), reward 0, never
  terminated, truncated after ``max_steps`` steps; ``info`` holds the keys an FPER buffer reads
  (``d_min``, ``collision``, ``d_goal``, ``is_success``; far from everything, never a success, so an FPER
  buffer on it fills only its main store);
* :func:`null_like` copies the spaces and ``max_steps`` of a real env;
* :func:`null_ch06` — the spaces of ch06's env behind SaferSAC's perception wrapper (flat ``Box`` of 148)
  at a ch06 config; :func:`null_ch02` — AeroForest-v0's at ch02's full config (``(1, 180, 320)`` uint8,
  ``Discrete(25)``).

    python benchmarks/null_envs.py     # prints the spaces beside the real envs' and a steps/s figure
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

INFO = {"d_min": 100.0, "collision": False, "d_goal": 100.0, "is_success": False}


class NullEnv(gym.Env):
    """Spaces of a real env, free steps (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, observation_space: gym.Space, action_space: gym.Space, max_steps: int, seed: int = 0):
        self.observation_space, self.action_space = observation_space, action_space
        self.max_steps = int(max_steps)
        space = type(observation_space).__new__(type(observation_space))
        space.__dict__.update(observation_space.__dict__)
        space.seed(seed)
        self._obs = space.sample()
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self._steps = 0
        return self._obs.copy(), dict(INFO)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        self._steps += 1
        return self._obs.copy(), 0.0, False, self._steps >= self.max_steps, dict(INFO)


def null_like(env: gym.Env, max_steps: int | None = None) -> NullEnv:
    """A :class:`NullEnv` with ``env``'s spaces and (unless given) its ``params.max_steps``."""
    if max_steps is None:
        max_steps = env.unwrapped.params.max_steps
    return NullEnv(env.observation_space, env.action_space, max_steps)


def null_ch06(budget: str = "quick", agent: str = "safersac") -> NullEnv:
    """The spaces of ``navlab.experiments.ch06.make_env(AGENTS[agent], CONFIG(budget), "map2")``."""
    from navlab.experiments import ch06

    return null_like(ch06.make_env(ch06.AGENTS[agent], ch06.CONFIG(budget), "map2"))


def null_ch02(budget: str = "full") -> NullEnv:
    """The spaces of ``navlab.experiments.ch02.make_env(budget)`` (full: a 1 × 180 × 320 depth image)."""
    from navlab.experiments import ch02

    return null_like(ch02.make_env(budget))


def main() -> None:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import steps_per_second
    from navlab.experiments import ch02, ch06

    pairs = (("ch06 SaferSAC (quick)", ch06.make_env(ch06.AGENTS["safersac"], ch06.CONFIG("quick"), "map2"),
              null_ch06("quick")),
             ("ch02 AeroForest (full)", ch02.make_env("full"), null_ch02("full")))
    for name, real, null in pairs:
        assert real.observation_space == null.observation_space and real.action_space == null.action_space
        obs = null.observation_space
        print(f"{name}: obs {type(obs).__name__}{obs.shape} {obs.dtype}, actions {null.action_space}, "
              f"max_steps {null.max_steps}; "
              f"null env {steps_per_second(null, 20_000):,.0f} steps/s")


if __name__ == "__main__":
    main()
