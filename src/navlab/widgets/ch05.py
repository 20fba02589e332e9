"""Widget panels of chapter 05. Callbacks are plain functions (tests call them directly); the
``*_panel`` functions only wire them to ipywidgets.

* :func:`camera_view` / :func:`on_drag` — feel it first: place the vehicle (or the bucket) and see
  the four projected corners p0..p3, the error vector and classic IBVS's command (Figs. 3, 9).
* :func:`gain_response` — classic IBVS on the rhomboid at any λ: the error std, PO and smoothness.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from navlab.agents.ibvs import VehicleIBVS, desired_corners
from navlab.envs.servo import ServoParams, project_corners, roi_error

__all__ = ["camera_view", "on_drag", "drag_panel", "gain_response"]


def camera_view(vehicle_x: float, vehicle_y: float, target_x: float = 0.0, target_y: float = 0.0,
                gain: float = 0.75, mode: str = "mean", params: ServoParams | None = None) -> dict[str, Any]:
    """What the downward camera sees from a vehicle at (``vehicle_x``, ``vehicle_y``) m above a bucket at
    (``target_x``, ``target_y``) m, and what classic IBVS commands.

    Returns:
        dict with ``corners_px`` (4, 2), ``desired_px`` (4, 2), ``error_px`` (2,) (ROI centre minus
        reference), ``state`` (4,) normalised as the env's (de = 0), ``command`` (2,) world m/s
        (saturated at ±0.5), ``in_view`` (bool), ``title``.
    """
    p = params or ServoParams()
    for name, v in (("vehicle_x", vehicle_x), ("vehicle_y", vehicle_y), ("target_x", target_x), ("target_y", target_y)):
        if not np.isfinite(v):
            raise ValueError(f"{name} must be a finite position in metres, got {v!r}")
    corners = project_corners(np.array([[vehicle_x, vehicle_y]]), np.array([[target_x, target_y]]), p, noise=0.0)[0]
    e = roi_error(corners[None], p.camera)[0]
    size = np.array([p.camera.width, p.camera.height])
    centre = corners.mean(0)
    in_view = bool(0 <= centre[0] <= p.camera.width and 0 <= centre[1] <= p.camera.height)
    cmd = np.clip(VehicleIBVS(p, gain, mode)(corners), -p.v_max, p.v_max)
    return {"corners_px": corners, "desired_px": desired_corners(p), "error_px": e * size,
            "state": np.concatenate([e, np.zeros(2)]), "command": cmd, "in_view": in_view,
            "title": f"e = ({e[0] * size[0]:.0f}, {e[1] * size[1]:.0f}) px → command ({cmd[0]:+.2f}, {cmd[1]:+.2f}) m/s"
                     + ("" if in_view else "  (target out of view: the episode would end with -100)")}


def on_drag(vehicle_x: float, vehicle_y: float, target_x: float = 0.0, target_y: float = 0.0, gain: float = 0.75):
    """Slider callback: the camera image with corners, error and command (a matplotlib figure)."""
    from navlab.plotting.ch05 import plot_camera_view

    v = camera_view(vehicle_x, vehicle_y, target_x, target_y, gain)
    return plot_camera_view(v["corners_px"], v["desired_px"], ServoParams(), v["command"], title=v["title"])


def drag_panel():  # pragma: no cover - ipywidgets wiring
    import ipywidgets as W
    import matplotlib.pyplot as plt
    from IPython.display import display

    out = W.Output()
    sl = {k: W.FloatSlider(value=v, min=-1.5, max=1.5, step=0.05, description=k) for k, v in
          (("vehicle_x", 0.4), ("vehicle_y", -0.3), ("target_x", 0.0), ("target_y", 0.0))}
    gain = W.FloatLogSlider(value=0.75, base=10, min=-1, max=1, description="λ")

    def redraw(*_):
        with out:
            out.clear_output(wait=True)
            fig = on_drag(**{k: s.value for k, s in sl.items()}, gain=gain.value)
            display(fig)
            plt.close(fig)

    for s in [*sl.values(), gain]:
        s.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox(list(sl.values())[:2]), W.HBox(list(sl.values())[2:]), gain, out]).add_class("navlab-panel")


def gain_response(gain: float, noise_seeds: int = 2) -> dict[str, float]:
    """Classic IBVS at ``gain`` on the rhomboid: Table 5's metrics averaged over ``noise_seeds``."""
    from navlab.experiments.ch05 import sweep_lambda_one

    if not gain > 0:
        raise ValueError(f"λ must be positive, got {gain}")
    r = sweep_lambda_one({"gain": float(gain), "noise_seeds": int(noise_seeds)})
    return {k: v for k, v in r.items() if not isinstance(v, list)}
