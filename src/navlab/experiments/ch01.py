"""Chapter 01 — Q-learning vs SARSA on grid worlds (Tu & Juang 2023, §3.7 and §5.1).

Both algorithms train on three maps over several seeds:

* ``cliff_world`` (Fig. 15): the textbook case where SARSA's on-policy target makes it take the
  path away from the cliff while Q-learning runs right beside it;
* ``environment_1`` and ``environment_2``: our reconstructions of the paper's Environments 1 and 2
  (``data/maps/README.md``), compared with its Tables 2 and 3.

Measured per map, algorithm and seed:

``path_length``            steps of the greedy path after training (NaN if it misses the goal);
``reached_goal``           whether it reaches the goal;
``bfs_length``             the shortest path (BFS), and ``excess_steps`` = path_length − bfs_length;
``cliff_side_cells``       cells of the greedy path right beside a cliff (cliff world only);
``episodes_to_convergence`` the first episode after which the greedy path reaches the goal with its
                           final length in every later episode (see
                           :func:`navlab.agents.tabular.episodes_to_convergence`);
``train_time_s``           compute time of training in seconds. The paper's "exploration time"
                           is reported in minutes (the paper calls it computation time in its conclusions); ours is not comparable in scale, only
                           in its ratio between the two algorithms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from navlab.agents.classical import bfs_shortest_path
from navlab.agents.tabular import ALGORITHMS, TabularResult
from navlab.budget import PerBudget
from navlab.envs.gridworld import GridRewards, GridWorld
from navlab import claims as C
from navlab.experiments.base import Experiment, ExperimentResult
from navlab.papers import side_by_side, table
from navlab.paths import data_path

STUDY = "tu_juang_2023"
MAPS = ("cliff_world", "environment_1", "environment_2")
PAPER_TABLES = {"environment_1": "table2", "environment_2": "table3"}


@dataclass(frozen=True)
class MapSetup:
    """Training set-up for one map (the same at every budget; the episodes are :class:`Ch01Config`'s).

    Attributes:
        map_name: a file in ``data/maps/`` without ``.txt``.
        alpha, gamma, epsilon, epsilon_decay, epsilon_min: see :class:`~navlab.agents.tabular.TabularConfig`.
        max_steps: episode step limit (truncation).
    """

    map_name: str
    alpha: float
    gamma: float
    epsilon: float
    epsilon_decay: float = 1.0
    epsilon_min: float = 0.0
    max_steps: int | None = None

    def env(self, rewards: GridRewards | None = None) -> GridWorld:
        return GridWorld.from_file(data_path("maps", f"{self.map_name}.txt"), rewards=rewards,
                                   max_steps=self.max_steps)

    def hyperparameters(self) -> dict:
        return {"alpha": self.alpha, "gamma": self.gamma, "epsilon": self.epsilon,
                "epsilon_decay": self.epsilon_decay, "epsilon_min": self.epsilon_min}

    def episodes(self, budget: str | None = None) -> int:
        """Training episodes of this map at ``budget`` (``CONFIG(budget).episodes[map_name]``).

        A budget-string entry point kept for notebook 01 (``SETUPS["cliff_world"].episodes(BUDGET)``);
        code inside the package reads ``cfg.episodes`` of the config it was given."""
        return CONFIG(budget).episodes[self.map_name]


# The chapter's own parameters. The paper gives no α, γ or ε for §5.1; these are ours, chosen once
# so that training converges within the quick budget, and never tuned toward the paper's numbers.
# Cliff world: Sutton & Barto's classic set-up (constant ε = 0.1, undiscounted), with α = 0.1
# so that SARSA's noisy on-policy targets settle; even so, after 1 000 episodes SARSA's greedy path
# kept fully off the edge in only 4 of 10 seeds, after 3 000 in 7 of 10 (quick uses 3 000).
# Environments 1–2: a larger world needs more exploration early and less late: ε decays.
SETUPS: dict[str, MapSetup] = {
    "cliff_world": MapSetup("cliff_world", alpha=0.1, gamma=1.0, epsilon=0.1),
    "environment_1": MapSetup("environment_1", alpha=0.5, gamma=0.99, epsilon=0.1, epsilon_decay=0.997,
                              epsilon_min=0.01, max_steps=1000),
    "environment_2": MapSetup("environment_2", alpha=0.5, gamma=0.99, epsilon=0.1, epsilon_decay=0.997,
                              epsilon_min=0.01, max_steps=1000),
}


@dataclass(frozen=True)
class Ch01Config:
    """The chapter's sizes at one budget (:data:`CONFIG` holds one per budget).

    Attributes:
        episodes: training episodes per run, by map name (every key of :data:`SETUPS`).
        seeds: the default seeds of ``run``.
        panel_episodes: episodes the widget panel (:mod:`navlab.widgets.ch01`) trains for: a click
            should answer in seconds.
        budget: the budget this config was made for (``"custom"`` for one built by hand); a label,
            left out of comparisons.
    """

    episodes: Mapping[str, int] = field(hash=False)
    seeds: tuple[int, ...]
    panel_episodes: int
    budget: str = field(default="custom", compare=False)


CONFIG: PerBudget[Ch01Config] = PerBudget(
    smoke=Ch01Config(episodes={"cliff_world": 500, "environment_1": 800, "environment_2": 800},
                     seeds=(0, 1), panel_episodes=150, budget="smoke"),
    quick=Ch01Config(episodes={"cliff_world": 3000, "environment_1": 1500, "environment_2": 1500},
                     seeds=tuple(range(10)), panel_episodes=800, budget="quick"),
    full=Ch01Config(episodes={"cliff_world": 10000, "environment_1": 5000, "environment_2": 5000},
                    seeds=tuple(range(30)), panel_episodes=3000, budget="full"),
)


def default_seeds(budget: str | None = None) -> list[int]:
    """The default seeds at ``budget``: ``CONFIG(budget).seeds`` as a list."""
    return list(CONFIG(budget).seeds)


SEEDS = default_seeds
"""Alias of :func:`default_seeds`: the budget-string entry point notebook 01 calls (``ch01.SEEDS(BUDGET)``)."""


def train_one(setup: MapSetup, algorithm: str, seed: int, cfg: Ch01Config,
              rewards: GridRewards | None = None) -> tuple[GridWorld, TabularResult]:
    """Train ``algorithm`` (``"q_learning"`` or ``"sarsa"``) on one map with one seed, for
    ``cfg.episodes[setup.map_name]`` episodes."""
    env = setup.env(rewards)
    agent = ALGORITHMS[algorithm]
    result = agent(env, episodes=cfg.episodes[setup.map_name], seed=seed, **setup.hyperparameters())
    return env, result


def summarise(env: GridWorld, result: TabularResult) -> dict:
    """One row of the summary table for a trained agent."""
    path = result.greedy_path(env)
    reached = path[-1] == env.goal
    bfs = bfs_shortest_path(env)
    bfs_len = len(bfs) - 1 if bfs else np.nan
    length = len(path) - 1 if reached else np.nan
    return {
        "map": env.name, "algorithm": result.algorithm, "seed": result.seed,
        "path_length": length, "reached_goal": reached, "bfs_length": bfs_len,
        "cliff_side_cells": cliff_side_cells(env, path) if "C" in env._kind else np.nan,
        "excess_steps": length - bfs_len,
        "episodes_to_convergence": result.episodes_to_convergence(),
        "episodes": len(result.history),
        "train_time_s": result.wall_time,
        "train_steps": int(result.history["steps"].sum()),
        "final_return": float(result.history["return"].tail(max(1, len(result.history) // 10)).mean()),
    }


def cliff_side_cells(env: GridWorld, path: Sequence[tuple[int, int]]) -> int:
    """How many cells of ``path`` (after the start) are free cells next to a cliff cell.

    The safe-path effect in one number: Q-learning's greedy path on the cliff world runs along the
    cliff (many such cells), SARSA's keeps a row away (few or none).
    """
    count = 0
    for r, c in path[1:]:
        if env.kind((r, c)) != ".":
            continue
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < env.n_rows and 0 <= cc < env.n_cols and env.kind((rr, cc)) == "C":
                count += 1
                break
    return count


def cliff_rows_used(path: Sequence[tuple[int, int]], env: GridWorld) -> set[int]:
    """Rows a path uses between the start and goal columns (the cells above the cliff)."""
    lo, hi = sorted((env.start[1], env.goal[1]))
    return {r for r, c in path if lo < c < hi}


MAP_LABELS = {"cliff_world": "cliff world", "environment_1": "Environment 1", "environment_2": "Environment 2"}


def _paper_values(map_name: str) -> dict[str, dict[str, float]] | None:
    """The paper's path length and exploration time per algorithm for ``map_name`` (None: no table)."""
    if map_name not in PAPER_TABLES:
        return None
    paper = table(STUDY, PAPER_TABLES[map_name]).set_index("algorithm")
    return {a: paper.loc[a].to_dict() for a in paper.index}


def claims(summary: pd.DataFrame) -> pd.DataFrame:
    """The paper's claims judged on our per-seed numbers (schema of :mod:`navlab.claims`).

    Each comparison is decided by :func:`navlab.claims.greater` over seeds, so a difference inside
    the spread over seeds is ``undetermined``, never ``yes``. A seed whose greedy path misses the
    goal has no path length (dropped); one that never converges counts as converging at the last
    episode (a lower bound that favours it).
    """
    rows = []
    for m, g in summary.groupby("map", sort=False):
        label = MAP_LABELS.get(m, m)
        by = g.groupby("algorithm")
        ql, sa = by.get_group("q_learning"), by.get_group("sarsa")
        paper = _paper_values(m)
        names = ("Q-learning", "SARSA")
        if g["cliff_side_cells"].notna().any():
            rows.append(C.claim(
                f"{label}: SARSA's greedy path keeps off the cliff edge, Q-learning's runs along it (Figs. 16-17)",
                "SARSA takes the safe path, Q-learning the optimal one beside the cliff (Figs. 16-17)",
                f"cells beside the cliff: Q-learning {C.fmt_spread(ql['cliff_side_cells'], '{:.1f}')}, "
                f"SARSA {C.fmt_spread(sa['cliff_side_cells'], '{:.1f}')}",
                C.greater(ql["cliff_side_cells"], sa["cliff_side_cells"], names=names)))
        q_len, s_len = ql["path_length"], sa["path_length"]
        paper_len = (f"Q-learning {paper['q_learning']['path_length']:g}, SARSA {paper['sarsa']['path_length']:g} steps"
                     if paper else "Q-learning finds the shorter path")
        len_decision = (C.greater(q_len, s_len, names=names, higher_is_better=False)
                        if q_len.notna().any() and s_len.notna().any()
                        else C.undetermined("rule: path lengths over seeds; no greedy path of one algorithm "
                                            "reached the goal at this budget"))
        rows.append(C.claim(
            f"{label}: Q-learning's greedy path is shorter than SARSA's",
            paper_len,
            f"Q-learning {_fmt_or_none(q_len)} steps (goal {int(ql['reached_goal'].sum())}/{len(ql)} seeds), "
            f"SARSA {_fmt_or_none(s_len)} (goal {int(sa['reached_goal'].sum())}/{len(sa)}); BFS {g['bfs_length'].iloc[0]:.0f}",
            len_decision))
        episodes = float(g["episodes"].iloc[0])
        q_conv = ql["episodes_to_convergence"].fillna(episodes)
        s_conv = sa["episodes_to_convergence"].fillna(episodes)
        rows.append(C.claim(
            f"{label}: Q-learning converges in fewer episodes than SARSA",
            "Q-learning converges faster (§5.1; its own §3.7 says the opposite)",
            f"episodes to convergence: Q-learning {C.fmt_spread(q_conv, '{:.0f}')}, SARSA {C.fmt_spread(s_conv, '{:.0f}')} "
            f"(never converged counted as {episodes:.0f})",
            C.greater(q_conv, s_conv, names=names, higher_is_better=False)))
        paper_t = (f"exploration time Q-learning {paper['q_learning']['exploration_time_min']:g} min, "
                   f"SARSA {paper['sarsa']['exploration_time_min']:g} min" if paper else "not reported")
        # exploration time is judged on the environment steps of training: the time a simulated robot spends
        # exploring is its steps, and a step count is exact and the same on any machine; compute seconds are
        # shown beside it (they measure the implementation: the compiled episode made them ~50x smaller)
        rows.append(C.claim(
            f"{label}: Q-learning needs less exploration time than SARSA",
            paper_t,
            f"training steps: Q-learning {C.fmt_spread(ql['train_steps'], '{:.0f}')}, SARSA "
            f"{C.fmt_spread(sa['train_steps'], '{:.0f}')} (compute: {C.fmt_spread(ql['train_time_s'], '{:.3f}')} s vs "
            f"{C.fmt_spread(sa['train_time_s'], '{:.3f}')} s; only the direction is comparable with the paper's minutes)",
            C.greater(ql["train_steps"], sa["train_steps"], names=names, higher_is_better=False)))
    return C.claims_table(rows)


def _fmt_or_none(values: pd.Series) -> str:
    return C.fmt_spread(values, "{:.1f}") if values.notna().any() else "none reached the goal"


def compare_with_paper(summary: pd.DataFrame, budget: str, seeds: Sequence[int]) -> dict[str, pd.DataFrame]:
    """Tables 2 and 3 of the paper beside ours (path length; the paper's exploration time shown
    for reference, ours being compute time)."""
    out = {}
    for m, name in PAPER_TABLES.items():
        paper = table(STUDY, name)
        ours = summary[summary["map"] == m]
        out[f"{name}_{m}"] = side_by_side(
            ours, paper, keys=["map", "algorithm"],
            metrics=["path_length", "reached_goal", "episodes_to_convergence", "train_time_s"],
            paper_only=["exploration_time_min"], budget=budget, seeds=seeds)
    return out


def run(budget: str | None = None, seeds: Sequence[int] | None = None, progress: bool = True,
        maps: Sequence[str] = MAPS, figures: bool = True) -> ExperimentResult:
    """Run chapter 01: both algorithms on ``maps`` over ``seeds``.

    Returns ``claims`` (the paper's claims judged on this run), tables ``summary`` (one row per
    map, algorithm and seed), ``table2_environment_1`` and ``table3_environment_2`` (ours beside the paper's); figures of
    learning curves, paths and Q-tables; and in ``extra`` the trained results by
    ``(map, algorithm, seed)``.
    """
    cfg = CONFIG(budget)
    budget = cfg.budget
    seeds = list(cfg.seeds if seeds is None else seeds)
    unknown = [m for m in maps if m not in SETUPS]
    if unknown:
        raise ValueError(f"unknown map(s) {unknown}; chapter 01 maps are {list(SETUPS)}")
    jobs = [(m, a, s) for m in maps for a in ALGORITHMS for s in seeds]
    results: dict[tuple[str, str, int], TabularResult] = {}
    envs: dict[str, GridWorld] = {}
    rows = []
    for m, a, s in tqdm(jobs, desc="ch01 runs", disable=not progress):
        env, res = train_one(SETUPS[m], a, s, cfg)
        envs[m] = env
        results[(m, a, s)] = res
        rows.append(summarise(env, res))
    summary = pd.DataFrame(rows)
    out = ExperimentResult("ch01", budget, seeds, claims=claims(summary))
    out.tables["summary"] = summary
    if any(m in maps for m in PAPER_TABLES):
        out.tables.update(compare_with_paper(summary[summary["map"].isin(PAPER_TABLES)], budget, seeds)
                          if set(PAPER_TABLES) <= set(maps) else {})
    out.extra.update(results=results, envs=envs)
    if figures:
        from navlab.plotting.ch01 import plot_grid, plot_learning_curves

        for m in maps:
            hist = {a: [results[(m, a, s)].history for s in seeds] for a in ALGORITHMS}
            out.figures[f"learning_curves_{m}"] = plot_learning_curves(hist, title=m)
            env, first = envs[m], seeds[0]
            paths = {a: results[(m, a, first)].greedy_path(env) for a in ALGORITHMS}
            paths["bfs"] = bfs_shortest_path(env) or []
            out.figures[f"paths_{m}"] = plot_grid(env, paths=paths, title=f"{m}: greedy paths (seed {first})")
            out.figures[f"qtables_{m}"] = plot_q_tables(env, {a: results[(m, a, first)] for a in ALGORITHMS})
    return out


def plot_q_tables(env: GridWorld, results: dict[str, TabularResult]):
    """Q-table heat maps with greedy arrows, one panel per algorithm (cf. Figs. 27 and 30)."""
    import matplotlib.pyplot as plt

    from navlab.plotting.ch01 import plot_grid

    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.6 if env.n_rows > 10 else 2.6))
    for ax, (algo, res) in zip(np.atleast_1d(axes), results.items()):
        plot_grid(env, q=res.q, ax=ax, title=f"{env.name}: {algo} Q-table (seed {res.seed})")
    fig.tight_layout()
    return fig


