"""Checks for chapter 04's exercises (notebook ``04_ppo_reward_tradeoffs_usv``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; an answer left as
``None`` is reported as not answered. ``tests/test_exercises_ch04.py`` shows each check rejecting
plausible wrong answers.

* Exercise 1 — reward arithmetic (Eqs. 10-11): :func:`balancing_gamma_oa`, :func:`check_penalty_balance`;
* Exercise 2 — choosing weights from the measured CA1 table: :func:`check_ca1_choice`;
* Exercise 3 — predict, then test a speed-clearance point: :func:`prediction_error` (rejects a
  prediction no WAM-V could produce, e.g. the two numbers swapped, and reports the errors) and
  :func:`check_prediction_band` (grades it: within the measured spread, with a floor);
* Exercise 4 — GAE (Eq. of Schulman et al. 2016, as SB3's ``RolloutBuffer``): :func:`check_gae`;
* Exercise 5 — PPO's clipped surrogate against SB3's on a fixed batch: :func:`check_clipped_surrogate`
  (batch from :func:`navlab.experiments.ch04.ppo_fixed_batch`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from navlab.envs.usv import RewardConfig, RewardConfigError, USVParams, reward_terms, scenario_config
from navlab.exercises.checks import as_float, check_advantages, close, direction, random_rollouts, reject_kit_answer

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
def check_ca1_choice(name: str | None, summary: pd.DataFrame) -> str:
    """Notebook 04's "choosing weights" exercise: the Table 1 agent (``C_i_j``) whose pooled CA1 success
    rate has the highest lower end of its Wilson 95 % interval (:func:`navlab.claims.wilson_interval`);
    an agent tied with it passes too. ``summary`` is :func:`navlab.experiments.ch04.summarise`
    (``target_reached`` in percent and ``episodes`` per seed); the successes are pooled over each agent's
    seeds, and rows of other agents (D1/D2) are not candidates.

    Why the lower end and not a fixed level: the exercise once asked for an interval wholly above 90 %,
    which no agent of the quick set reaches (docs/ch04.md: the best, C_1_3, is 84.5 % [81.4, 87.2] over 600
    episodes), so it could not be passed at the classroom budget. The lower end is the rate one can vouch
    for at 95 % confidence: it ranks a reliably good agent above one that is high by luck over a few
    episodes. A wrong answer is told its own interval, never which agent is best."""
    import re

    from navlab.claims import fmt_rate, wilson_interval

    if name is None:
        return "not answered yet: set MY_CA1_CHOICE to a name like 'C_1_2'"
    if "episodes" not in summary:
        raise ValueError("summary needs an 'episodes' column (navlab.experiments.ch04.summarise has one)")
    assert (summary["name"] == name).any(), f"{name!r} is not in the evaluated table; pick one of {list(summary['name'].unique())}"
    assert re.fullmatch(r"C_\d_\d", str(name)), f"{name!r} is not a Table 1 agent (C_i_j): the D1/D2 rows are not candidates"
    grid = summary[summary["name"].astype(str).str.fullmatch(r"C_\d_\d")]
    n = grid.groupby("name")["episodes"].sum().astype(int)
    k = (grid["target_reached"] / 100.0 * grid["episodes"]).groupby(grid["name"]).sum().round().astype(int)
    lower = {a: wilson_interval(int(k[a]), int(n[a]))[0] for a in n.index if n[a] > 0}
    assert name in lower, f"{name} has no evaluated episodes"
    best = max(lower.values())
    assert lower[name] >= best - 1e-12, (
        f"{name} reached the target in {fmt_rate(int(k[name]), int(n[name]))} of our episodes: the lower end of "
        f"its Wilson 95 % interval ({100 * lower[name]:.1f} %) is not the highest; another Table 1 agent's interval "
        "starts higher")
    return (f"correct: {name} reached the target in {fmt_rate(int(k[name]), int(n[name]))} of our CA1 episodes, "
            "the highest lower end of a Wilson 95 % interval among the Table 1 agents")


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


#: Exercise 3's band: a prediction passes within one standard deviation (over the successful
#: evaluation episodes) of the measured mean, and never closer than these floors demand.
BAND_FLOOR_M = 2.0
BAND_FLOOR_MPS = 0.1


def check_prediction_band(predicted: tuple[float, float] | None, episodes: pd.DataFrame,
                          scenario: str = "CA1") -> str:
    """Exercise 3, graded: ``predicted = (min_distance_m, mean_velocity_mps)`` must lie within the
    band of the measured successful episodes of ``episodes`` (from
    :func:`navlab.experiments.ch04.evaluate`): |error| ≤ max(std over episodes, floor) for each
    (floors :data:`BAND_FLOOR_M`, :data:`BAND_FLOOR_MPS`). Impossible predictions are rejected first
    (:func:`prediction_error`). ``ValueError`` if fewer than 2 episodes reached the target (no spread)."""
    if predicted is None:
        return "not answered yet: set MY_PREDICTION = (min_distance_m, mean_velocity_mps)"
    ok = episodes[episodes["outcome"] == "target_reached"]
    if len(ok) < 2:
        raise ValueError(f"only {len(ok)} of {len(episodes)} episodes reached the target: no spread to grade against; "
                         "train longer (budget quick) and evaluate again")
    md, mv = float(ok["min_distance"].mean()), float(ok["mean_velocity"].mean())
    report = prediction_error(predicted, (md, mv), scenario)
    pd_, pv = (float(x) for x in predicted)
    bd = max(float(ok["min_distance"].std()), BAND_FLOOR_M)
    bv = max(float(ok["mean_velocity"].std()), BAND_FLOOR_MPS)
    # a wrong prediction is told which part is off and in which direction, not the measured means: a student
    # who pasted them back would pass without predicting anything
    parts = [f"the {what} is {'inside the band' if abs(x - m) <= b else ('too high' if x > m else 'too low')}"
             for what, x, m, b in (("distance", pd_, md, bd), ("speed", pv, mv, bv))]
    assert abs(pd_ - md) <= bd and abs(pv - mv) <= bv, (
        f"predicted ({pd_:.1f} m, {pv:.2f} m/s): {' and '.join(parts)}; the band is ±{bd:.1f} m and ±{bv:.2f} m/s "
        f"(one std over {len(ok)} successful episodes). "
        "Where does γ_OA = 0.3 fall between the grid's γ_OA = 0.1 and 1 agents on the scatter plot?")
    return f"within the band (±{bd:.1f} m, ±{bv:.2f} m/s): {report}"


# --------------------------------------------------------------------------- exercise 4: GAE
#: Exercise 4's rollouts: (T, n_envs, λ) each, episode ends inside (:func:`navlab.exercises.checks.random_rollouts`)
GAE_SHAPES = ((6, 4, 0.95), (20, 2, 0.9), (8, 3, 0.0), (5, 1, 1.0))


def check_gae(student_fn, seed: int = 0) -> str:
    """Exercise 4: ``student_fn(rewards, values, episode_starts, last_values, last_dones, gamma, lam)``
    returns GAE advantages (T, n_envs): δ_t = r_t + γ V(s_{t+1}) (1 − done_t) − V(s_t),
    A_t = δ_t + γλ (1 − done_t) A_{t+1}. Compared with SB3's ``RolloutBuffer.compute_returns_and_advantage``
    on fixed random rollouts (episode ends inside, λ ∈ {0.95, 0.9, 0, 1}) by the shared
    :func:`navlab.exercises.checks.check_advantages`: a wrong answer is located, SB3's value never shown;
    the kit's own GAE (or SB3's) is refused as an answer."""
    return check_advantages(
        student_fn, random_rollouts(seed, GAE_SHAPES), pass_lambda=True, label="SB3's RolloutBuffer",
        not_answered="not answered yet: fill in gae() above",
        hint="run backwards; done_t is episode_starts[t + 1] (last_dones for the last step); both the bootstrap "
             "γV(s_{t+1}) and the carried γλA_{t+1} stop at an episode end.")


# --------------------------------------------------------------------------- exercise 5: the clipped surrogate
#: Exercise 5 compares with SB3's float32 loss to this relative tolerance.
SURROGATE_RTOL = 1e-4


def check_clipped_surrogate(student_fn, batch=None) -> str:
    """Exercise 5: ``student_fn(advantages, log_prob_new, log_prob_old, clip_range)`` returns PPO's
    policy loss −mean(min(ρ A, clip(ρ, 1 − ε, 1 + ε) A)) with ρ = π_new/π_old = exp(log π_new − log π_old).
    Compared with what SB3's ``PPO.train`` logged on the same batch (relative :data:`SURROGATE_RTOL`;
    ``batch``: :func:`navlab.experiments.ch04.ppo_fixed_batch`). A wrong answer is told its direction,
    never SB3's number; the kit's code (or a read of ``batch.sb3_policy_loss``) is refused as an answer."""
    reject_kit_answer(student_fn, "clipped_surrogate")
    if batch is None:
        from navlab.experiments.ch04 import ppo_fixed_batch

        batch = ppo_fixed_batch()
    got = student_fn(batch.advantages.copy(), batch.log_prob_new.copy(), batch.log_prob_old.copy(), batch.clip_range)
    if got is None:
        return "not answered yet: fill in clipped_surrogate() above"
    got, want = as_float(got, "the loss"), batch.sb3_policy_loss
    # SB3's number is not printed: a student could paste it back as a constant
    assert close(got, want, SURROGATE_RTOL), (
        f"yours {got:.5f} is {direction(got, want)} compared with SB3's on the same batch. Hints: ρ is a ratio of "
        "probabilities, so exp of the log difference; take the smaller (pessimistic) of the two terms, then the "
        "mean, and minimise its negative.")
    return (f"correct: {got:.5f} = SB3's PPO.train on the same batch ({100 * batch.sb3_clip_fraction:.0f} % of the "
            f"ratios were clipped at ε = {batch.clip_range:g})")
