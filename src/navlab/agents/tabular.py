"""Tabular TD control: Q-learning (Algorithm 1, Eq. 6) and SARSA (Algorithm 2, Eq. 8).

Tu & Juang (2023), §3.5–3.7. One loop (:func:`train`) runs both; they differ only in their update
rule (:func:`q_learning_update`, :func:`sarsa_update`: one line, the target) and in whether the next
action is chosen before the update (SARSA needs it) or after.

* Q-learning is **off-policy**: it acts ε-greedily but its target uses the greedy value of the next
  state, ``max_a Q(s', a)``, so it learns the value of the optimal policy — the shortest path, even
  when that path runs beside a cliff that its own exploration keeps falling into.
* SARSA is **on-policy**: its target uses the action ``a'`` it will actually take next, chosen
  ε-greedily, so it learns the value of the exploring policy — and prefers paths where an
  exploratory step does not cost a fall (the safe path of Fig. 16).

Both are written against :class:`navlab.envs.GridWorld`'s Gymnasium API (any env with discrete
observations and actions works). Ties between equal Q-values are broken at random, so that a fresh
all-zero table does not always pick "up".
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

Cell = tuple[int, int]


@dataclass(frozen=True)
class TabularConfig:
    """Hyperparameters of tabular TD control.

    Attributes:
        episodes: training episodes.
        alpha: learning rate α, 0 < α ≤ 1 (Eqs. 6 and 8).
        gamma: discount factor γ, 0 ≤ γ ≤ 1 (Eqs. 6 and 8).
        epsilon: initial exploration rate ε of the ε-greedy policy, 0 ≤ ε ≤ 1.
        epsilon_decay: multiply ε by this after every episode (``1.0``: constant ε).
        epsilon_min: ε never decays below this.
    """

    episodes: int = 500
    alpha: float = 0.5
    gamma: float = 0.95
    epsilon: float = 0.1
    epsilon_decay: float = 1.0
    epsilon_min: float = 0.0

    def __post_init__(self) -> None:
        if int(self.episodes) != self.episodes or self.episodes < 1:
            raise ValueError(f"episodes must be a positive integer, got {self.episodes!r}")
        if not 0 < self.alpha <= 1:
            raise ValueError(f"alpha (learning rate) must be in (0, 1], got {self.alpha!r}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma (discount) must be in [0, 1], got {self.gamma!r}")
        if not 0 <= self.epsilon <= 1:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon!r}")
        if not 0 < self.epsilon_decay <= 1:
            raise ValueError(f"epsilon_decay must be in (0, 1], got {self.epsilon_decay!r}")
        if not 0 <= self.epsilon_min <= 1:
            raise ValueError(f"epsilon_min must be in [0, 1], got {self.epsilon_min!r}")


@dataclass
class TabularResult:
    """What training returns.

    Attributes:
        algorithm: ``"q_learning"`` or ``"sarsa"``.
        q: the Q-table, shape ``(n_states, n_actions)``.
        history: one row per episode: ``episode`` (1-based), ``return``, ``steps``, ``wall_time``
            (seconds for that episode), ``epsilon`` (used in it), ``greedy_length`` (steps of the
            greedy path after the episode, NaN when it does not reach the goal; only when tracked).
        config: the hyperparameters.
        seed: the seed.
    """

    algorithm: str
    q: np.ndarray
    history: pd.DataFrame
    config: TabularConfig
    seed: int
    meta: dict[str, Any] = field(default_factory=dict)

    def greedy_path(self, env, max_steps: int | None = None) -> list[Cell]:
        """Cells visited by the greedy policy from start (see :func:`greedy_path`)."""
        return greedy_path(self.q, env, max_steps=max_steps)

    @property
    def wall_time(self) -> float:
        """Total training time in seconds (compute time, not animation)."""
        return float(self.history["wall_time"].sum())

    def episodes_to_convergence(self) -> float:
        """See :func:`episodes_to_convergence`; NaN when greedy lengths were not tracked."""
        if "greedy_length" not in self.history:
            return float("nan")
        return episodes_to_convergence(self.history["greedy_length"].to_numpy(float))


def greedy_path(q: np.ndarray, env, max_steps: int | None = None) -> list[Cell]:
    """The cells the greedy policy ``argmax_a Q(s, a)`` visits from the start.

    Follows the env's own transition model (``env.move``) without touching its state. Stops on
    entering a terminal cell (goal or obstacle) or after ``max_steps`` moves (default: the number
    of cells, enough for any simple path). Ties go to the lowest action index, so the result is
    deterministic. A fall into a cliff appears as the cliff cell followed by the start.
    """
    return _greedy_walk(q, env, max_steps)[0]


def _greedy_walk(q: np.ndarray, env, max_steps: int | None = None,
                 stop_on_cycle: bool = False) -> tuple[list[Cell], bool]:
    """:func:`greedy_path`, and whether the walk came back to a cell it had left.

    The greedy policy is deterministic, so a walk that returns to a cell loops for ever: with
    ``stop_on_cycle`` it stops there (it can no longer reach the goal), which is what
    :func:`greedy_length` needs after every training episode. The greedy actions are read once
    (``q.argmax(axis=1)``: the first maximum, as ``np.argmax`` of each row)."""
    limit = env.n_states if max_steps is None else int(max_steps)
    greedy = np.argmax(q, axis=1).tolist()
    cell = env.start
    path = [cell]
    seen = {cell}
    for _ in range(limit):
        action = greedy[env.state_of(cell)]
        nxt, _, terminated, event = env.move(cell, action)
        if event == "cliff":
            dr, dc = ((-1, 0), (1, 0), (0, -1), (0, 1))[action]
            path.append((cell[0] + dr, cell[1] + dc))
        path.append(nxt)
        cell = nxt
        if terminated:
            break
        if cell in seen:
            if stop_on_cycle:
                return path, True
        else:
            seen.add(cell)
    return path, False


def path_reaches_goal(path: list[Cell], env) -> bool:
    return bool(path) and path[-1] == env.goal


def greedy_length(q: np.ndarray, env) -> float:
    """Steps of the greedy path, or NaN when it does not reach the goal."""
    path, looped = _greedy_walk(q, env, stop_on_cycle=True)
    return float("nan") if looped or not path_reaches_goal(path, env) else float(len(path) - 1)


def episodes_to_convergence(greedy_lengths: np.ndarray) -> float:
    """Episodes to convergence: the first episode ``e`` (1-based) after which the greedy path
    reaches the goal, with the same length as at the end of training, for every later episode.

    NaN when the final greedy path does not reach the goal.
    """
    lengths = np.asarray(greedy_lengths, dtype=float)
    if len(lengths) == 0 or np.isnan(lengths[-1]):
        return float("nan")
    differs = ~np.isclose(lengths, lengths[-1])  # NaN counts as different
    if not differs.any():
        return 1.0
    return float(np.flatnonzero(differs)[-1] + 2)


def epsilon_greedy_probabilities(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    """π(a|s) of the ε-greedy policy: ε/|A| for every action, plus 1 − ε shared by the greedy ones."""
    q_row = np.asarray(q_row, dtype=float)
    probs = np.full(len(q_row), epsilon / len(q_row))
    best = q_row == q_row.max()
    probs[best] += (1.0 - epsilon) / best.sum()
    return probs


def expected_sarsa_target(reward: float, q_next_row: np.ndarray, gamma: float, epsilon: float,
                          terminated: bool) -> float:
    """Expected SARSA's target: ``r + γ Σ_a π(a|s') Q(s', a)`` with π ε-greedy (0 after a terminal step).

    Not in Tu & Juang (2023); the chapter's exercise and assignment A1 compare it with Eqs. 6 and 8.
    """
    if terminated:
        return float(reward)
    return float(reward + gamma * epsilon_greedy_probabilities(q_next_row, epsilon) @ np.asarray(q_next_row, float))


def _epsilon_greedy(q_row: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """ε-greedy action (§3.4): random with probability ε, else a greedy one (ties at random)."""
    if rng.random() < epsilon:
        return int(rng.integers(len(q_row)))
    # plain floats: a row has a handful of actions, where numpy's per-call cost dominates
    values = q_row.tolist()
    top = max(values)
    best = [i for i, v in enumerate(values) if v == top]
    return best[0] if len(best) == 1 else int(rng.choice(best))


# --- the update rules: each returns the new Q(s, a) ------------------------------------------
# Signature shared by all rules (and by the students' rules in course assignment A1):
#   update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> new Q(s, a)
UpdateRule = Callable[[np.ndarray, int, int, float, int, "int | None", bool, float, float, float], float]


def q_learning_update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> float:
    """Eq. 6: Q(s,a) <- (1-α) Q(s,a) + α (r + γ max_a' Q(s',a')): the greedy target, off-policy.
    ``a_next`` is not used (Q-learning's next action is chosen after the update)."""
    target = r if terminated else r + gamma * q[s_next].max()
    return q[s, a] + alpha * (target - q[s, a])


def sarsa_update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> float:
    """Eq. 8: Q(s,a) <- (1-α) Q(s,a) + α (r + γ Q(s',a')), with a' the ε-greedy action actually
    taken next: on-policy."""
    target = r if terminated else r + gamma * q[s_next, a_next]
    return q[s, a] + alpha * (target - q[s, a])


def expected_sarsa_update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon) -> float:
    """Expected SARSA: the target averages Q(s', ·) over the ε-greedy policy
    (:func:`expected_sarsa_target`); like Q-learning, it needs no ``a_next``."""
    target = expected_sarsa_target(r, q[s_next], gamma, epsilon, terminated)
    return q[s, a] + alpha * (target - q[s, a])


def train(env, update: UpdateRule, episodes: int = 500, alpha: float = 0.5, gamma: float = 0.95,
          epsilon: float = 0.1, seed: int = 0, *, uses_next_action: bool, name: str = "custom",
          epsilon_decay: float = 1.0, epsilon_min: float = 0.0, track_greedy: bool = True,
          progress: bool = False, callback: Callable[[int, np.ndarray], None] | None = None) -> TabularResult:
    """Tabular TD control (Algorithms 1 and 2) with the update rule ``update``.

    Q starts at 0; the behaviour policy is ε-greedy with random tie-breaking; the generator is
    seeded with ``seed`` and the env's first reset with a number drawn from it. With
    ``uses_next_action=True`` the next action is chosen *before* the update and passed as
    ``a_next`` (SARSA, Eq. 8); otherwise it is chosen after the update and ``a_next`` is ``None``
    (Q-learning, Eq. 6; Expected SARSA).

    Args:
        env: a Gymnasium env with ``Discrete`` observation and action spaces.
        update: the rule, see :data:`UpdateRule`; it returns the new ``Q(s, a)``.
        episodes, alpha, gamma, epsilon, epsilon_decay, epsilon_min: see :class:`TabularConfig`.
        name: recorded as the result's ``algorithm``.
        track_greedy: record the greedy path length after each episode (needs ``env.move``, as
            :class:`~navlab.envs.GridWorld` has); used for episodes-to-convergence.
        progress: show a progress bar. callback: ``callback(episode_index, q)`` after each episode.
    Raises:
        TypeError: ``update`` returned something that is not a finite number.
    """
    config = TabularConfig(episodes, alpha, gamma, epsilon, epsilon_decay, epsilon_min)
    rng = np.random.default_rng(seed)
    q = np.zeros((env.observation_space.n, env.action_space.n))  # Q(s, a) = 0 (Algorithms 1 and 2)
    rows = []
    fast = _fast_rule(env, update, uses_next_action)
    for episode in tqdm(range(config.episodes), desc=name, disable=not progress, leave=False):
        t0 = time.perf_counter()
        s, _ = env.reset(seed=int(rng.integers(2**31)) if episode == 0 else None)
        if fast is not None:  # the same episode, compiled (navlab.agents._tabular_fast: bit-identical)
            total, steps = fast(q, s, alpha, gamma, epsilon, rng, last=episode == config.episodes - 1)
        else:
            a = _epsilon_greedy(q[s], epsilon, rng)
            total, steps, done = 0.0, 0, False
            while not done:
                s_next, r, terminated, truncated, _ = env.step(a)
                total += r
                steps += 1
                a_next = _epsilon_greedy(q[s_next], epsilon, rng) if uses_next_action else None
                value = update(q, s, a, r, s_next, a_next, terminated, alpha, gamma, epsilon)
                if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
                    raise TypeError(f"{getattr(update, '__name__', 'update')} must return the new Q(s, a) "
                                    f"as a finite number, got {value!r}")
                q[s, a] = value
                if not uses_next_action:
                    a_next = _epsilon_greedy(q[s_next], epsilon, rng)  # behaviour: ε-greedy
                s, a = s_next, a_next
                done = terminated or truncated
        row = {"episode": episode + 1, "return": total, "steps": steps,
               "wall_time": time.perf_counter() - t0, "epsilon": epsilon}
        if track_greedy:
            row["greedy_length"] = greedy_length(q, env)
        rows.append(row)
        if callback is not None:
            callback(episode, q)
        epsilon = max(config.epsilon_min, epsilon * config.epsilon_decay)
    return TabularResult(name, q, pd.DataFrame(rows), config, seed)


def _fast_rule(env, update: UpdateRule, uses_next_action: bool):
    """The compiled episode for the kit's own Q-learning (Eq. 6) or SARSA (Eq. 8) on a plain
    :class:`~navlab.envs.GridWorld` (not wrapped), as ``episode(q, s, alpha, gamma, epsilon, rng, last=...)
    -> (return, steps)``; ``None`` for anything else (a student's rule, Expected SARSA, another env), which
    :func:`train` runs step by step. With ``last`` the env is left as the step-by-step loop leaves it."""
    from navlab.envs import GridWorld

    rule = {(q_learning_update, False): 0, (sarsa_update, True): 1}.get((update, bool(uses_next_action)))
    if rule is None or type(env) is not GridWorld:
        return None
    from navlab.agents import _tabular_fast as F

    nxt, rew, term, shown = env.transition_arrays()
    start, max_steps, path = env.state_of(env.start), int(env.max_steps), F.path_buffer(env.max_steps)

    def run(q, s, alpha, gamma, epsilon, rng, *, last: bool):
        if s != start:
            raise RuntimeError(f"the grid world reset to state {s}, not its start {start}")
        total, steps, n = F.episode(q, start, nxt, rew, term, shown, max_steps, rule, float(alpha), float(gamma),
                                    float(epsilon), rng, path)
        if last:
            env.restore_episode([env.cell_of(x) for x in path[:n]], steps)
        return float(total), int(steps)

    return run


def q_learning(env, episodes: int = 500, alpha: float = 0.5, gamma: float = 0.95, epsilon: float = 0.1,
               seed: int = 0, *, epsilon_decay: float = 1.0, epsilon_min: float = 0.0,
               track_greedy: bool = True, progress: bool = False,
               callback: Callable[[int, np.ndarray], None] | None = None) -> TabularResult:
    """Q-learning (Tu & Juang 2023, Algorithm 1, Eq. 6).

    Args:
        env: a Gymnasium env with ``Discrete`` observation and action spaces.
        episodes, alpha, gamma, epsilon, epsilon_decay, epsilon_min: see :class:`TabularConfig`.
        seed: seeds the agent's generator (exploration, tie-breaking) and the env's first reset.
        track_greedy: record the greedy path length after each episode (needs ``env.move``, as
            :class:`~navlab.envs.GridWorld` has); used for episodes-to-convergence.
        progress: show a progress bar.
        callback: called as ``callback(episode_index, q)`` after each episode.
    Returns:
        A :class:`TabularResult`.
    """
    return train(env, q_learning_update, episodes, alpha, gamma, epsilon, seed, uses_next_action=False,
                 name="q_learning", epsilon_decay=epsilon_decay, epsilon_min=epsilon_min,
                 track_greedy=track_greedy, progress=progress, callback=callback)


def sarsa(env, episodes: int = 500, alpha: float = 0.5, gamma: float = 0.95, epsilon: float = 0.1,
          seed: int = 0, *, epsilon_decay: float = 1.0, epsilon_min: float = 0.0,
          track_greedy: bool = True, progress: bool = False,
          callback: Callable[[int, np.ndarray], None] | None = None) -> TabularResult:
    """SARSA (Tu & Juang 2023, Algorithm 2, Eq. 8). Arguments as :func:`q_learning`."""
    return train(env, sarsa_update, episodes, alpha, gamma, epsilon, seed, uses_next_action=True,
                 name="sarsa", epsilon_decay=epsilon_decay, epsilon_min=epsilon_min,
                 track_greedy=track_greedy, progress=progress, callback=callback)


def expected_sarsa(env, episodes: int = 500, alpha: float = 0.5, gamma: float = 0.95, epsilon: float = 0.1,
                   seed: int = 0, *, epsilon_decay: float = 1.0, epsilon_min: float = 0.0,
                   track_greedy: bool = True, progress: bool = False,
                   callback: Callable[[int, np.ndarray], None] | None = None) -> TabularResult:
    """Expected SARSA (not in the paper; see :func:`expected_sarsa_target`). Arguments as :func:`q_learning`."""
    return train(env, expected_sarsa_update, episodes, alpha, gamma, epsilon, seed, uses_next_action=False,
                 name="expected_sarsa", epsilon_decay=epsilon_decay, epsilon_min=epsilon_min,
                 track_greedy=track_greedy, progress=progress, callback=callback)


# the two algorithms the chapter compares (Expected SARSA is the exercise's extension)
ALGORITHMS = {"q_learning": q_learning, "sarsa": sarsa}