EXPERIMENT = Experiment(
    name="ch01",
    title="Q-learning vs SARSA on grid worlds (Tu & Juang 2023, §5.1, Tables 2–3)",
    study=STUDY,
    run=run,
    key_figures=("paths_cliff_world", "learning_curves_cliff_world", "paths_environment_1"),
    default_seeds=default_seeds,
)


# --------------------------------------------------------------------------- the Bellman equations on the map's model
# (chapter 01, section 1b, Exercise 1b and the ε panel: exact values, no training)
@dataclass(frozen=True)
class TabularModel:
    """The deterministic transition model of a :class:`GridWorld`, one entry per (state, action).

    Attributes:
        next_state: ``(n_states, 4)`` int, the state reached (the start after a cliff).
        reward: ``(n_states, 4)`` float, the reward of that move (the paper's rules).
        terminal: ``(n_states, 4)`` bool, whether the move ends the episode (goal or obstacle).
    """

    next_state: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray


def tabular_model(env: GridWorld) -> TabularModel:
    """Read ``env.move`` for every cell and action into arrays (the model the Bellman equations use)."""
    n = env.n_states
    nxt = np.zeros((n, 4), dtype=int)
    rew = np.zeros((n, 4))
    term = np.zeros((n, 4), dtype=bool)
    for s in range(n):
        for a in range(4):
            cell, r, t, _ = env.move(env.cell_of(s), a)
            nxt[s, a], rew[s, a], term[s, a] = env.state_of(cell), r, t
    return TabularModel(nxt, rew, term)


