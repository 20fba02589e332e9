"""Wind and wave forces on the hull (§2.2.4: wind mean 6 m/s, variance 6; waves period 5 s, gain 1).

VRX's wind and wave plugins are not available here; these are documented stand-ins acting on
the 3-DOF hull (see docs/ch04.md):

* **Wind**: the speed follows an Ornstein-Uhlenbeck process around ``mean`` with stationary
  variance ``variance`` (m/s)^2 and time constant ``tau_s``; its direction is drawn once per episode.
  The force is quadratic in the wind relative to the hull, per body axis,
  ``X = 0.5 rho Cx Ax u_r |u_r|``, ``Y = 0.5 rho Cy Ay v_r |v_r|``, ``N = c_n L Y``.
* **Waves**: first-order excitation as three sinusoids around the nominal period (0.8 T, T, 1.25 T),
  random phases, one direction per episode, scaled by ``gain``, plus a small mean drift force
  along the wave direction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from navlab.envs import _validate as check


@dataclass(frozen=True)
class DisturbanceParams:
    """Wind and wave parameters (§2.2.4 for wind mean/variance and wave period/gain; the rest are
    our choices). Validated on construction: every field a finite number, speeds, variances,
    areas, forces and the gain >= 0, time constants and the period > 0."""

    wind_mean: float = 6.0  # m/s
    wind_variance: float = 6.0  # (m/s)^2
    wind_tau_s: float = 10.0  # s, gust time constant (our choice)
    rho_air: float = 1.225  # kg/m^3
    cx_ax: float = 1.5  # m^2, drag coefficient x frontal area (our choice)
    cy_ay: float = 3.0  # m^2, drag coefficient x lateral area (our choice)
    cn_l: float = 0.1  # m, yaw lever of the lateral wind force (our choice)
    wave_period: float = 5.0  # s
    wave_gain: float = 1.0
    wave_force: float = 40.0  # N amplitude of each wave component at gain 1 (our choice)
    wave_drift: float = 10.0  # N mean drift force at gain 1 (our choice)

    def __post_init__(self) -> None:
        o = "DisturbanceParams"
        for name in ("wind_mean", "wind_variance", "cx_ax", "cy_ay", "wave_gain", "wave_force"):
            check.number(o, name, getattr(self, name), low=0.0)
        for name in ("wind_tau_s", "rho_air", "wave_period"):
            check.number(o, name, getattr(self, name), low=0.0, low_open=True)
        for name in ("cn_l", "wave_drift"):
            check.number(o, name, getattr(self, name))

    def as_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


class Disturbance:
    """Wind + waves for one episode; :meth:`force` gives the body-frame wrench at time t."""

    def __init__(self, params: DisturbanceParams, rng: np.random.Generator) -> None:
        if not isinstance(params, DisturbanceParams):
            raise TypeError(f"params must be a DisturbanceParams, got {type(params).__name__}")
        self.p = params
        self.rng = rng
        self.wind_dir = rng.uniform(-np.pi, np.pi)
        self.wave_dir = self.wind_dir + rng.normal(0.0, 0.3)
        self.gust = rng.normal(0.0, np.sqrt(params.wind_variance))
        self.phases = rng.uniform(0, 2 * np.pi, size=3)
        self.omegas = 2 * np.pi / (params.wave_period * np.array([0.8, 1.0, 1.25]))

    def wind_speed(self) -> float:
        """Wind speed (m/s): ``wind_mean`` plus the gust, floored at 0."""
        return max(0.0, self.p.wind_mean + self.gust)

    def advance(self, dt: float) -> None:
        """Step the gust process by ``dt`` seconds (exact OU discretisation:
        ``g <- a g + sqrt(var (1 - a^2)) N(0, 1)`` with ``a = exp(-dt / tau)``, so the gust keeps
        mean 0, variance ``wind_variance`` and autocorrelation ``exp(-lag / tau)``)."""
        if not dt > 0:
            raise ValueError(f"dt must be > 0 seconds, got {dt!r}")
        a = np.exp(-dt / self.p.wind_tau_s)
        sd = np.sqrt(self.p.wind_variance * (1 - a * a))
        self.gust = a * self.gust + sd * self.rng.normal()

    def force(self, t: float, heading: float, velocity_world: np.ndarray) -> np.ndarray:
        """Body-frame wrench [X, Y, N] of wind and waves at time ``t`` (s)."""
        p = self.p
        c, s = np.cos(heading), np.sin(heading)
        vw = self.wind_speed() * np.array([np.cos(self.wind_dir), np.sin(self.wind_dir)])
        rel = vw - velocity_world
        ur, vr = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
        X = 0.5 * p.rho_air * p.cx_ax * ur * abs(ur)
        Y = 0.5 * p.rho_air * p.cy_ay * vr * abs(vr)
        N = p.cn_l * Y
        amp = p.wave_gain * (p.wave_force * np.sum(np.sin(self.omegas * t + self.phases)) + p.wave_drift)
        wx, wy = amp * np.cos(self.wave_dir), amp * np.sin(self.wave_dir)
        X += c * wx + s * wy
        Y += -s * wx + c * wy
        N += 0.05 * p.wave_gain * p.wave_force * np.sin(self.omegas[1] * t + self.phases[0])
        return np.array([X, Y, N])
