"""One function seeds everything a run draws from: Python, NumPy, PyTorch and the env."""

from __future__ import annotations

import random
from typing import Any

import numpy as np


def seed_everything(seed: int, env: Any | None = None) -> np.random.Generator:
    """Seed ``random``, NumPy's legacy global RNG, PyTorch and (optionally) a Gymnasium env.

    Args:
        seed: a non-negative integer.
        env: a Gymnasium env; it is reset with ``seed`` and its action space is seeded, so
            ``env.action_space.sample()`` is reproducible too.

    Returns:
        A fresh ``numpy.random.Generator`` seeded with ``seed``; code in navlab draws from
        generators passed explicitly rather than from global state.
    """
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)
    try:
        import torch
    except ImportError:  # torch is a dependency, but tabular chapters do not need it
        pass
    else:
        torch.manual_seed(seed)
    if env is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        env.observation_space.seed(seed)
    return np.random.default_rng(seed)
