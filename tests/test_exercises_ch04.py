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
def test_ca1_choice_needs_a_success_rate_above_the_threshold_with_its_interval():
    summary = pd.DataFrame({"name": ["C_1_1", "C_3_1", "C_1_2", "C_1_2", "C_2_2"], "seed": [0, 0, 0, 1, 0],
                            "target_reached": [99.0, 40.0, 100.0, 70.0, 100.0], "episodes": [200, 200, 200, 200, 5]})
    assert ex.check_ca1_choice("C_1_1", summary).startswith("correct")  # 198/200: interval above 90 %
    with pytest.raises(AssertionError, match="40"):
        ex.check_ca1_choice("C_3_1", summary)
    with pytest.raises(AssertionError, match="interval"):  # pooled over seeds: 340/400 = 85 %
        ex.check_ca1_choice("C_1_2", summary)
    with pytest.raises(AssertionError, match="interval"):  # 5/5 is 100 %, but by luck as likely as not
        ex.check_ca1_choice("C_2_2", summary)
    with pytest.raises(AssertionError, match="not in"):
        ex.check_ca1_choice("C_9_9", summary)
    with pytest.raises(ValueError, match="episodes"):
        ex.check_ca1_choice("C_1_1", summary.drop(columns="episodes"))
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


def _episodes(md=(10.0, 12.0, 14.0), mv=(1.0, 1.2, 1.4)):
    return pd.DataFrame({"outcome": ["target_reached"] * len(md) + ["timeout"], "min_distance": list(md) + [1.0],
                         "mean_velocity": list(mv) + [0.1]})


def test_prediction_band_grades_within_the_measured_spread():
    ep = _episodes()  # means 12 m, 1.2 m/s; std 2 m, 0.2 m/s
    assert ex.check_prediction_band((13.5, 1.05), ep).startswith("within")
    for wrong in ((16.0, 1.2),   # 4 m off: outside one std
                  (12.0, 1.6),   # 0.4 m/s off
                  (5.0, 0.5)):   # "timid" guess, far off both
        with pytest.raises(AssertionError, match="band"):
            ex.check_prediction_band(wrong, ep)
    with pytest.raises(AssertionError, match="min_distance_m, mean_velocity_mps"):
        ex.check_prediction_band((1.2, 12.0), ep)  # swapped: impossible
    tight = _episodes(md=(12.0, 12.0), mv=(1.2, 1.2))  # no spread: the floors apply
    assert ex.check_prediction_band((13.9, 1.29), tight).startswith("within")
    with pytest.raises(AssertionError):
        ex.check_prediction_band((14.5, 1.2), tight)
    with pytest.raises(ValueError, match="no spread"):
        ex.check_prediction_band((12.0, 1.2), _episodes(md=(12.0,), mv=(1.2,)))
    assert ex.check_prediction_band(None, ep).startswith("not answered")


# ------------------------------------------------------------------ exercise 4: GAE vs SB3
def _gae(r, v, st, lv, ld, g, lam, cut_bootstrap=True, cut_trace=True, use_lam=True):
    T = len(r)
    adv = np.zeros_like(r)
    last = np.zeros_like(lv)
    for t in reversed(range(T)):
        nd = 1.0 - (ld if t == T - 1 else st[t + 1])
        nv = lv if t == T - 1 else v[t + 1]
        delta = r[t] + g * nv * (nd if cut_bootstrap else 1.0) - v[t]
        last = delta + g * (lam if use_lam else 1.0) * (nd if cut_trace else 1.0) * last
        adv[t] = last
    return adv


def test_gae_check_accepts_gae_and_rejects_mistakes():
    assert ex.check_gae(_gae).startswith("correct")
    assert ex.check_gae(lambda *a: None).startswith("not answered")
    for mistake in ({"cut_bootstrap": False}, {"cut_trace": False}, {"use_lam": False}):
        with pytest.raises(AssertionError, match="expected"):
            ex.check_gae(lambda *a, m=mistake: _gae(*a, **m))
    with pytest.raises(AssertionError, match="expected"):  # the episode end read at t instead of t + 1
        ex.check_gae(lambda r, v, st, lv, ld, g, lam: _gae(r, v, np.roll(st, -1, 0), lv, ld, g, lam))
    with pytest.raises(AssertionError, match="expected"):  # returns instead of advantages
        ex.check_gae(lambda r, v, st, lv, ld, g, lam: _gae(r, v, st, lv, ld, g, lam) + v)


# ------------------------------------------------------------------ exercise 5: PPO's clipped surrogate vs SB3
@pytest.fixture(scope="module")
def ppo_batch():
    from navlab.experiments.ch04 import ppo_fixed_batch

    return ppo_fixed_batch(seed=0)


def test_ppo_batch_is_fixed_and_clips_some_ratios(ppo_batch):
    from navlab.experiments.ch04 import ppo_fixed_batch

    assert 0.05 < ppo_batch.sb3_clip_fraction < 0.95  # some clipped, some not: both branches matter
    again = ppo_fixed_batch(seed=0)
    assert again.sb3_policy_loss == pytest.approx(ppo_batch.sb3_policy_loss)


def test_clipped_surrogate_check_accepts_ppo_and_rejects_mistakes(ppo_batch):
    def loss(adv, new, old, eps, mode="right"):
        ratio = {"log ratio": new - old + 1.0,                        # the log difference used as the ratio
                 "prob difference": 1.0 + np.exp(new) - np.exp(old)}.get(mode, np.exp(new - old))
        unclipped, clipped = ratio * adv, np.clip(ratio, 1 - eps, 1 + eps) * adv
        if mode == "no clip":
            return -unclipped.mean()
        if mode == "only clipped":
            return -clipped.mean()
        if mode == "max":
            return -np.maximum(unclipped, clipped).mean()
        if mode == "sign":
            return np.minimum(unclipped, clipped).mean()
        return -np.minimum(unclipped, clipped).mean()

    b = ppo_batch
    assert ex.check_clipped_surrogate(loss, b).startswith("correct")
    assert ex.check_clipped_surrogate(lambda *a: None, b).startswith("not answered")
    for mode in ("no clip", "only clipped", "max", "sign", "log ratio", "prob difference"):
        with pytest.raises(AssertionError, match="SB3's"):
            ex.check_clipped_surrogate(lambda *a, m=mode: loss(*a, mode=m), b)
