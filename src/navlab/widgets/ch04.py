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

import numpy as np
import pandas as pd

from navlab.envs.usv import RewardConfig, RewardConfigError, reward_terms, sample_layout, scenario_config


def reward_field(gamma_oa: float, gamma_tc: float, delta: float = 5.0, beta: float = 25.0,
                 scenario: str = "CA1", course_deg: float | None = None, layout_seed: int = 3,
                 resolution: int = 81) -> dict:
    """The reward R_TC + R_OA (Eqs. 10, 11) over the map of one scenario variation.

    Args:
        gamma_oa, gamma_tc, delta, beta: the weights (validated by :class:`RewardConfig`).
        scenario: "CA1" | "CA2" | "CA3" (dynamic obstacles are frozen at their start positions).
        course_deg: the WAM-V's course over ground in degrees (world frame); ``None`` means the
            start->target direction.
        layout_seed: which scenario variation (buoy placement) to draw.
        resolution: grid points per axis.

    Returns:
        dict with ``x, y`` (1-D, m), ``reward, target_course, obstacle_avoidance`` (2-D, per step),
        ``obstacles`` (k, 2), ``target``, ``start``, ``title``.
    """
    cfg = RewardConfig(gamma_oa=gamma_oa, gamma_tc=gamma_tc, delta=delta, beta=beta)
    if resolution < 5:
        raise ValueError(f"resolution must be >= 5 grid points, got {resolution}")
    sc = scenario_config(scenario)
    lay = sample_layout(sc, np.random.default_rng(layout_seed))
    obstacles = np.vstack([lay.buoys, lay.vessel_pos]).reshape(-1, 2)
    half = min(sc.workspace_radius, 110.0)
    x = np.linspace(-half, half, resolution)
    y = np.linspace(-half, half, resolution)
    X, Y = np.meshgrid(x, y)
    course = np.arctan2(*(lay.target - lay.start)[::-1]) if course_deg is None else np.deg2rad(course_deg)
    bearing = np.arctan2(lay.target[1] - Y, lay.target[0] - X)
    chi = course - bearing
    d = np.hypot(X[..., None] - obstacles[:, 0], Y[..., None] - obstacles[:, 1])
    terms = reward_terms(chi, d, cfg)
    total = terms.target_course + terms.obstacle_avoidance
    outside = np.hypot(X, Y) > sc.workspace_radius
    total = np.where(outside, np.nan, total)
    return {"x": x, "y": y, "reward": total, "target_course": terms.target_course,
            "obstacle_avoidance": terms.obstacle_avoidance, "obstacles": obstacles, "target": lay.target,
            "start": lay.start,
            "title": f"{scenario}: γ_OA={gamma_oa:g}, γ_TC={gamma_tc:g}, δ={delta:g}, β={beta:g}"}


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


def reward_panel(scenario: str = "CA1"):
    """Sliders for γ_OA, γ_TC, δ, β and the course; redraws the reward field live."""
    import ipywidgets as W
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

    for w in s.values():
        w.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox(list(s.values())[:3]), W.HBox(list(s.values())[3:]), out]).add_class("navlab-panel")


def evaluate_side_by_side(names: Sequence[str], scenario: str = "CA1", n_episodes: int = 4, seed: int = 0
                          ) -> tuple[dict[str, list[dict]], pd.DataFrame]:
    """Pretrained agents (user-trained first, else shipped) evaluated on the same ``n_episodes``
    evaluation variations of ``scenario``.

    Returns ``(paths, metrics)``: per agent the recorded episodes (``ch04.evaluate``'s
    ``keep_paths``), and :func:`navlab.experiments.ch04.summarise`'s table (outcome percentages,
    mean velocity and minimum distance per agent).
    """
    from navlab.experiments import ch04

    names = list(names)
    if not names:
        raise ValueError("pick at least one agent, e.g. ['C_1_1', 'C_3_1']")
    if n_episodes < 1:
        raise ValueError("n_episodes must be >= 1")
    frames, recs = [], {}
    for n in names:
        model = ch04.load_agent(scenario, n, seed)
        ep = ch04.evaluate(model, scenario, ch04.reward_for(n), n_episodes, keep_paths=n_episodes)
        recs[n] = ep.attrs["paths"]
        ep.attrs = {}
        ep.insert(0, "seed", seed)
        ep.insert(0, "name", n)
        frames.append(ep)
    return recs, ch04.summarise(pd.concat(frames, ignore_index=True))


def side_by_side_figure(paths: dict[str, list[dict]], max_episodes: int = 4):
    """One row of trajectories per agent (at most ``max_episodes`` columns)."""
    from matplotlib.figure import Figure

    from navlab.plotting.ch04 import draw_episode

    names = list(paths)
    k = min(max(len(p) for p in paths.values()), max_episodes)
    fig = Figure(figsize=(2.8 * k, 2.9 * len(names)))
    for r, n in enumerate(names):
        for c in range(min(k, len(paths[n]))):
            ax = fig.add_subplot(len(names), k, r * k + c + 1)
            draw_episode(ax, paths[n][c])
            ax.set_title(f"{n}, ep {c}", fontsize=8)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("")
            ax.set_ylabel("")
    fig.tight_layout()
    return fig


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

