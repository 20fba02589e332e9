"""Checks for chapter 04's exercises (notebook ``04_ppo_reward_tradeoffs_usv``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; an answer left as
``None`` is reported as not answered. ``tests/test_exercises_ch04.py`` shows each check rejecting
plausible wrong answers.

* Exercise 1 — reward arithmetic (Eqs. 10-11): :func:`balancing_gamma_oa`, :func:`check_penalty_balance`;
* Exercise 2 — choosing weights from the measured CA1 table: :func:`check_ca1_choice`;
* Exercise 3 — predict, then test a speed-clearance point: :func:`prediction_error` (rejects a
  prediction no WAM-V could produce, e.g. the two numbers swapped, and reports the errors).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from navlab.envs.usv import RewardConfig, RewardConfigError, USVParams, reward_terms, scenario_config

#: Exercise 1 accepts a γ_OA within this fraction of the exact value (0.075 for 0.0753 passes).
BALANCE_RTOL = 0.01


# --------------------------------------------------------------------------- exercise 1
def balancing_gamma_oa(distance: float = 20.0, gamma_tc: float = 0.05, beta: float = 25.0) -> float:
    """The γ_OA at which one obstacle at ``distance`` m costs per step exactly the best target-course
    reward (χ_T = 0, Eq. 10: γ_TC) earns: γ_OA · exp(−(d/β)⁴) = γ_TC (Eq. 11)."""
    return gamma_tc / math.exp(-((distance / beta) ** 4))


def check_penalty_balance(gamma_oa_answer: float | None, distance: float = 20.0, gamma_tc: float = 0.05,
                          beta: float = 25.0) -> str:
    """Exercise 1: the γ_OA at which one buoy at ``distance`` costs as much per step as the best
    target-course reward (χ_T = 0) earns. Accepts an answer within :data:`BALANCE_RTOL` (relative)
    of :func:`balancing_gamma_oa`; returns a message, raises ``AssertionError`` when wrong."""
    if gamma_oa_answer is None:
        return "not answered yet: set gamma_oa_answer to a number"
    try:
        cfg = RewardConfig(gamma_oa=float(gamma_oa_answer), gamma_tc=gamma_tc, beta=beta)
    except (TypeError, ValueError, RewardConfigError) as err:
        raise AssertionError(f"{gamma_oa_answer!r} is not a valid gamma_OA: {err}") from err
    t = reward_terms(0.0, [distance], cfg)
    want = balancing_gamma_oa(distance, gamma_tc, beta)
    assert abs(cfg.gamma_oa - want) <= BALANCE_RTOL * want, (
        f"with gamma_OA = {cfg.gamma_oa:g}: R_TC = {t.target_course:.4f}, R_OA = {t.obstacle_avoidance:.4f}; "
        "they should cancel (Eqs. 10 and 11 at chi_T = 0)")
    return f"correct: gamma_OA = {cfg.gamma_oa:.4f} balances R_TC = {t.target_course:.4f} at {distance:g} m"


# --------------------------------------------------------------------------- exercise 2
def check_ca1_choice(name: str | None, summary: pd.DataFrame, threshold: float = 90.0) -> str:
    """Exercise 2: a Table 1 agent whose measured CA1 success (``summary`` from
    :func:`navlab.experiments.ch04.summarise`, ``target_reached`` in percent, averaged over its
    seeds) is at least ``threshold`` percent."""
    if name is None:
        return "not answered yet: set MY_CA1_CHOICE to a name like 'C_1_2'"
    rows = summary[summary["name"] == name]
    assert len(rows), f"{name!r} is not in the evaluated table; pick one of {list(summary['name'])}"
    rate = float(rows["target_reached"].mean())
    assert rate >= threshold, f"{name} reached the target in {rate:.1f} % of our episodes (< {threshold:g} %)"
    return f"correct: {name} reached the target in {rate:.1f} % of our CA1 episodes"


# --------------------------------------------------------------------------- exercise 3
def top_speed(params: USVParams | None = None) -> float:
    """The WAM-V's steady surge speed (m/s) at full surge thrust: x_u·u + x_uu·u² = τ_max,surge
    (the hull's damping of :class:`navlab.envs.usv.USVParams`, no current)."""
    p = params or USVParams()
    a, b, c = p.hull.x_uu, p.hull.x_u, -float(p.tau_max[0])
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


def prediction_error(predicted: tuple[float, float] | None, measured: tuple[float, float],
                     scenario: str = "CA1") -> str:
    """Exercise 3: compare a predicted (mean minimum distance [m], mean velocity [m/s]) point with
    the measured one and report both errors.

    A prediction the WAM-V cannot produce is rejected with ``AssertionError``: a distance that is
    not in (0, 2 × the scenario's workspace radius] m, or a velocity that is not in
    (0, 1.5 × :func:`top_speed`] m/s (which also catches the two numbers given the other way round).
    """
    if predicted is None:
        return "not answered yet: set MY_PREDICTION = (min_distance_m, mean_velocity_mps)"
    try:
        pd_, pv = (float(x) for x in predicted)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"a prediction is two numbers (min_distance_m, mean_velocity_mps), got {predicted!r}") from err
    md, mv = (float(x) for x in measured)
    d_max = 2 * scenario_config(scenario).workspace_radius
    v_max = 1.5 * top_speed()
    assert np.isfinite(pd_) and 0 < pd_ <= d_max, (
        f"a minimum distance of {pd_:g} m is impossible in {scenario} (it lies in (0, {d_max:g}] m); "
        "the order is (min_distance_m, mean_velocity_mps)")
    assert np.isfinite(pv) and 0 < pv <= v_max, (
        f"a mean velocity of {pv:g} m/s is impossible for the WAM-V (it lies in (0, {v_max:.1f}] m/s; top speed "
        f"about {top_speed():.1f} m/s); "
        "the order is (min_distance_m, mean_velocity_mps)")
    return (f"predicted ({pd_:.1f} m, {pv:.2f} m/s), measured ({md:.1f} m, {mv:.2f} m/s): "
            f"errors {abs(pd_ - md):.1f} m and {abs(pv - mv):.2f} m/s")
