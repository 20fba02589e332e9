"""What assignment A1 (tabular control, builds on chapter 01) calls: tabular TD control driven by
an update function a student writes (:func:`train_with_update`), a check that the function is
written at all (:func:`is_implemented`), and a comparison table over seeds
(:func:`compare_on_map`, using chapter 01's :func:`cliff_side_cells`)."""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab.experiments.ch01 import cliff_side_cells

__all__ = ["UpdateFn", "cliff_side_cells", "compare_on_map", "is_implemented", "safe_path_effect", "train_with_update"]

UpdateFn = Callable[..., float]
"""``update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> new Q(s, a)``.

``q`` is the ``(n_states, n_actions)`` table (read it, do not modify it), ``s, a`` the state and
action taken, ``r`` the reward, ``s_next`` the next state, ``a_next`` the action the ε-greedy
behaviour policy picks there (``None`` for updates that do not use it, see ``uses_next_action``),
``terminated`` whether the episode ended in ``s_next``.
"""


def is_implemented(update: UpdateFn) -> bool:
    """Whether ``update`` returns a finite number on a small made-up transition.

    A student copy's unfinished function returns ``...`` (otter's prompt) or ``None``; cells that
    train with it check this first and say so instead of crashing.
    """
    q = np.array([[0.0, 1.0, 2.0, 3.0], [0.5, -1.0, 0.0, 2.0]])
    try:
        value = update(q.copy(), 0, 1, -1.0, 1, 3, False, 0.5, 0.9, 0.1)
    except Exception:  # an unfinished body may raise anything; the notebook shows the error later
        return False
    return isinstance(value, (int, float, np.floating, np.integer)) and bool(np.isfinite(value))


def train_with_update(env, update: UpdateFn, episodes: int = 500, alpha: float = 0.5,
                      gamma: float = 0.95, epsilon: float = 0.1, seed: int = 0, *,
                      uses_next_action: bool = True, name: str = "custom", progress: bool = False):
    """Tabular TD control with the update rule ``update`` (see :data:`UpdateFn`).

    The loop is the kit's own (:func:`navlab.agents.tabular.train`): Q starts at 0, the behaviour policy is
    ε-greedy (constant ε) with random tie-breaking, the generator is seeded with ``seed`` and the
    env's first reset with a number drawn from it. With ``uses_next_action=True`` the next action
    is chosen *before* the update (as SARSA needs, Eq. 8); with ``False`` after it (as Q-learning
    does, Eq. 6, and the kit's Expected SARSA) and ``a_next=None`` is passed. So the SARSA update
    reproduces the kit's ``sarsa(...)``, and the Q-learning and Expected SARSA updates its
    ``q_learning(...)`` and ``expected_sarsa(...)``, Q-table for Q-table (tests hold this).

    Args:
        env: a :class:`navlab.envs.GridWorld` (any env with discrete spaces and ``move`` works).
        update: the update rule; it returns the new ``Q(s, a)``.
        episodes, alpha, gamma, epsilon, seed: as ``navlab.agents.tabular.sarsa``.
        uses_next_action: whether ``update`` needs ``a_next``.
        name: recorded as the result's ``algorithm``.
        progress: show a progress bar.
    Returns:
        A ``navlab.agents.tabular.TabularResult`` (``.q``, ``.history``, ``.greedy_path(env)``).
    Raises:
        TypeError: ``update`` returned something that is not a finite number.
    """
    from navlab.agents.tabular import train

    return train(env, update, episodes, alpha, gamma, epsilon, seed, uses_next_action=uses_next_action,
                 name=name, progress=progress)


def compare_on_map(env, algorithms: Mapping[str, Callable[[int], Any]], seeds: Sequence[int]
                   ) -> tuple[pd.DataFrame, dict[str, list[Any]]]:
    """Train each algorithm over ``seeds`` on ``env`` and tabulate what its greedy path does.

    Args:
        env: the grid world.
        algorithms: name → ``train(seed) -> TabularResult`` (e.g. a ``functools.partial`` of
            ``navlab.agents.tabular.q_learning`` or of :func:`train_with_update`).
        seeds: the seeds; every algorithm gets the same ones.
    Returns:
        ``(table, results)``: ``table`` has one row per algorithm with ``seeds``, ``reaches_goal``
        (fraction of seeds whose greedy path reaches the goal), ``path_length`` (mean steps of
        those paths), ``cliff_side_cells`` (mean over seeds, see :func:`cliff_side_cells`),
        ``last_return`` (mean return over the last 10 % of episodes, i.e. *while exploring*);
        ``results`` maps each name to its per-seed ``TabularResult`` list.
    """
    rows, results = [], {}
    for name, train in algorithms.items():
        runs = [train(int(seed)) for seed in seeds]
        results[name] = runs
        paths = [r.greedy_path(env) for r in runs]
        reach = [p[-1] == env.goal for p in paths]
        lengths = [len(p) - 1 for p, ok in zip(paths, reach) if ok]
        tail = [r.history.tail(max(1, len(r.history) // 10)) for r in runs]
        rows.append({
            "algorithm": name,
            "seeds": len(runs),
            "reaches_goal": float(np.mean(reach)),
            "path_length": float(np.mean(lengths)) if lengths else float("nan"),
            "cliff_side_cells": float(np.mean([cliff_side_cells(env, p) for p in paths])),
            "last_return": float(np.mean([t["return"].mean() for t in tail])),
        })
    return pd.DataFrame(rows), results


def safe_path_effect(env, runs: Mapping[str, Sequence[Any]], safe: str = "sarsa", risky: str = "q_learning"):
    """Does the safe-path effect appear on ``env``? ``runs`` as returned by :func:`compare_on_map`
    (name → per-seed ``TabularResult``). The rule (:func:`navlab.claims.greater`, at least 2 seeds
    each): the greedy paths of ``risky`` (Q-learning) have more cells beside a cliff than those of
    ``safe`` (SARSA) beyond the spread over seeds — mean − std of one above mean + std of the other.
    Returns a :class:`navlab.claims.Decision` (``holds`` "yes" when the effect is shown)."""
    from navlab import claims as C

    for name in (safe, risky):
        if name not in runs:
            raise ValueError(f"runs has no {name!r}; it has {list(runs)}")
    cells = {name: [float(cliff_side_cells(env, r.greedy_path(env))) for r in runs[name]] for name in (risky, safe)}
    return C.greater(cells[risky], cells[safe], names=(f"{risky} cliff-side cells", f"{safe} cliff-side cells"))
