"""Widget panel of chapter 03. Every callback is a plain function (tests call them directly);
:func:`panel` only wires them to ipywidgets. The exercise checks are in :mod:`navlab.exercises.ch03`.

The panel: an ω2 slider (ω1 = 1 − ω2, the Eq. 6 trade-off), the position of one base station, the
start, and a "short retrain" button. Moving the slider picks the pretrained policies trained at
that ω (:data:`navlab.experiments.ch03.OMEGA_SETTINGS`); moving the BS redraws the live heat map
and flies the pretrained policies (trained on the default layout) in the new city, or, after
"short retrain", agents trained on the new layout at the smoke or quick size.
"""

from __future__ import annotations

from typing import Any, Sequence

from navlab.envs.connectivity_city import START_POINTS, default_scene
from navlab.envs.radio import Scene, heatmap
from navlab.experiments import ch03

OMEGA2_CHOICES = ch03.OMEGA2_CHOICES
# the computation behind the panel lives in the experiment and plotting layers; re-exported here
# because the notebook and the panel call them by these names
from navlab.experiments.ch03 import (fly_pretrained, omega_from_slider, pretrained_agent,  # noqa: E402,F401
                                     retrain_and_fly, scene_with_bs)
from navlab.plotting.ch03 import flights_figure as panel_figure  # noqa: E402,F401
from navlab.plotting.ch03 import flights_summary as summary_text  # noqa: E402,F401


def live_heatmap(scene: Scene, resolution: float = 4.0):
    """``(xs, ys, sinr_db)`` for the panel (4 m by default, 15 625 points, to stay interactive)."""
    return heatmap(scene, resolution)


def panel(budget: str = "quick"):  # pragma: no cover - UI wiring only; callbacks are tested
    """The ipywidgets panel (returns the widget to display)."""
    import ipywidgets as W
    import matplotlib.pyplot as plt
    from IPython.display import display

    base = default_scene()
    w2 = W.SelectionSlider(options=list(OMEGA2_CHOICES), value=0.5, description="ω2 (SINR)")
    bs_i = W.Dropdown(options=[(f"BS {i}", i) for i in range(len(base.base_stations))], value=0,
                      description="move")
    bx = W.IntSlider(value=int(base.base_stations[0].x), min=0, max=500, step=10, description="BS x (m)")
    by = W.IntSlider(value=int(base.base_stations[0].y), min=0, max=500, step=10, description="BS y (m)")
    start = W.Dropdown(options=[(f"[{x:g}, {y:g}]", i) for i, (x, y) in enumerate(START_POINTS)], value=0,
                       description="start")
    retrain = W.Button(description=f"short retrain ({'smoke' if budget == 'smoke' else 'quick'})")
    out = W.Output()
    state: dict[str, Any] = {"retrained": None}

    def redraw(*_):
        with out:
            out.clear_output(wait=True)
            try:
                scene = scene_with_bs(bs_i.value, bx.value, by.value, base)
            except ValueError as err:
                print(f"invalid placement: {err}")
                return
            key = (w2.value, bs_i.value, bx.value, by.value, start.value)
            if state["retrained"] is not None and state["retrained"][0] == key:
                runs, label = state["retrained"][1], "agents retrained on this layout"
            else:
                runs, label = fly_pretrained(w2.value, start.value, scene), "pretrained on the default layout"
            fig = panel_figure(scene, runs, title=f"ω = ({1 - w2.value:g}, {w2.value:g}); {label}")
            display(fig)
            plt.close(fig)
            print(summary_text(runs))

    def on_bs(change):
        b = base.base_stations[bs_i.value]
        bx.value, by.value = int(b.x), int(b.y)

    def on_retrain(_):
        with out:
            print("retraining DQN and A2C on this layout ...")
            scene = scene_with_bs(bs_i.value, bx.value, by.value, base)
            runs = retrain_and_fly(w2.value, start.value, scene,
                                   budget="smoke" if budget == "smoke" else "quick", progress=True)
            state["retrained"] = ((w2.value, bs_i.value, bx.value, by.value, start.value), runs)
        redraw()

    bs_i.observe(on_bs, names="value")
    for w in (w2, bx, by, start):
        w.observe(redraw, names="value")
    retrain.on_click(on_retrain)
    redraw()
    return W.VBox([W.HBox([w2, start]), W.HBox([bs_i, bx, by, retrain]), out]).add_class("navlab-panel")



# --------------------------------------------------------------------------- feel it first: fly a path of your own
def path_through(start: int, waypoints: Sequence[Sequence[float]]) -> list[tuple[float, float]]:
    """The polyline start (Table 5.1 index) → ``waypoints`` → goal centre."""
    from navlab.envs.connectivity_city import GOAL

    return [tuple(START_POINTS[int(start)]), *[tuple(map(float, w)) for w in waypoints], tuple(GOAL)]


def on_path_change(start: int, waypoints: Sequence[Sequence[float]], scene: Scene | None = None, heat=None):
    """Callback of :func:`path_panel`: ``(figure, path)`` for the path start → waypoints → goal, with
    its average and worst SINR and its length (:func:`navlab.experiments.ch03.path_sinr`)."""
    from navlab.plotting.ch03 import path_figure

    scene = scene or default_scene()
    path = ch03.path_sinr(path_through(start, waypoints), scene)
    return path_figure(scene, heat if heat is not None else live_heatmap(scene), path), path


def path_panel():
    """Drag two waypoints of a path from a start to the goal over the live heat map; read its
    average SINR and length at once (no agent, no training). Returns the ipywidgets container."""
    import ipywidgets as W
    import matplotlib.pyplot as plt
    from IPython.display import display

    scene = default_scene()
    heat = live_heatmap(scene)
    kw = dict(min=0, max=500, step=10, continuous_update=False)
    sl = [W.IntSlider(value=100, description="point 1 x", **kw), W.IntSlider(value=200, description="point 1 y", **kw),
          W.IntSlider(value=200, description="point 2 x", **kw), W.IntSlider(value=350, description="point 2 y", **kw)]
    start = W.Dropdown(options=[(f"[{x:g}, {y:g}]", i) for i, (x, y) in enumerate(START_POINTS)], value=0,
                       description="start")
    out = W.Output()

    def redraw(*_):
        with out:
            out.clear_output(wait=True)
            fig, path = on_path_change(start.value, [(sl[0].value, sl[1].value), (sl[2].value, sl[3].value)],
                                       scene, heat)
            display(fig)
            plt.close(fig)
            print(f"length {path['length_m']:.0f} m, average SINR {path['avg_sinr_db']:.1f} dB, "
                  f"worst {path['worst_sinr_db']:.1f} dB")

    for w in (*sl, start):
        w.observe(redraw, names="value")
    redraw()
    ui = W.VBox([W.HBox(sl[:2] + [start]), W.HBox(sl[2:]), out]).add_class("navlab-panel")
    ui.redraw = redraw
    return ui
