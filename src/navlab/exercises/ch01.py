"""Checks for chapter 01's exercises."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from navlab.agents.tabular import expected_sarsa_target, sarsa
from navlab.envs.gridworld import GridWorld

NOT_ATTEMPTED = "not attempted yet: fill in the cell above and run this check again"


def check_expected_sarsa_target(student_fn: Callable[..., float | None], n_cases: int = 50, seed: int = 0) -> str:
    """Compare ``student_fn(reward, q_next_row, gamma, epsilon, terminated)`` with the kit's
    :func:`~navlab.agents.tabular.expected_sarsa_target` on random cases (ties included)."""
    rng = np.random.default_rng(seed)
    for i in range(n_cases):
        q_next = rng.integers(-5, 5, size=4).astype(float)  # integers: ties happen
        args = (float(rng.normal()), q_next, float(rng.uniform(0.5, 1)), float(rng.uniform(0, 0.5)), bool(i % 7 == 0))
        got = student_fn(*args)
        if got is None:
            return NOT_ATTEMPTED
        want = expected_sarsa_target(*args)
        assert np.isclose(got, want), (
            f"case {i}: reward={args[0]:.3f}, Q(s',·)={q_next.tolist()}, γ={args[2]:.3f}, ε={args[3]:.3f}, "
            f"terminated={args[4]}: expected {want:.5f}, got {got}")
    return f"correct on {n_cases} random cases (ties and terminal steps included)"


def sarsa_path_vs_epsilon(env: GridWorld, epsilons: Sequence[float], seeds: Sequence[int], episodes: int,
                          alpha: float = 0.1, gamma: float = 1.0) -> dict[float, float]:
    """Mean greedy-path length of SARSA on ``env`` for each ε (NaN seeds, missing the goal, are skipped)."""
    out = {}
    for eps in epsilons:
        lengths = []
        for s in seeds:
            path = sarsa(env, episodes=episodes, alpha=alpha, gamma=gamma, epsilon=eps, seed=s).greedy_path(env)
            lengths.append(len(path) - 1 if path[-1] == env.goal else np.nan)
        out[float(eps)] = float(np.nanmean(lengths)) if np.isfinite(lengths).any() else float("nan")
    return out


def check_prediction(prediction: str | None, lengths_by_epsilon: dict[float, float]) -> str:
    """``prediction`` is ``"shorter"``, ``"same"`` or ``"longer"``: SARSA's path at the smallest ε
    compared with the largest. The verdict comes from ``lengths_by_epsilon``, measured just before."""
    if prediction is None:
        return NOT_ATTEMPTED
    allowed = ("shorter", "same", "longer")
    if prediction not in allowed:
        raise ValueError(f"prediction must be one of {allowed}, got {prediction!r}")
    eps = sorted(lengths_by_epsilon)
    small, large = lengths_by_epsilon[eps[0]], lengths_by_epsilon[eps[-1]]
    if not (np.isfinite(small) and np.isfinite(large)):
        # a greedy path that never reaches the goal has no length: nothing to compare
        raise ValueError(f"cannot check: SARSA's greedy path missed the goal at ε={eps[0] if not np.isfinite(small) else eps[-1]} "
                         "(no length); train longer (more episodes) and measure again")
    observed = "same" if np.isclose(small, large) else ("shorter" if small < large else "longer")
    assert prediction == observed, (
        f"you predicted {prediction!r}; measured: {small:.1f} steps at ε={eps[0]} vs {large:.1f} at ε={eps[-1]} "
        f"({observed}). Why? Think about what SARSA's target (Eq. 8) learns the value of.")
    return f"right: {observed} ({small:.1f} steps at ε={eps[0]} vs {large:.1f} at ε={eps[-1]})"
