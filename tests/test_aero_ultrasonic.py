"""HC-SR04 model, the median-and-tolerance filter (both readings), stuck guard, Eqs. 13-16."""

import numpy as np
import pytest

from navlab.envs.aero import HCSR04, UltrasonicFilter, avoid_distance, dodge_speed, speed_of_sound
from navlab.envs.aero.ultrasonic import US_PER_CM, measure


def test_eq13_and_eq14():
    assert speed_of_sound(25.0) == pytest.approx(346.575)  # the paper: 346.5 m/s
    s = HCSR04(temperature_c=25.0)
    t = s.echo_time_us(100.0)
    assert t / 2 / US_PER_CM == pytest.approx(100.0, rel=2e-3)  # 28.86 µs/cm is v at 25 °C
    warm = HCSR04(temperature_c=35.0, jitter_us=0, jitter_frac=0, p_outlier=0)
    reading, _ = warm.ping(200.0, np.random.default_rng(0))
    assert reading < 199.0  # faster sound, shorter echo, a low reading


def test_filter_median_then_clamp_output_reference():
    f = UltrasonicFilter(0.3, reference="output")
    assert f.update([10, 50, 11, 12, 9]) == 11  # median, no previous value
    assert f.update([20, 20, 20, 20, 20]) == pytest.approx(11.3)  # clamped to previous + 0.3
    assert f.update([20] * 5) == pytest.approx(11.6)  # previous = the clamped output
    assert f.update([11.5] * 5) == pytest.approx(11.5)  # within tolerance: the median


def test_filter_median_reference_differs():
    f = UltrasonicFilter(0.3, reference="median")
    f.update([11] * 5)
    assert f.update([20] * 5) == pytest.approx(11.3)
    assert f.update([20] * 5) == pytest.approx(20.0)  # previous median was 20
    g = UltrasonicFilter(0.3, reference="output")
    g.update([11] * 5)
    g.update([20] * 5)
    assert g.update([20] * 5) == pytest.approx(11.6)


def test_stuck_guard_and_restart():
    s = HCSR04()
    rng = np.random.default_rng(0)
    f = UltrasonicFilter()
    for _ in range(3):
        measure(s, f, 100.0, rng)
    s.make_stuck()
    restarted = [measure(s, f, 100.0, rng)[2] for _ in range(60)]
    assert any(restarted) and not s.stuck
    assert restarted.index(True) >= 28  # needs 30 equal outputs


def test_filter_keeps_error_small_on_a_static_target():
    rng = np.random.default_rng(1)
    s, f = HCSR04(), UltrasonicFilter()
    outs = [measure(s, f, 150.0, rng)[0] for _ in range(40)]
    assert abs(np.mean(outs[10:]) - 150.0) < 1.5


def test_dodge_rules_eq15_eq16():
    assert [dodge_speed(d) for d in (300, 251, 250, 151, 150, 1, 301)] == [0.5, 0.5, 1.0, 1.0, 3.0, 3.0, 0.0]
    assert avoid_distance(120) == 180 and avoid_distance(350) == 0


def test_bad_filter_arguments():
    with pytest.raises(ValueError, match="reference"):
        UltrasonicFilter(reference="mean")
    with pytest.raises(ValueError, match="tolerance"):
        UltrasonicFilter(tolerance_cm=0)
    with pytest.raises(ValueError, match="finite ping"):
        UltrasonicFilter().update([])
