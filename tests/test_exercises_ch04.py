"""Chapter 04's exercise checks: each accepts the right answer and rejects plausible wrong ones."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from navlab.envs.usv import RewardConfig, USVParams, reward_terms
from navlab.exercises import ch04 as ex


# ------------------------------------------------------------------ exercise 1: reward arithmetic
def test_penalty_balance_accepts_the_balancing_weight_and_rejects_plausible_mistakes():
    right = 0.05 / np.exp(-((20 / 25) ** 4))  # gamma_OA exp(-(d/beta)^4) = gamma_TC (Eqs. 10-11 at chi_T = 0)
    assert ex.balancing_gamma_oa() == pytest.approx(right)
    t = reward_terms(0.0, [20.0], RewardConfig(gamma_oa=right, gamma_tc=0.05))
    assert t.target_course + t.obstacle_avoidance == pytest.approx(0.0, abs=1e-12)
    assert ex.check_penalty_balance(right).startswith("correct")
    assert ex.check_penalty_balance(round(right, 3)).startswith("correct")  # 0.075: rounded is fine
    wrong = {
        "gamma_OA = gamma_TC (forgets the exponential)": 0.05,
        "squared instead of the 4th power": 0.05 / np.exp(-((20 / 25) ** 2)),
        "multiplies by the exponential instead of dividing": 0.05 * np.exp(-((20 / 25) ** 4)),
        "d/beta the wrong way round": 0.05 / np.exp(-((25 / 20) ** 4)),
    }
    for why, answer in wrong.items():
        assert abs(answer - right) > ex.BALANCE_RTOL * right, why
        with pytest.raises(AssertionError, match="cancel"):
            ex.check_penalty_balance(answer)
    with pytest.raises(AssertionError, match="not a valid gamma_OA"):
        ex.check_penalty_balance(-right)  # the sign belongs to Eq. 11, not to the weight
    assert ex.check_penalty_balance(None).startswith("not answered")


# ------------------------------------------------------------------ exercise 2: choosing weights
def test_ca1_choice_needs_a_measured_success_of_at_least_the_threshold():
    summary = pd.DataFrame({"name": ["C_1_1", "C_3_1", "C_1_2", "C_1_2"], "seed": [0, 0, 0, 1],
                            "target_reached": [95.0, 40.0, 100.0, 70.0]})
    assert ex.check_ca1_choice("C_1_1", summary).startswith("correct")
    with pytest.raises(AssertionError, match="40.0"):
        ex.check_ca1_choice("C_3_1", summary)
    with pytest.raises(AssertionError, match="85.0"):  # one seed at 100 % is not enough: the mean over seeds
        ex.check_ca1_choice("C_1_2", summary)
    with pytest.raises(AssertionError, match="not in"):
        ex.check_ca1_choice("C_9_9", summary)
    assert ex.check_ca1_choice(None, summary).startswith("not answered")


# ------------------------------------------------------------------ exercise 3: predict, then test
def test_top_speed_is_the_hulls_steady_surge_speed():
    p = USVParams()
    u = ex.top_speed(p)
    assert p.hull.x_u * u + p.hull.x_uu * u * u == pytest.approx(p.tau_max[0])
    assert 1.5 < u < 2.5  # a WAM-V, not a speedboat


def test_prediction_reports_errors_and_rejects_impossible_predictions():
    assert "errors 1.0 m and 0.20 m/s" in ex.prediction_error((11.0, 1.0), (10.0, 1.2))
    for impossible in ((1.2, 25.0),  # the two numbers the other way round
                       (0.0, 1.0), (-5.0, 1.0), (25.0, 0.0), (25.0, -1.0), (500.0, 1.0), (math.nan, 1.0)):
        with pytest.raises(AssertionError, match="min_distance_m, mean_velocity_mps"):
            ex.prediction_error(impossible, (10.0, 1.2))
    with pytest.raises(AssertionError, match="two numbers"):
        ex.prediction_error(("far", "fast"), (10.0, 1.2))
    assert ex.prediction_error(None, (10.0, 1.2)).startswith("not answered")
