"""navlab.metrics on hand-made encounters (head-on, crossing, parallel)."""

import numpy as np
import pytest

from navlab.metrics import outcome_rates, pet, success_rate, theoretical_mean_velocity, ttc


def test_ttc_head_on():
    # 100 m apart, closing at 2 + 3 m/s -> 20 s
    assert ttc([0, 0], [2, 0], [100, 0], [-3, 0]) == pytest.approx(20.0)


def test_ttc_parallel_same_speed_is_infinite():
    assert ttc([0, 0], [2, 0], [0, 10], [2, 0]) == np.inf


def test_ttc_diverging_is_infinite_unless_literal_eq13():
    assert ttc([0, 0], [-1, 0], [10, 0], [1, 0]) == np.inf
    assert ttc([0, 0], [-1, 0], [10, 0], [1, 0], approaching_only=False) == pytest.approx(5.0)


def test_ttc_crossing_uses_line_of_sight_component():
    # ship 2 50 m north, moving south at 1 m/s; ship 1 moving east: LOS closing speed is 1 m/s
    assert ttc([0, 0], [2, 0], [0, 50], [0, -1]) == pytest.approx(50.0)


def test_ttc_vectorised():
    p1 = np.zeros((3, 2))
    v1 = np.array([[1, 0], [2, 0], [0, 0]], float)
    out = ttc(p1, v1, np.array([[10, 0]] * 3, float), np.zeros((3, 2)))
    np.testing.assert_allclose(out, [10, 5, np.inf])


def test_pet_crossing():
    t = np.arange(0, 61.0)
    a = np.stack([t - 20.0, 0 * t], axis=1)  # east along y=0, at the origin at t=20
    b = np.stack([0 * t, 40.0 - t], axis=1)  # south along x=0, at the origin at t=40
    # zone radius 5: ship 1 leaves at t=25, ship 2 enters at t=35 -> PET 10 s
    assert pet(a, b, t, zone_radius=5.0) == pytest.approx(10.0)
    assert pet(b, a, t, zone_radius=5.0) == pytest.approx(10.0)  # symmetric in who is "ship 1"


def test_pet_head_on_collision_course_is_zero():
    t = np.arange(0, 41.0)
    a = np.stack([t, 0 * t], axis=1)
    b = np.stack([40 - t, 0 * t], axis=1)
    assert pet(a, b, t) == 0.0


def test_pet_parallel_paths_never_cross():
    t = np.arange(0, 30.0)
    a = np.stack([t, 0 * t], axis=1)
    b = np.stack([t, 0 * t + 20], axis=1)
    assert np.isnan(pet(a, b, t))


def test_pet_shape_errors():
    with pytest.raises(ValueError, match="shape"):
        pet(np.zeros((5, 2)), np.zeros((4, 2)))


def test_outcome_rates_and_success():
    out = ["target_reached"] * 3 + ["collision"]
    r = outcome_rates(out)
    assert r["Target Reached %"] == 75.0 and r["Collision %"] == 25.0 and sum(r.values()) == 100
    assert success_rate(out) == 0.75
    with pytest.raises(ValueError, match="unknown episode outcome"):
        success_rate(["sunk"])


def test_theoretical_mean_velocity():
    assert theoretical_mean_velocity([0, -60], [0, 60], 60.0) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        theoretical_mean_velocity([0, 0], [1, 1], 0.0)
