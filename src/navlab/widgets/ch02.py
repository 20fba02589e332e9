"""Widget panel of chapter 02: fly the drone by hand with the 25 action buttons.

Every callback is a plain function or method (tests call them directly); :func:`panel` only wires
them to ipywidgets. The exercise checks are in :mod:`navlab.exercises.ch02`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navlab.envs.aero import AeroForestEnv
from navlab.experiments import ch02


class FlyByHand:
    """The state behind the 25-button panel: one :class:`AeroForestEnv` at a fixed start.

    :meth:`press` steps the env with an action and returns what the panel shows; :meth:`restart`
    goes back to the start (or another one).
    """

    def __init__(self, budget: str = "quick", start: int = 0) -> None:
        self.env = ch02.make_env(budget, render_mode="rgb_array")
        self.start = int(start)
        self.restart(start)

    def restart(self, start: int | None = None) -> dict[str, Any]:
        if start is not None:
            self.start = int(start)
        self.obs, self.info = self.env.reset(options={"start": self.start})
        self.total, self.done, self.last_reward, self.last_action = 0.0, False, None, None
        return self.status()

    def press(self, action: int) -> dict[str, Any]:
        """Fly one step with ``action`` (0..24, row-major over the 5 × 5 grid). After a collision
        or the step limit, nothing happens until :meth:`restart`."""
        if self.done:
            return self.status()
        self.obs, r, term, trunc, self.info = self.env.step(int(action))
        self.total += r
        self.last_reward, self.last_action = float(r), int(action)
        self.done = bool(term or trunc)
        return self.status()

    def status(self) -> dict[str, Any]:
        i = self.info
        return {"steps": i["steps"], "distance_m": i["distance"], "reward": self.last_reward, "return": self.total,
                "collided": i["collided"], "hit": i["hit"], "done": self.done, "altitude_m": i["position"][2],
                "cell_rewards": self.env.cell_rewards().copy()}

    def text(self) -> str:
        s = self.status()
        r = "—" if s["reward"] is None else f"{s['reward']:+.2f}"
        end = f"  COLLIDED with {s['hit']}" if s["collided"] else ("  step limit reached" if s["done"] else "")
        return (f"step {s['steps']}  distance {s['distance_m']:.1f} m  altitude {s['altitude_m']:.1f} m  "
                f"last reward {r}  return {s['return']:.2f}{end}")

    def frame(self) -> np.ndarray:
        return self.env.render()


def button_label(env: AeroForestEnv, action: int) -> str:
    """``"θ→φ"`` label of an action's button: turn right (+) / left (−), climb (+) / descend (−)."""
    theta, phi = env.action_angles(action)
    return f"{theta + 0.0:+.0f}°/{0.0 - phi:+.0f}°"


def panel(budget: str = "quick", start: int = 0):  # pragma: no cover - needs a browser
    """The feel-it-first panel: 25 buttons in the 5 × 5 grid (top row climbs, left column turns
    left), the top view + depth image with per-cell rewards, a status line and a restart button."""
    import io

    import ipywidgets as W
    from PIL import Image

    state = FlyByHand(budget, start)
    image = W.Image(format="png")
    label = W.Label()
    out = W.Output()  # callbacks run inside it, so an error shows in the notebook, not only in the log

    def redraw() -> None:
        buf = io.BytesIO()
        Image.fromarray(state.frame()).save(buf, format="png")
        image.value = buf.getvalue()
        label.value = state.text()

    def on_click(action: int):
        def press(_b) -> None:
            with out:
                state.press(action)
                redraw()
        return press

    def on_restart(_b) -> None:
        with out:
            state.restart()
            redraw()

    buttons = []
    for a in range(state.env.action_space.n):
        b = W.Button(description=button_label(state.env, a), layout=W.Layout(width="80px"))
        b.on_click(on_click(a))
        buttons.append(b)
    grid = W.GridBox(buttons, layout=W.Layout(grid_template_columns="repeat(5, 84px)"))
    restart = W.Button(description="restart", button_style="warning")
    restart.on_click(on_restart)
    redraw()
    return W.VBox([W.HBox([grid, restart]), label, image, out]).add_class("navlab-panel")
