"""Compiled (numba) episode of tabular Q-learning and SARSA on a :class:`~navlab.envs.GridWorld`.

:func:`navlab.agents.tabular.train` is the reference: it reads top to bottom as Algorithms 1 and 2 of Tu & Juang
(2023), one Python call per step. For the kit's own two rules on a grid world it runs each episode through
:func:`episode` instead, which does **the same operations in the same order**, so the Q-table, the returns and
the steps are bit-identical (``tests/test_tabular.py`` holds them equal on every map, both rules, several seeds):

* the env's moves come from :meth:`GridWorld.transition_arrays` (:meth:`GridWorld.move` for every state and
  action), with ``truncated`` after ``max_steps`` steps as :meth:`GridWorld.step` does;
* the ε-greedy draws come from the caller's ``numpy.random.Generator`` through numba's port of numpy's
  generator methods, which consumes the bit generator exactly as numpy does: ``random()`` for the ε test,
  ``integers(0, n)`` for a random action and for a tie among greedy actions (what ``Generator.choice`` of a
  list draws);
* Eqs. 6 and 8 in float64 with no ``fastmath`` (no fused multiply-add, no reassociation).

Imported lazily by :func:`navlab.agents.tabular.train` (numba's import and first compilation on first use;
compiled code is cached in ``__pycache__``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

Q_LEARNING, SARSA = 0, 1

_JIT = dict(cache=True, error_model="numpy", nogil=True)


@njit(**_JIT)
def _epsilon_greedy(q, s, epsilon, rng):
    """:func:`navlab.agents.tabular._epsilon_greedy` on row ``s`` of ``q``."""
    n = q.shape[1]
    if rng.random() < epsilon:
        return rng.integers(0, n)
    top = q[s, 0]
    for a in range(1, n):
        if q[s, a] > top:
            top = q[s, a]
    count = 0
    first = -1
    for a in range(n):
        if q[s, a] == top:
            if count == 0:
                first = a
            count += 1
    if count == 1:
        return first
    k = rng.integers(0, count)  # Generator.choice(best) draws integers(0, len(best))
    for a in range(n):
        if q[s, a] == top:
            if k == 0:
                return a
            k -= 1
    return first


@njit(**_JIT)
def episode(q, start, nxt, rew, term, shown, max_steps, rule, alpha, gamma, epsilon, rng, path):
    """One training episode from ``start``; updates ``q`` in place and writes the observation indices the path
    shows into ``path`` (length at least ``2 * max_steps + 1``). Returns ``(return, steps, path length)``."""
    s = start
    a = _epsilon_greedy(q, s, epsilon, rng)
    total = 0.0
    steps = 0
    n_path = 1
    path[0] = start
    done = False
    while not done:
        s_next = nxt[s, a]
        r = rew[s, a]
        terminated = term[s, a]
        if shown[s, a] != s_next:  # a cliff: the path shows the cliff cell, then the start
            path[n_path] = shown[s, a]
            n_path += 1
        path[n_path] = s_next
        n_path += 1
        steps += 1
        truncated = (not terminated) and steps >= max_steps
        total += r
        a_next = -1
        if rule == SARSA:
            a_next = _epsilon_greedy(q, s_next, epsilon, rng)
        if terminated:
            target = r
        elif rule == SARSA:
            target = r + gamma * q[s_next, a_next]  # Eq. 8
        else:
            best = q[s_next, 0]
            for b in range(1, q.shape[1]):
                if q[s_next, b] > best:
                    best = q[s_next, b]
            target = r + gamma * best  # Eq. 6
        q[s, a] = q[s, a] + alpha * (target - q[s, a])
        if rule != SARSA:
            a_next = _epsilon_greedy(q, s_next, epsilon, rng)
        s = s_next
        a = a_next
        done = terminated or truncated
    return total, steps, n_path


def path_buffer(max_steps: int) -> np.ndarray:
    """A buffer for :func:`episode`'s path."""
    return np.empty(2 * int(max_steps) + 1, np.int64)