def _bellman_backup(q: np.ndarray, model: TabularModel, gamma: float, policy: np.ndarray | None = None) -> np.ndarray:
    """One sweep of a Bellman equation over every (s, a) (the reference for Exercise 1b).

    ``policy`` ``(n_states, 4)``: q_π, ``r + γ Σ_a' π(a'|s') q(s', a')``; ``None``: q_*,
    ``r + γ max_a' q(s', a')``. After a terminal move the value is ``r`` (nothing follows)."""
    q_next = q[model.next_state]  # (n, 4, 4): q(s', ·) for each (s, a)
    if policy is None:
        follow = q_next.max(axis=-1)
    else:
        follow = (policy[model.next_state] * q_next).sum(axis=-1)
    return model.reward + gamma * np.where(model.terminal, 0.0, follow)


def epsilon_greedy_policy(q: np.ndarray, epsilon: float) -> np.ndarray:
    """``(n_states, 4)`` probabilities of the ε-greedy policy of ``q`` (ties share 1 − ε)."""
    from navlab.agents.tabular import epsilon_greedy_probabilities

    return np.stack([epsilon_greedy_probabilities(row, epsilon) for row in q])


def solve_q(env: GridWorld, gamma: float = 1.0, epsilon: float | None = None, tol: float = 1e-8,
            max_sweeps: int = 200_000) -> np.ndarray:
    """Exact action values on ``env`` by repeating Bellman sweeps until they stop changing.

    ``epsilon=None``: q_*, the fixed point of the optimality equation — what Q-learning's target
    (Eq. 6) estimates whatever ε it explores with. A number: the fixed point of
    ``q = r + γ Σ π_ε(a'|s') q(s', a')`` with π_ε ε-greedy in ``q`` itself — the best ε-greedy
    policy's values, which is what SARSA's target (Eq. 8) estimates when it keeps exploring with
    that ε. Returns an ``(n_states, 4)`` array. Raises ``RuntimeError`` if ``max_sweeps`` pass first.
    """
    model = tabular_model(env)
    q = np.zeros((env.n_states, 4))
    for _ in range(int(max_sweeps)):
        policy = None if epsilon is None else _eps_policy_fast(q, float(epsilon))
        new = _bellman_backup(q, model, gamma, policy)
        if np.max(np.abs(new - q)) < tol:
            return new
        q = new
    raise RuntimeError(f"the Bellman sweeps did not settle within {max_sweeps} sweeps (gamma={gamma}, epsilon={epsilon})")


