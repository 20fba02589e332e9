"""Chapter 01 widget panel: change the reward rules and hyperparameters, train both agents, compare.

The callback behind the "train both" button is :func:`train_both`, a plain function; the panel only
collects slider values and shows the figure it returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt

from navlab.agents.classical import bfs_shortest_path
from navlab.agents.tabular import ALGORITHMS, TabularResult
from navlab.envs.gridworld import GridRewards, GridWorld
from navlab.experiments.ch01 import CONFIG, SETUPS
from navlab.plotting.ch01 import plot_grid, plot_learning_curves

@dataclass
class PanelRun:
    """What one click produces: both trained agents, the env, and the figure."""

    env: GridWorld
    results: dict[str, TabularResult]
    figure: object

    def path_lengths(self) -> dict[str, float]:
        """Greedy path length per algorithm (NaN when it does not reach the goal)."""
        out = {}
        for algo, res in self.results.items():
            path = res.greedy_path(self.env)
            out[algo] = float(len(path) - 1) if path[-1] == self.env.goal else float("nan")
        return out


def train_both(map_name: str = "cliff_world", *, step: float = -1.0, obstacle: float = -200.0,
               goal: float = 100.0, cliff: float = -100.0, alpha: float | None = None,
               gamma: float | None = None, epsilon: float | None = None, episodes: int | None = None,
               seed: int = 0, budget: str | None = None) -> PanelRun:
    """Train Q-learning and SARSA on ``map_name`` with the given rewards and hyperparameters.

    Hyperparameters left ``None`` take the chapter's values for that map (``SETUPS``); episodes
    default to the budget's ``panel_episodes`` (:class:`~navlab.experiments.ch01.Ch01Config`). Returns
    the runs and a figure with both greedy paths (and BFS) over the map, and both learning curves.
    """
    if map_name not in SETUPS:
        raise ValueError(f"unknown map {map_name!r}; choose one of {list(SETUPS)}")
    setup = SETUPS[map_name]
    rewards = GridRewards(step=step, obstacle=obstacle, goal=goal, cliff=cliff)
    env = setup.env(rewards)
    hp = setup.hyperparameters()
    hp.update({k: v for k, v in (("alpha", alpha), ("gamma", gamma), ("epsilon", epsilon)) if v is not None})
    n = int(episodes) if episodes is not None else CONFIG(budget).panel_episodes
    results = {name: fn(env, episodes=n, seed=seed, **hp) for name, fn in ALGORITHMS.items()}
    return PanelRun(env, results, comparison_figure(env, results))


def comparison_figure(env: GridWorld, results: dict[str, TabularResult]):
    """Greedy paths over the map (left) and learning curves (right)."""
    fig = plt.figure(figsize=(13, 4.2))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.4])
    ax_map = fig.add_subplot(grid[:, 0])
    paths = {a: r.greedy_path(env) for a, r in results.items()}
    paths["bfs"] = bfs_shortest_path(env) or []
    lengths = ", ".join(f"{a} {len(p) - 1 if p and p[-1] == env.goal else '—'}" for a, p in paths.items())
    plot_grid(env, paths=paths, ax=ax_map, title=f"{env.name}: greedy paths ({lengths} steps)")
    curves = plot_learning_curves({a: [r.history] for a, r in results.items()}, title=env.name)
    # move the two learning-curve axes into this figure: simplest is to redraw their lines
    for i, src in enumerate(curves.axes):
        ax = fig.add_subplot(grid[i, 1])
        for line in src.get_lines():
            ax.plot(line.get_xdata(), line.get_ydata(), color=line.get_color(), label=line.get_label())
        ax.set_ylabel(src.get_ylabel())
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=8)
        else:
            ax.set_xlabel("episode")
    plt.close(curves)
    fig.tight_layout()
    return fig


def panel(budget: str | None = None):
    """The interactive panel: reward sliders, α/γ/ε sliders, a map chooser and "train both".

    Returns the ipywidgets container; ``container.train()`` runs the same callback as the button.
    """
    import ipywidgets as W
    from IPython.display import display

    style = {"description_width": "80px"}
    map_choice = W.Dropdown(options=list(SETUPS), value="cliff_world", description="map", style=style)
    sliders = {
        "step": W.FloatSlider(value=-1, min=-10, max=0, step=0.5, description="step", style=style),
        "obstacle": W.FloatSlider(value=-200, min=-500, max=0, step=10, description="obstacle", style=style),
        "goal": W.FloatSlider(value=100, min=0, max=500, step=10, description="goal", style=style),
        "cliff": W.FloatSlider(value=-100, min=-500, max=0, step=10, description="cliff", style=style),
        "alpha": W.FloatSlider(value=0.1, min=0.01, max=1.0, step=0.01, description="α", style=style),
        "gamma": W.FloatSlider(value=1.0, min=0.5, max=1.0, step=0.01, description="γ", style=style),
        "epsilon": W.FloatSlider(value=0.1, min=0.0, max=0.5, step=0.01, description="ε", style=style),
    }
    episodes = W.IntSlider(value=CONFIG(budget).panel_episodes, min=50, max=5000, step=50,
                           description="episodes", style=style)
    seed = W.IntText(value=0, description="seed", style=style)
    button = W.Button(description="train both", button_style="primary", icon="play")
    out = W.Output()

    def _use_map_defaults(change=None):
        setup = SETUPS[map_choice.value]
        sliders["alpha"].value, sliders["gamma"].value = setup.alpha, setup.gamma
        sliders["epsilon"].value = setup.epsilon

    def _train(_button=None):
        with out:
            out.clear_output(wait=True)
            run = train_both(map_choice.value, episodes=episodes.value, seed=seed.value,
                             **{k: s.value for k, s in sliders.items()})
            display(run.figure)
            plt.close(run.figure)
        return run

    map_choice.observe(_use_map_defaults, names="value")
    button.on_click(_train)
    rewards_box = W.VBox([W.HTML("<b>reward rules</b>")] + [sliders[k] for k in ("step", "obstacle", "goal", "cliff")])
    hp_box = W.VBox([W.HTML("<b>learning</b>")] + [sliders[k] for k in ("alpha", "gamma", "epsilon")] + [episodes])
    ui = W.VBox([W.HBox([map_choice, seed, button]), W.HBox([rewards_box, hp_box]), out])
    ui.add_class("navlab-panel")  # the browser test finds panels by this class (CONTRIBUTING.md)
    ui.train = _train
    return ui


# --------------------------------------------------------------------------- feel it first: ε and the values by the cliff
def epsilon_values(epsilon: float = 0.1, gamma: float = 1.0):
    """Callback of :func:`epsilon_panel`: the exact values next to the cliff of what Q-learning
    learns (q_*) and what SARSA learns at a constant ``epsilon`` (no training: Bellman sweeps,
    :func:`navlab.experiments.ch01.values_beside_cliff`). Returns ``(figure, values)``."""
    from navlab.experiments.ch01 import values_beside_cliff
    from navlab.plotting.ch01 import plot_values_beside_cliff

    if not 0.0 <= float(epsilon) <= 1.0:
        raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
    env = SETUPS["cliff_world"].env()
    values = values_beside_cliff(env, float(epsilon), gamma)
    return plot_values_beside_cliff(env, values), values


def epsilon_panel():
    """Drag ε: the cliff world's values and greedy paths for Q-learning and SARSA, recomputed
    exactly at once (tens of ms). Returns the ipywidgets container."""
    import ipywidgets as W
    from IPython.display import display

    eps = W.FloatSlider(value=0.1, min=0.0, max=0.5, step=0.01, description="ε", continuous_update=False)
    out = W.Output()

    def redraw(_=None):
        with out:
            out.clear_output(wait=True)
            fig, values = epsilon_values(eps.value)
            display(fig)
            plt.close(fig)
            beside = values[values["row"] == values["row"].max()]
            print(f"mean value beside the cliff: Q-learning {beside['q_learning'].mean():.1f}, "
                  f"SARSA {beside['sarsa'].mean():.1f}")

    eps.observe(redraw, names="value")
    redraw()
    ui = W.VBox([eps, out]).add_class("navlab-panel")
    ui.redraw = redraw
    return ui
