"""Shared timing helpers for the benchmark scripts (plain perf_counter, best of several repeats)."""

from __future__ import annotations

import os
import platform
import time
from typing import Callable

import numpy as np


def machine() -> str:
    import torch

    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"numpy {np.__version__}, torch {torch.__version__} ({torch.get_num_threads()} threads)")


def steps_per_second(env, n_steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Env steps per second with uniformly random actions (resets included), best of ``repeats``."""
    best = 0.0
    for r in range(repeats):
        env.action_space.seed(seed + r)
        actions = [env.action_space.sample() for _ in range(n_steps)]
        env.reset(seed=seed + r)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        best = max(best, n_steps / (time.perf_counter() - t0))
    return best


def best_time(fn: Callable[[], object], repeats: int = 3) -> float:
    """Best wall time of ``fn()`` in seconds over ``repeats``."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
