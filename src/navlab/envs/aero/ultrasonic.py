"""The HC-SR04 ultrasonic range finder and the paper's filter (Tu & Juang 2023, §4.4).

**Sensor** (:class:`HCSR04`). The module sends a 10 µs trigger, eight 40 kHz cycles (200 µs), and
raises its echo pin for the round trip of the sound. Sound travels at
``v = 331.4 + 0.607·T`` m/s (Eq. 13, T in °C); the firmware converts the echo width back to a
distance with the paper's fixed 28.86 µs per cm (Eq. 14, i.e. v at 25 °C), so a different air
temperature scales every reading. The datasheet range is 2–400 cm. Our error model (our choice;
the paper gives none):

* ping jitter: Gaussian noise on the echo time, ``σ = jitter_us + jitter_frac·t_echo``;
* outliers: with probability ``p_outlier`` (``p_outlier_far`` beyond the 400 cm spec, where the
  echo is weak) a ping returns a uniform value in the measuring range (multipath, missed echo);
* no echo beyond ``timeout_cm``: the reading is ``timeout_cm``;
* a **stuck** fault: after :meth:`HCSR04.make_stuck` every ping repeats the last value until
  :meth:`HCSR04.restart`.

The *cost time* of a reading (Table 1's last column) is simulated: the sum over the pings of the
trigger, the burst, the echo time and a ``settle_s`` pause before the next ping.

**Filter** (:class:`UltrasonicFilter`, §4.4 steps 1–6). Five pings are sorted and their median
taken; if a previous value exists and the median differs from it by more than the tolerance
(0.3 cm), the output is the previous value ± the tolerance. "Previous value" is ambiguous:

* ``reference="output"`` – the previous *output* (step 6 "record the current value as the previous
  value and output the result", read as: the clamped result). The output then walks towards the
  medians by at most the tolerance per reading: a slew-rate limiter.
* ``reference="median"`` – the previous *median*: the output is clamped to within the tolerance of
  the last median, so it follows the medians with one reading of delay.

The stuck guard (second list of steps): keep the last 30 outputs; when the first 29 equal the last
29 (all 30 equal), report the sensor stuck so that the caller restarts it.

**Dodge rules** (Eqs. 15–16): :func:`dodge_speed` and :func:`avoid_distance`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

US_PER_CM = 28.86  # Eq. 14: the firmware's conversion (sound at 25 °C, round trip halved)
SPEC_MIN_CM, SPEC_MAX_CM = 2.0, 400.0  # HC-SR04 datasheet range


def speed_of_sound(temperature_c: float) -> float:
    """Eq. 13: ``v ≈ 331.4 + 0.607·T`` (m/s), T in °C."""
    return 331.4 + 0.607 * temperature_c


@dataclass
class HCSR04:
    """A simulated HC-SR04 (see the module docstring for the error model). Distances in cm."""

    temperature_c: float = 25.0
    jitter_us: float = 6.0
    jitter_frac: float = 0.001
    p_outlier: float = 0.05
    p_outlier_far: float = 0.3
    timeout_cm: float = 500.0
    settle_s: float = 0.002
    trigger_s: float = 10e-6 + 8 / 40e3
    stuck: bool = False
    _last: float | None = field(default=None, repr=False)

    def echo_time_us(self, distance_cm: float) -> float:
        """Round-trip time of the sound (µs) for an object at ``distance_cm``."""
        v_cm_per_us = speed_of_sound(self.temperature_c) * 100 / 1e6
        return 2 * distance_cm / v_cm_per_us

    def ping(self, distance_cm: float, rng: np.random.Generator) -> tuple[float, float]:
        """One reading (cm, as the firmware computes it with Eq. 14) and its duration (s)."""
        if distance_cm < 0:
            raise ValueError(f"distance must be >= 0 cm, got {distance_cm}")
        t = self.echo_time_us(distance_cm)
        if self.stuck and self._last is not None:
            return self._last, (t * 1e-6) + self.trigger_s + self.settle_s
        t_meas = t + rng.normal(0.0, self.jitter_us + self.jitter_frac * t)
        reading = t_meas / 2 / US_PER_CM  # Eq. 14
        p_out = self.p_outlier if distance_cm <= SPEC_MAX_CM else self.p_outlier_far
        if rng.random() < p_out:
            reading = float(rng.uniform(SPEC_MIN_CM, SPEC_MAX_CM))
        if distance_cm > self.timeout_cm:
            reading = self.timeout_cm
        reading = float(max(reading, SPEC_MIN_CM))
        self._last = reading
        return reading, (t * 1e-6) + self.trigger_s + self.settle_s

    def pings(self, distance_cm: float, rng: np.random.Generator, n: int = 5) -> tuple[np.ndarray, float]:
        """``n`` readings (cm) and their total duration (s)."""
        out = [self.ping(distance_cm, rng) for _ in range(n)]
        return np.array([r for r, _ in out]), float(sum(d for _, d in out))

    def make_stuck(self) -> None:
        self.stuck = True

    def restart(self) -> None:
        """Close and restart the measurement (clears a stuck fault)."""
        self.stuck = False
        self._last = None


class UltrasonicFilter:
    """Median-and-tolerance filter of §4.4.

    Args:
        tolerance_cm: the maximum change per reading (step 1: 0.3 cm).
        reference: ``"output"`` (previous output) or ``"median"`` (previous median).
        stuck_window: how many outputs the stuck guard keeps (30).

    :meth:`update` takes the pings of one reading (five in the paper) and returns the output (cm).
    After an update, :attr:`stuck` is True when the last ``stuck_window`` outputs are all equal.
    """

    def __init__(self, tolerance_cm: float = 0.3, reference: str = "output", stuck_window: int = 30) -> None:
        if tolerance_cm <= 0:
            raise ValueError(f"tolerance_cm must be > 0, got {tolerance_cm}")
        if reference not in ("output", "median"):
            raise ValueError(f"reference must be 'output' or 'median', got {reference!r}")
        if stuck_window < 2:
            raise ValueError(f"stuck_window must be >= 2, got {stuck_window}")
        self.tolerance_cm = float(tolerance_cm)
        self.reference = reference
        self.stuck_window = int(stuck_window)
        self.reset()

    def reset(self) -> None:
        self.previous: float | None = None
        self.history: deque[float] = deque(maxlen=self.stuck_window)
        self.stuck = False

    def update(self, pings_cm: Sequence[float]) -> float:
        pings = np.sort(np.asarray(pings_cm, dtype=float).ravel())  # step 3: sort
        if pings.size == 0 or not np.all(np.isfinite(pings)):
            raise ValueError(f"need at least one finite ping, got {pings_cm!r}")
        median = float(np.median(pings))
        out = median
        if self.previous is not None:  # step 4
            diff = median - self.previous  # step 5
            if abs(diff) > self.tolerance_cm:
                out = self.previous + math.copysign(self.tolerance_cm, diff)
        self.previous = out if self.reference == "output" else median  # step 6
        self.history.append(out)
        # stuck guard: the first 29 of the last 30 equal the last 29
        h = list(self.history)
        self.stuck = len(h) == self.stuck_window and h[:-1] == h[1:]
        return out


def measure(sensor: HCSR04, filt: UltrasonicFilter, distance_cm: float, rng: np.random.Generator,
            n_pings: int = 5) -> tuple[float, float, bool]:
    """One filtered reading: ``(output_cm, cost_s, restarted)``; restarts a stuck sensor."""
    pings, cost = sensor.pings(distance_cm, rng, n_pings)
    out = filt.update(pings)
    restarted = False
    if filt.stuck:
        sensor.restart()
        filt.history.clear()
        filt.stuck = False
        restarted = True
    return out, cost, restarted


def dodge_speed(d_measure_cm: float) -> float:
    """Eq. 15: the dodge speed (m/s) for a measured distance (cm); 0 beyond 300 cm."""
    d = float(d_measure_cm)
    if 250 < d <= 300:
        return 0.5
    if 150 < d <= 250:
        return 1.0
    if 0 < d <= 150:
        return 3.0
    return 0.0


def avoid_distance(d_measure_cm: float) -> float:
    """Eq. 16: ``d_avoid = 300 − d_measure`` (cm), floored at 0 (nothing to avoid beyond 300 cm)."""
    return max(300.0 - float(d_measure_cm), 0.0)
