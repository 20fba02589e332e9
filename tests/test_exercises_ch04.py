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
        with pytest.raises(AssertionError, match="cancel") as err:
            ex.check_penalty_balance(answer)
        assert not any(f.format(right) in str(err.value) for f in ("{:.4f}", "{:.3f}", "{:.3g}")), why  # no answer shown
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


def test_prediction_band_never_shows_the_measured_means():
    ep = _episodes(md=(10.31, 12.47, 14.63), mv=(1.037, 1.243, 1.449))  # means 12.47 m, 1.243 m/s
    for wrong in ((20.0, 1.25), (12.5, 1.9), (3.0, 0.4)):
        with pytest.raises(AssertionError, match="band") as err:
            ex.check_prediction_band(wrong, ep)
        for ref in ("12.47", "12.5 m", "12.4", "1.243", "1.24", "1.2 m/s"):
            assert ref not in str(err.value).replace(f"({wrong[0]:.1f} m, {wrong[1]:.2f} m/s)", ""), (ref, str(err.value))


def test_prediction_band_grades_within_the_measured_spread():
    ep = _episodes()  # means 12 m, 1.2 m/s; std 2 m, 0.2 m/s
    assert ex.check_prediction_band((13.5, 1.05), ep).startswith("within")
    for wrong, says in (((16.0, 1.2), "distance is too high"),   # 4 m off: outside one std
                        ((12.0, 1.6), "speed is too high"),      # 0.4 m/s off
                        ((5.0, 0.5), "distance is too low")):    # "timid" guess, far off both
        with pytest.raises(AssertionError, match="band") as err:
            ex.check_prediction_band(wrong, ep)
        assert says in str(err.value)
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


def _assert_no_reference_entry(message, seed=0):
    """The message of a wrong GAE answer names the (case, step, env) that is off but not SB3's value there."""
    import re

    from navlab.agents.sb3.reference import sb3_gae
    from navlab.exercises.checks import random_rollouts

    m = re.search(r"case (\d+) .*step (\d+), env (\d+)", message)
    assert m, message
    i, t, e = map(int, m.groups())
    r, v, st, lv, ld, g, lam = random_rollouts(seed, ex.GAE_SHAPES)[i]
    want = float(sb3_gae(r, v, st, lv, ld, g, lam)[0][t, e])
    for fmt in ("{:.4f}", "{:.3f}", "{:.2f}", "{:.5g}"):
        assert fmt.format(want) not in message, (fmt, message)


def test_gae_check_accepts_gae_and_rejects_mistakes():
    assert ex.check_gae(_gae).startswith("correct")
    assert ex.check_gae(lambda *a: None).startswith("not answered")
    wrong = [lambda *a, m=m: _gae(*a, **m) for m in ({"cut_bootstrap": False}, {"cut_trace": False}, {"use_lam": False})]
    wrong += [lambda r, v, st, lv, ld, g, lam: _gae(r, v, np.roll(st, -1, 0), lv, ld, g, lam),  # end read at t, not t + 1
              lambda r, v, st, lv, ld, g, lam: _gae(r, v, st, lv, ld, g, lam) + v]  # returns instead of advantages
    for fn in wrong:
        with pytest.raises(AssertionError, match="entries differ") as err:
            ex.check_gae(fn)
        _assert_no_reference_entry(str(err.value))  # SB3's value is not handed over
    with pytest.raises(AssertionError, match="shape"):
        ex.check_gae(lambda r, *a: np.zeros(3))


def test_gae_check_refuses_the_kits_own_gae():
    """Passing the kit's reference (or SB3) as the answer, directly or wrapped, is refused before grading."""
    import functools

    from navlab.agents.sb3 import reference
    from navlab.agents.sb3.reference import sb3_gae

    def imports_it(*a):
        from navlab.agents.sb3.reference import sb3_gae as f

        return f(*a)[0]

    def uses_sb3(r, v, st, lv, ld, g, lam):
        import stable_baselines3.common.buffers  # noqa: F401

        return _gae(r, v, st, lv, ld, g, lam)

    def helper(*a):
        return sb3_gae(*a)[0]

    kit = {"the reference itself": sb3_gae, "wrapped": lambda *a: sb3_gae(*a)[0],
           "through the module": lambda *a: reference.sb3_gae(*a)[0], "as a default": lambda *a, f=sb3_gae: f(*a)[0],
           "imported inside": imports_it, "SB3 imported inside": uses_sb3, "through a helper": lambda *a: helper(*a),
           "a partial": functools.partial(sb3_gae), "the check's own module": ex.check_gae}
    for why, fn in kit.items():
        with pytest.raises(AssertionError, match="your own code"):
            ex.check_gae(fn)
    # the same computation written out passes (the guard judges the code, not the numbers)
    assert ex.check_gae(lambda *a: _gae(*a)).startswith("correct")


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
    ref = [fmt.format(b.sb3_policy_loss) for fmt in ("{:.5f}", "{:.4f}", "{:.3f}", "{:.5g}", "{:.3g}")]
    for mode in ("no clip", "only clipped", "max", "sign", "log ratio", "prob difference"):
        with pytest.raises(AssertionError, match="SB3's") as err:
            ex.check_clipped_surrogate(lambda *a, m=mode: loss(*a, mode=m), b)
        assert not [r for r in ref if r in str(err.value)], (mode, str(err.value))  # SB3's number is not handed over
    big = abs(b.sb3_policy_loss) * 10 + 1  # a constant (reading the field inside the answer is refused, below)
    with pytest.raises(AssertionError, match="too high") as err:
        ex.check_clipped_surrogate(lambda *a: big, b)
    assert not [r for r in ref if r in str(err.value)]


def test_clipped_surrogate_check_refuses_the_kits_numbers(ppo_batch):
    """Reading SB3's logged loss off the batch, or calling into the kit or SB3, is no answer."""
    from navlab.experiments import ch04

    b = ppo_batch
    for fn in (lambda *a: b.sb3_policy_loss, lambda *a: ppo_batch.sb3_policy_loss,
               lambda *a: ch04.ppo_fixed_batch().sb3_policy_loss, ch04.ppo_fixed_batch):
        with pytest.raises(AssertionError, match="your own code"):
            ex.check_clipped_surrogate(fn, b)
