"""Widget panels of chapter 04. The callbacks are plain functions (tests call them directly);
the ``*_panel`` functions only wire them to ipywidgets. The exercise checks are in
:mod:`navlab.exercises.ch04`.

* :func:`reward_field` / :func:`on_reward_change`: the per-step reward (Eqs. 10-11) an agent would
  get at every position of a scenario map while moving on a given course.
* :func:`compare_agents` / :func:`on_agents_change`: pretrained ``C_i_j`` agents side by side, on
  the same evaluation variations: trajectories and metrics.
"""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from navlab.envs.usv import RewardConfigError
# the computation behind the panels lives in the simulator, experiment and plotting layers; re-exported
# here because the notebook and the panels call them by these names
from navlab.envs.usv.reward_field import reward_field, scripted_returns
from navlab.experiments.ch04 import evaluate_side_by_side  # noqa: F401
from navlab.plotting.ch04 import side_by_side_figure  # noqa: F401


def on_reward_change(gamma_oa: float, gamma_tc: float, delta: float, beta: float, course_deg: float | None = None,
                     scenario: str = "CA1", layout_seed: int = 3):
    """Slider callback: a figure of the reward field, or a string naming the bad weight."""
    from navlab.plotting.ch04 import reward_field as plot_field

    try:
        field = reward_field(gamma_oa, gamma_tc, delta, beta, scenario=scenario, course_deg=course_deg,
                             layout_seed=layout_seed)
    except RewardConfigError as err:
        return f"invalid weights: {err}"
    return plot_field(field)


def episode_readout(gamma_oa: float, gamma_tc: float, delta: float, beta: float, scenario: str = "CA1",
                    layout_seed: int = 3) -> pd.DataFrame:
    """The reward panel's per-episode read-out: returns of the straight path and of detours under
    these weights (:func:`navlab.envs.usv.reward_field.scripted_returns`)."""
    return scripted_returns(gamma_oa, gamma_tc, delta, beta, scenario=scenario, layout_seed=layout_seed)


def reward_panel(scenario: str = "CA1"):
    """Sliders for γ_OA, γ_TC, δ, β and the course; redraws the reward field live, with the
    per-episode return of a few scripted paths (:func:`episode_readout`)."""
    import ipywidgets as W
    import matplotlib.pyplot as plt
    from IPython.display import display

    out = W.Output()
    s = {
        "gamma_oa": W.FloatLogSlider(value=1.0, base=10, min=-2, max=1, step=0.05, description="γ_OA"),
        "gamma_tc": W.FloatLogSlider(value=0.05, base=10, min=-3, max=0, step=0.05, description="γ_TC"),
        "delta": W.FloatSlider(value=5.0, min=0.0, max=20.0, step=0.5, description="δ"),
        "beta": W.FloatSlider(value=25.0, min=1.0, max=60.0, step=1.0, description="β [m]"),
        "course_deg": W.FloatSlider(value=0.0, min=-180, max=180, step=5, description="course [°]"),
        "layout_seed": W.IntSlider(value=3, min=0, max=20, description="variation"),
    }

    def redraw(_=None):
        with out:
            out.clear_output(wait=True)
            res = on_reward_change(scenario=scenario, **{k: w.value for k, w in s.items()})
            display(res if not isinstance(res, str) else W.HTML(f"<b>{res}</b>"))
            if not isinstance(res, str):
                plt.close(res)
                ro = episode_readout(scenario=scenario, **{k: w.value for k, w in s.items() if k != "course_deg"})
                print("per-episode return of scripted paths under these weights (not a policy):")
                display(ro.round(2))

    for w in s.values():
        w.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox(list(s.values())[:3]), W.HBox(list(s.values())[3:]), out]).add_class("navlab-panel")


def compare_agents(names: Sequence[str], scenario: str = "CA1", n_episodes: int = 4, seed: int = 0
                   ) -> tuple[object, pd.DataFrame]:
    """Pretrained agents side by side on the same ``n_episodes`` evaluation variations.

    Returns ``(figure, metrics)``: :func:`side_by_side_figure` of :func:`evaluate_side_by_side`
    and its metrics table.
    """
    paths, metrics = evaluate_side_by_side(names, scenario, n_episodes, seed)
    return side_by_side_figure(paths), metrics


def on_agents_change(names: Sequence[str], scenario: str = "CA1", n_episodes: int = 4, seed: int = 0):
    """Picker callback: ``(figure, metrics)`` or a message when nothing is picked."""
    if not names:
        return "pick one or more agents"
    return compare_agents(names, scenario=scenario, n_episodes=n_episodes, seed=seed)


def agent_picker_panel(scenario: str = "CA1", n_episodes: int = 4, seed: int = 0):
    """Pick pretrained agents; shows their trajectories and metrics side by side."""
    import ipywidgets as W
    from IPython.display import display

    from navlab.envs.usv import grid_names

    pick = W.SelectMultiple(options=grid_names(), value=("C_1_1", "C_3_1"), description="agents", rows=9)
    scen = W.Dropdown(options=["CA1", "CA2", "CA3"], value=scenario, description="scenario")
    out = W.Output()

    def redraw(_=None):
        with out:
            out.clear_output(wait=True)
            res = on_agents_change(list(pick.value), scen.value, n_episodes, seed)
            if isinstance(res, str):
                display(W.HTML(f"<b>{res}</b>"))
            else:
                display(res[1].round(2))
                display(res[0])

    pick.observe(redraw, names="value")
    scen.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox([pick, scen]), out]).add_class("navlab-panel")

