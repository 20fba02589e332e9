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


# --------------------------------------------------------------------------- exercise 1b: the Bellman equations
def _bellman_cases(seed: int):
    """Fixed cases for the Bellman check: the cliff world and a small map with obstacles
    (terminal moves of both kinds), random q-tables, random policies and γ."""
    from navlab.experiments.ch01 import SETUPS, tabular_model

    envs = [SETUPS["cliff_world"].env(), GridWorld.from_text("S..#\n.#..\n...G")]
    rng = np.random.default_rng(seed)
    for env in envs:
        model = tabular_model(env)
        for _ in range(3):
            q = rng.normal(0, 10, size=(env.n_states, 4)).round(0)  # integers: ties happen in max
            policy = rng.dirichlet(np.ones(4), size=env.n_states)
            yield env, model, q, policy, float(rng.uniform(0.5, 1.0))


def check_bellman_backups(q_pi_fn: Callable | None, q_star_fn: Callable | None, seed: int = 0) -> str:
    """Exercise 1b: ``q_pi_fn(q, model, policy, gamma)`` and ``q_star_fn(q, model, gamma)`` must
    return one sweep of the Bellman expectation equation for q_π and of the optimality equation
    for q_* for every (s, a) (``(n_states, 4)`` arrays; ``model`` a
    :class:`navlab.experiments.ch01.TabularModel`). Compared, on fixed cases on the cliff world and
    a map with obstacles, with the kit's sweep; a terminal move has no successor."""
    from navlab.experiments.ch01 import _bellman_backup

    for label, fn in (("q_pi", q_pi_fn), ("q_star", q_star_fn)):
        for i, (env, model, q, policy, gamma) in enumerate(_bellman_cases(seed)):
            got = fn(q.copy(), model, policy, gamma) if label == "q_pi" else fn(q.copy(), model, gamma)
            if got is None:
                return NOT_ATTEMPTED
            want = _bellman_backup(q, model, gamma, policy if label == "q_pi" else None)
            got = np.asarray(got, dtype=float)
            assert got.shape == want.shape, f"{label}: expected an array of shape {want.shape}, got {got.shape}"
            bad = np.argwhere(~np.isclose(got, want))
            if len(bad):
                s, a = bad[0]
                hint = ("this move ends the episode: nothing follows it" if model.terminal[s, a] else
                        "q_π averages q(s', ·) under π(·|s'), q_* takes the best q(s', ·)")
                raise AssertionError(
                    f"{label}, case {i} ({env.name}, γ={gamma:.3f}): at state {s} {env.cell_of(s)}, action {a}: "
                    f"expected {want[s, a]:.4f}, got {got[s, a]:.4f} ({len(bad)} entries differ). Hint: {hint}.")
    return "correct: both Bellman sweeps match the kit's on every case (terminal moves included)"


# --------------------------------------------------------------------------- exercise 3: a map of your own
#: Exercise 3: SARSA's greedy path must be this many steps longer than Q-learning's.
OWN_MAP_MARGIN = 4


def own_map_lengths(map_text: str, seeds: Sequence[int] = (0, 1, 2), episodes: int = 1000,
                    alpha: float = 0.1, gamma: float = 1.0, epsilon: float = 0.1) -> dict[str, list[float]]:
    """Greedy-path length per seed of Q-learning and SARSA trained on the map ``map_text`` with the
    cliff world's hyperparameters (α = 0.1, γ = 1, constant ε = 0.1; NaN
    where the greedy path misses the goal). The map's mistakes raise ``MapError`` with line and column."""
    from navlab.agents.tabular import q_learning

    env = GridWorld.from_text(map_text, max_steps=500)
    out: dict[str, list[float]] = {"q_learning": [], "sarsa": []}
    for name, fn in (("q_learning", q_learning), ("sarsa", sarsa)):
        for s in seeds:
            path = fn(env, episodes=episodes, alpha=alpha, gamma=gamma, epsilon=epsilon, seed=int(s)).greedy_path(env)
            out[name].append(float(len(path) - 1) if path[-1] == env.goal else float("nan"))
    return out


def check_own_map(map_text: str | None, seeds: Sequence[int] = (0, 1, 2), episodes: int = 1000,
                  margin: int = OWN_MAP_MARGIN) -> str:
    """Exercise 3: on the map ``map_text``, SARSA's greedy path is at least ``margin`` steps longer
    than Q-learning's — measured over ``seeds`` (at least 3), not one lucky seed. Rule: every greedy
    path reaches the goal, and the per-seed difference d = L_SARSA − L_Q has mean − std ≥ margin."""
    if map_text is None:
        return NOT_ATTEMPTED
    if len(seeds) < 3:
        raise ValueError(f"measure over at least 3 seeds, got {list(seeds)}")
    lengths = own_map_lengths(map_text, seeds, episodes)
    q, s = np.array(lengths["q_learning"]), np.array(lengths["sarsa"])
    assert np.isfinite(q).all() and np.isfinite(s).all(), (
        f"some greedy paths miss the goal (lengths: Q-learning {q.tolist()}, SARSA {s.tolist()}); "
        "a path that never arrives has no length. Make the goal reachable without a terminal obstacle on every route.")
    d = s - q
    lo = d.mean() - d.std()
    assert lo >= margin, (
        f"SARSA − Q-learning per seed: {d.tolist()} (mean {d.mean():.1f} ± {d.std():.1f}); "
        f"mean − std = {lo:.1f} < {margin}. Hint: a row of obstacles beside the shortest route, with room to keep away.")
    return (f"correct: SARSA's path is longer by {d.mean():.1f} ± {d.std():.1f} steps over {len(seeds)} seeds "
            f"(Q-learning {q.tolist()}, SARSA {s.tolist()})")