def _eps_policy_fast(q: np.ndarray, epsilon: float) -> np.ndarray:
    """Vectorised :func:`epsilon_greedy_policy` (same probabilities; ties share 1 − ε)."""
    best = q == q.max(axis=1, keepdims=True)
    return epsilon / q.shape[1] + (1.0 - epsilon) * best / best.sum(axis=1, keepdims=True)


def values_beside_cliff(env: GridWorld, epsilon: float, gamma: float = 1.0) -> pd.DataFrame:
    """State values ``max_a q(s, a)`` of the cells in the rows above the cliff, for what Q-learning
    learns (q_*) and what SARSA learns with a constant ``epsilon`` (the best ε-greedy policy's q),
    with each one's greedy path. Columns: ``row, col, q_learning, sarsa``; ``attrs['paths']``."""
    from navlab.agents.tabular import greedy_path

    q_star, q_eps = solve_q(env, gamma), solve_q(env, gamma, epsilon)
    rows = []
    cliff_row = max(r for r in range(env.n_rows) if "C" in env.rows[r])
    for r in range(cliff_row):
        for c in range(env.n_cols):
            s = env.state_of((r, c))
            rows.append({"row": r, "col": c, "q_learning": float(q_star[s].max()), "sarsa": float(q_eps[s].max())})
    out = pd.DataFrame(rows)
    out.attrs["paths"] = {"q_learning": greedy_path(q_star, env), "sarsa": greedy_path(q_eps, env)}
    out.attrs["epsilon"] = float(epsilon)
    return out
