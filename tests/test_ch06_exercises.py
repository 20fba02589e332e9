"""Chapter 06 exercise checks accept the right answers and reject plausible wrong ones."""

import math

import numpy as np
import pytest

from navlab.exercises import ch06 as ex

WB = math.pi / 6


def test_sac_target_check():
    b = ex.sac_target_batch(seed=1)
    q = np.minimum(b["q1_next"], b["q2_next"]) - b["ent_coef"] * b["next_log_prob"]
    right = b["rewards"] + (1 - b["dones"]) * b["gamma"] * q
    assert "correct" in ex.check_sac_target(right, b)
    assert "not answered" in ex.check_sac_target(None, b)
    wrongs = [
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (np.minimum(b["q1_next"], b["q2_next"])),  # no entropy term
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (b["q1_next"] - b["ent_coef"] * b["next_log_prob"]),  # Q1 only
        b["rewards"] + b["gamma"] * q,  # ignores done
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (np.minimum(b["q1_next"], b["q2_next"]) + b["ent_coef"] * b["next_log_prob"]),
    ]
    assert np.any(b["dones"] == 1)
    for w in wrongs:
        with pytest.raises(AssertionError):
            ex.check_sac_target(w, b)


def test_aasp_check():
    def right(d, rl, rr, th, dt):
        if d >= th:
            return (5.0, -WB, WB)
        return (2.5, -2 * WB, WB) if rl < rr else (2.5, -WB, 2 * WB)

    assert "correct" in ex.check_aasp_closed_form(right)

    def wrong_tie(d, rl, rr, th, dt):  # d == θ treated as active
        if d > th:
            return (5.0, -WB, WB)
        return (2.5, -2 * WB, WB) if rl < rr else (2.5, -WB, 2 * WB)

    def wrong_side(d, rl, rr, th, dt):  # steers toward the denser side
        if d >= th:
            return (5.0, -WB, WB)
        return (2.5, -WB, 2 * WB) if rl < rr else (2.5, -2 * WB, WB)

    def wrong_density_tie(d, rl, rr, th, dt):  # ρ_left == ρ_right taken as the ω_min branch
        if d >= th:
            return (5.0, -WB, WB)
        return (2.5, -2 * WB, WB) if rl <= rr else (2.5, -WB, 2 * WB)

    def wrong_velocity(d, rl, rr, th, dt):  # uses the displacement bound as v_max
        if d >= th:
            return (5.0, -WB, WB)
        v = min(5.0, (d - 1) / dt)
        return (v, -2 * WB, WB) if rl < rr else (v, -WB, 2 * WB)

    for f in (wrong_tie, wrong_side, wrong_density_tie, wrong_velocity):
        with pytest.raises(AssertionError):
            ex.check_aasp_closed_form(f)


def test_ray_map_check():
    right = 0.5 + (2.5 - 0.5) / 4.5 * (4.0 - 0.5)
    assert "correct" in ex.check_ray_map(right)
    for w in (4.0 * 2.5 / 5.0, 2.5, 4.0 - 2.5):  # proportional scaling, clipping, shifting
        with pytest.raises(AssertionError):
            ex.check_ray_map(w)
