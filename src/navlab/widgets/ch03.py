"""Widget panel of chapter 03. Every callback is a plain function (tests call them directly);
:func:`panel` only wires them to ipywidgets. The exercise checks are in :mod:`navlab.exercises.ch03`.

The panel: an ω2 slider (ω1 = 1 − ω2, the Eq. 6 trade-off), the position of one base station, the
start, and a "short retrain" button. Moving the slider picks the pretrained policies trained at
that ω (:data:`navlab.experiments.ch03.OMEGA_SETTINGS`); moving the BS redraws the live heat map
and flies the pretrained policies (trained on the default layout) in the new city, or, after
"short retrain", agents trained on the new layout at the smoke or quick size.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

from navlab.envs.connectivity_city import START_POINTS, default_scene
from navlab.envs.radio import Scene, heatmap
from navlab.experiments import ch03

OMEGA2_CHOICES = tuple(w2 for _, w2 in ch03.OMEGA_SETTINGS)
_AGENTS: dict[tuple[str, int, tuple[float, float]], Any] = {}


def pretrained_agent(algorithm: str, seed: int, omega: tuple[float, float]):
    """The pretrained agent (user-trained first, else shipped), loaded once per session with the
    env-parameter check of ``ch03.load_agent`` and kept in a module-level cache."""
    key = (algorithm, int(seed), tuple(omega))
    if key not in _AGENTS:
        _AGENTS[key] = ch03.load_agent(algorithm, seed, omega)
    return _AGENTS[key]


def omega_from_slider(omega2: float) -> tuple[float, float]:
    """The slider sets ω2; ω1 = 1 − ω2. Only the shipped settings are accepted (others would need
    a retrain), and the error lists them."""
    for w1, w2 in ch03.OMEGA_SETTINGS:
        if math.isclose(float(omega2), w2, abs_tol=1e-9):
            return (w1, w2)
    raise ValueError(f"no pretrained policies at ω2 = {omega2!r}; shipped ω2 values: "
                     f"{', '.join(f'{w:g}' for w in OMEGA2_CHOICES)}")


def scene_with_bs(bs_index: int, x: float, y: float, base: Scene | None = None) -> Scene:
    """The default scene with base station ``bs_index`` moved to (x, y) m (validated by :class:`Scene`:
    a BS inside a building or outside the area raises a ``ValueError`` naming it)."""
    base = base or default_scene()
    if not 0 <= int(bs_index) < len(base.base_stations):
        raise ValueError(f"bs_index must be 0..{len(base.base_stations) - 1}, got {bs_index!r}")
    pos = [(b.x, b.y, b.height) for b in base.base_stations]
    pos[int(bs_index)] = (float(x), float(y), base.base_stations[int(bs_index)].height)
    return base.with_base_stations(pos)


def live_heatmap(scene: Scene, resolution: float = 4.0):
    """``(xs, ys, sinr_db)`` for the panel (4 m by default, 15 625 points, to stay interactive)."""
    return heatmap(scene, resolution)


def fly_pretrained(omega2: float, start: int, scene: Scene | None = None, seed: int = 0) -> list[dict]:
    """Greedy flights of the pretrained DQN and A2C (seed ``seed``, trained at ω2 on the default city)
    from ``start``, flown in ``scene`` (default: the city they were trained on)."""
    omega = omega_from_slider(omega2)
    runs = []
    for algorithm in ch03.ALGORITHMS:
        model = pretrained_agent(algorithm, seed, omega)
        r = ch03.fly(model, algorithm, int(start), omega, scene)
        r["seed"] = seed
        runs.append(r)
    return runs


def retrain_and_fly(omega2: float, start: int, scene: Scene, budget: str = "smoke", seed: int = 0,
                    timesteps: int | None = None, progress: bool = False) -> list[dict]:
    """Train DQN and A2C on ``scene`` at ``budget``'s size (or ``timesteps``) and fly them from ``start``.
    ω2 may be any value in [0, 1) here (ω1 = 1 − ω2)."""
    if not 0.0 <= float(omega2) < 1.0:
        raise ValueError(f"omega2 must be in [0, 1) so that ω1 = 1 − ω2 > 0, got {omega2!r}")
    omega = (1.0 - float(omega2), float(omega2))
    runs = []
    for algorithm in ch03.ALGORITHMS:
        model, _, _ = ch03.train_agent(algorithm, budget, seed, omega, scene=scene, timesteps=timesteps,
                                       progress=progress)
        r = ch03.fly(model, algorithm, int(start), omega, scene)
        r["seed"] = seed
        runs.append(r)
    return runs


def panel_figure(scene: Scene, runs: Sequence[dict], heat=None, title: str = ""):
    """Heat map with the flights (left) and SINR along each flight (right)."""
    import matplotlib.pyplot as plt

    from navlab.plotting.ch03 import ALGO_COLORS, draw_scene

    heat = heat if heat is not None else live_heatmap(scene)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})
    draw_scene(a0, scene, heat=heat, paths={f"{r['algorithm']}": r["path"] for r in runs}, title=title)
    for r in runs:
        a1.plot(r["distance"], r["sinr"], color=ALGO_COLORS[r["algorithm"]],
                label=f"{r['algorithm']}: avg {r['avg_sinr_db']:.1f} dB, {r['flight_distance_m']:.0f} m, "
                      f"{'goal' if r['reached_goal'] else 'no goal'}")
    a1.set_xlabel("distance flown (m)")
    a1.set_ylabel("SINR (dB)")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.tight_layout()
    return fig


def summary_text(runs: Sequence[dict]) -> str:
    """One line per flight."""
    return "\n".join(f"{r['algorithm']}: avg SINR {r['avg_sinr_db']:.2f} dB (worst {r['worst_sinr_db']:.2f}, "
                     f"best {r['best_sinr_db']:.2f}), {r['flight_distance_m']:.0f} m, "
                     f"goal {'reached' if r['reached_goal'] else 'NOT reached'}, {r['collisions']} collisions"
                     for r in runs)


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

