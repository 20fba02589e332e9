"""Gymnasium wrappers of the kit's envs.

:class:`ShapedReward` adds a reward-shaping term to the USV env of chapter 04 (assignment A2 uses
it to fine-tune a pretrained agent with a term a student writes).
"""

from __future__ import annotations

import numbers
from typing import Any, Callable, SupportsFloat

import gymnasium as gym
import numpy as np

__all__ = ["ShapedReward", "TermFn"]

TermFn = Callable[[Any, np.ndarray, Any], Any]
"""``term(chi_t, obstacle_distances, config) -> value``, vectorised like
:func:`navlab.envs.usv.reward_terms`: ``chi_t`` of shape ``S`` (radians, the heading error χ_T),
``obstacle_distances`` of shape ``S + (n,)`` (metres, hull centre to obstacle centre), ``config``
the env's :class:`~navlab.envs.usv.RewardConfig`; the value has shape ``S``. The wrapper calls it
with ``S = ()``: a float and an ``(n,)`` array (``n = 0`` on an obstacle-free sea)."""


class ShapedReward(gym.Wrapper):
    """Adds ``weight * term(chi_t, obstacle_distances, config)`` to every step's reward.

    The wrapped env is a :class:`navlab.envs.usv.USVEnv` (or any env whose ``unwrapped`` has the
    methods ``chi_t()`` and ``obstacle_distances()`` and an attribute ``params.reward``). The term is
    evaluated on the state *after* the step, where the env evaluates its own reward (Eqs. 10-11),
    with the env's own reward configuration. Observations, termination, truncation and the
    episode's outcome (``info["outcome"]``) are unchanged, so the kit's metrics of a shaped run are
    those of the unshaped env; only the learning signal changes.

    Reward: ``r' = r + weight * term(...)``. ``info["extra_reward"]`` holds the added value
    (``weight * term``) of each step and ``info["base_reward"]`` the env's own ``r``.

    Args:
        env: the env to wrap.
        term: the shaping term (:data:`TermFn`).
        weight: its weight, a finite number >= 0 (0 leaves the reward as it is).
    Raises:
        TypeError: ``term`` is not callable, ``weight`` is not a real number, or ``env`` does not
            expose ``chi_t``, ``obstacle_distances`` and ``params.reward``; during :meth:`step`,
            the term returned something that is not a number (``None``, a string).
        ValueError: ``weight`` is negative or not finite; during :meth:`step`, the term returned
            an array of more than one number, or a value that is not finite.
    """

    def __init__(self, env: gym.Env, term: TermFn, weight: float):
        super().__init__(env)
        base = env.unwrapped
        missing = [n for n in ("chi_t", "obstacle_distances") if not callable(getattr(base, n, None))]
        if not hasattr(getattr(base, "params", None), "reward"):
            missing.append("params.reward")
        if missing:
            raise TypeError(f"ShapedReward wraps a USVEnv-like env; {type(base).__name__} lacks {', '.join(missing)}")
        if not callable(term):
            raise TypeError(f"term must be a function term(chi_t, obstacle_distances, config), got {term!r}")
        if isinstance(weight, bool) or not isinstance(weight, numbers.Real):
            raise TypeError(f"weight must be a real number, got {weight!r}")
        if not np.isfinite(weight) or weight < 0:
            raise ValueError(f"weight must be a finite number >= 0, got {weight!r}")
        self.term, self.weight = term, float(weight)

    def shaping(self) -> float:
        """``weight * term`` at the wrapped env's current state."""
        usv = self.env.unwrapped
        raw = self.term(usv.chi_t(), usv.obstacle_distances(), usv.params.reward)
        value = np.asarray(raw)
        if value.dtype.kind not in "biuf":  # None, a string, ... (np.asarray(None, float) would be nan)
            raise TypeError(f"the reward term must return a number, got {raw!r}")
        value = value.astype(float)
        if value.size != 1:
            raise ValueError(f"the reward term must return one number for one state, got shape {value.shape}")
        extra = self.weight * float(value.reshape(()))
        if not np.isfinite(extra):
            raise ValueError(f"the reward term returned a non-finite value ({float(value.reshape(()))!r})")
        return extra

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        extra = self.shaping()
        info = {**info, "base_reward": float(reward), "extra_reward": extra}
        return obs, float(reward) + extra, terminated, truncated, info
