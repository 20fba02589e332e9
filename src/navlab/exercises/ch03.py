"""Checks for chapter 03's exercises (notebook ``03_dqn_vs_a2c_connectivity``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; an answer left as
``None`` is reported as not attempted. ``tests/test_exercises_ch03.py`` shows each check rejecting
plausible wrong answers.

* Exercise 1 — the broken-line overhead of 8 headings: :func:`octile_length`,
  :func:`check_octile_overhead`;
* Exercise 2 — the price of a wall (Eq. 1, LoS vs NLoS exponent): :func:`lone_bs_scene`,
  :func:`check_nlos_drop`;
* Exercise 3 — make DQN and A2C disagree: :func:`disagreement`, :func:`check_disagreement`;
* Exercise 4 — DQN's TD loss with replay and a target network, against SB3's on the same batch:
  :func:`check_dqn_td_loss` (batch from :func:`navlab.experiments.ch03.dqn_fixed_batch`);
* Exercise 5 — A2C's advantages and its three losses, against SB3's: :func:`check_a2c_advantages`,
  :func:`check_a2c_losses` (rollout from :func:`navlab.experiments.ch03.a2c_fixed_rollout`).

Exercise 1 is graded by :func:`check_broken_line`: the diagonal and straight parts as well as the
overhead, so that the answer is not one call of :func:`octile_length` away.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from navlab.envs.connectivity_city import GOAL, START_POINTS, default_scene
from navlab.envs.radio import BaseStation, Building, RadioParams, Scene, sinr_db
from navlab.exercises.checks import as_float, check_advantages, close, direction, random_rollouts, reject_kit_answer

NOT_ATTEMPTED = "not attempted yet: fill in the cell above and run this check again"

#: Exercise 1 accepts an answer within this many metres of the exact overhead.
OCTILE_TOLERANCE_M = 1.0
#: Exercise 2 accepts an answer within this many dB of Eq. 1's value.
NLOS_TOLERANCE_DB = 0.1
#: Exercise 3: the placement must make the two agents' average SINR differ by at least this many
#: dB more than in the default city (a BS nudged by a metre changes the gap by hundredths of a dB,
#: which is not "making them disagree").
DISAGREEMENT_MARGIN_DB = 1.0


# --------------------------------------------------------------------------- exercise 1
def octile_length(start: Sequence[float], goal: Sequence[float]) -> float:
    """Shortest length (m) of a path made of moves along the 8 headings of Table 4.1 from ``start``
    to ``goal`` (x, y in m), ignoring the remainder below one step: the diagonal part covers
    min(|dx|, |dy|)·√2, the rest goes straight. (The broken-line overhead of DQN.)"""
    dx, dy = abs(goal[0] - start[0]), abs(goal[1] - start[1])
    return math.sqrt(2) * min(dx, dy) + (max(dx, dy) - min(dx, dy))


def octile_overhead(start: int) -> float:
    """Extra length (m) of the best 8-heading line over the straight line from Table 5.1's start
    ``start`` (an index of ``START_POINTS``) to the goal centre."""
    s = START_POINTS[int(start)]
    return octile_length(s, GOAL) - math.dist(s, GOAL)


def check_octile_overhead(answer_m: float | None, start: int = 2) -> str:
    """Exercise 1: the extra length (m) of the best 8-heading broken line over the straight line
    from Table 5.1's start ``start`` to the goal centre. Raises ``AssertionError`` when off by more
    than :data:`OCTILE_TOLERANCE_M`."""
    if answer_m is None:
        return NOT_ATTEMPTED
    s = START_POINTS[int(start)]
    expected = octile_overhead(start)
    assert math.isfinite(float(answer_m)) and abs(float(answer_m) - expected) <= OCTILE_TOLERANCE_M, (
        f"not quite: {answer_m!r} m. Hint: split the move into a diagonal part and a straight part, "
        "and give the difference from the straight line, not the broken line's length.")
    return f"correct: the broken line is {expected:.1f} m longer than the straight {math.dist(s, GOAL):.1f} m"


# --------------------------------------------------------------------------- exercise 2
def lone_bs_scene(building_between: bool) -> Scene:
    """A scene with one BS at (250, 250) and optionally one tall building between it and (250, 400)."""
    blds = (Building(250.0, 330.0, 40.0, 20.0, 110.0),) if building_between else ()
    return Scene(buildings=blds, base_stations=(BaseStation(250.0, 250.0),))


def nlos_drop_db() -> tuple[float, float]:
    """``(by_hand, model)``: the SINR drop (dB) the wall of :func:`lone_bs_scene` causes for a UAV at
    (250, 400, 100), from Eq. 1 by hand (``10·(β_N − β_L)·log10(d)``, d the 3-D distance) and from
    the radio model (:func:`navlab.envs.radio.sinr_db`)."""
    p = np.array([[250.0, 400.0, 100.0]])
    model = float(sinr_db(p, lone_bs_scene(False))[0] - sinr_db(p, lone_bs_scene(True))[0])
    r = RadioParams()
    return 10 * (r.nlos_exponent - r.los_exponent) * math.log10(_uav_to_lone_bs_m()), model


def _uav_to_lone_bs_m() -> float:
    """3-D distance (m) from the UAV at (250, 400, 100) to the BS of :func:`lone_bs_scene`."""
    bs = lone_bs_scene(False).base_stations[0]
    return math.dist((250.0, 400.0, 100.0), (bs.x, bs.y, bs.height))


def check_nlos_drop(answer_db: float | None) -> str:
    """Exercise 2: by how many dB does a building between the UAV at (250, 400, 100) and the lone
    BS at (250, 250, 20) lower the SINR? Answer from Eq. 1 by hand; the check compares with both
    your formula's value and the radio model. Raises ``AssertionError`` when off by more than
    :data:`NLOS_TOLERANCE_DB`."""
    if answer_db is None:
        return NOT_ATTEMPTED
    by_hand, model = nlos_drop_db()
    assert abs(model - by_hand) < 1e-6, "the radio model disagrees with Eq. 1; report a bug"
    assert math.isfinite(float(answer_db)) and abs(float(answer_db) - by_hand) <= NLOS_TOLERANCE_DB, (
        f"not quite: {answer_db!r} dB. Hint: only the exponent of (x² + Δγ²)^(−β/2) changes, and x² + Δγ² "
        "is the squared 3-D distance.")
    return f"correct: {by_hand:.2f} dB = 10·(β_N − β_L)·log10({_uav_to_lone_bs_m():.1f} m)"


# --------------------------------------------------------------------------- exercise 3
def disagreement(bs_index: int, x: float, y: float, start: int = 0, omega2: float = 0.5,
                 seed: int = 0) -> float:
    """|avg SINR(A2C) − avg SINR(DQN)| (dB) of the pretrained agents flown from ``start`` in the city
    with BS ``bs_index`` at (x, y) m (the flights of :func:`navlab.widgets.ch03.fly_pretrained`)."""
    from navlab.experiments.ch03 import fly_pretrained, scene_with_bs

    scene = scene_with_bs(bs_index, x, y)
    runs = {r["algorithm"]: r for r in fly_pretrained(omega2, start, scene, seed)}
    return abs(runs["A2C"]["avg_sinr_db"] - runs["DQN"]["avg_sinr_db"])


def check_disagreement(placement: tuple[int, float, float] | None, start: int = 0,
                       margin_db: float = DISAGREEMENT_MARGIN_DB) -> str:
    """Exercise 3: ``placement = (bs_index, x, y)``, a BS placement where the pretrained DQN and A2C
    (ω2 = 0.5) disagree, in average SINR from ``start``, by at least ``margin_db`` dB more than in
    the default city. Raises ``AssertionError`` otherwise, ``ValueError`` for an invalid placement
    (a BS inside a building or outside the area)."""
    if placement is None:
        return NOT_ATTEMPTED
    try:
        bs_index, x, y = placement
    except (TypeError, ValueError) as err:
        raise ValueError(f"placement must be (bs_index, x, y), got {placement!r}") from err
    base = default_scene().base_stations[int(bs_index)]
    ref = disagreement(bs_index, base.x, base.y, start)
    got = disagreement(bs_index, x, y, start)
    assert got >= ref + margin_db, (
        f"at BS {bs_index} = ({x:g}, {y:g}) they differ by {got:.2f} dB, not at least {margin_db:g} dB more than "
        f"the {ref:.2f} dB of the default city. Hint: put the BS near one path but not the other.")
    return f"correct: {got:.2f} dB apart (default city: {ref:.2f} dB)"


def check_broken_line(answer: tuple[float, float, float] | None, start: int = 0) -> str:
    """Exercise 1: ``answer = (diagonal_m, straight_m, overhead_m)`` for the shortest 8-heading line
    from Table 5.1's start ``start`` to the goal centre: the length of its diagonal run, of its
    straight run, and how much longer the whole is than the straight line. Each within
    :data:`OCTILE_TOLERANCE_M`; raises ``AssertionError`` naming the part that is off."""
    if answer is None:
        return NOT_ATTEMPTED
    try:
        diag, straight, over = (float(v) for v in answer)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"give three numbers (diagonal_m, straight_m, overhead_m), got {answer!r}") from err
    s = START_POINTS[int(start)]
    dx, dy = abs(GOAL[0] - s[0]), abs(GOAL[1] - s[1])
    want = {"diagonal run": math.sqrt(2) * min(dx, dy), "straight run": max(dx, dy) - min(dx, dy),
            "overhead": octile_overhead(start)}
    for (part, w), got in zip(want.items(), (diag, straight, over)):
        assert math.isfinite(got) and abs(got - w) <= OCTILE_TOLERANCE_M, (
            f"the {part} is not {got:g} m. Hint: the diagonal run covers min(|dx|, |dy|) in both x and y "
            "(each 45° move of length L advances L/√2 in each), the straight run the rest of the longer side; "
            "the overhead is (diagonal + straight) − the straight-line distance.")
    return (f"correct: {want['diagonal run']:.1f} m diagonal + {want['straight run']:.1f} m straight = "
            f"{want['diagonal run'] + want['straight run']:.1f} m, {want['overhead']:.1f} m more than the straight "
            f"{math.dist(s, GOAL):.1f} m")


# --------------------------------------------------------------------------- exercise 4: DQN's TD loss
#: Exercises 4 and 5 compare with SB3's float32 numbers to this relative tolerance.
LOSS_RTOL = 1e-4


def _close(got: float, want: float) -> bool:
    return close(got, want, LOSS_RTOL)


def _huber(x: np.ndarray) -> np.ndarray:
    a = np.abs(x)
    return np.where(a < 1.0, 0.5 * x * x, a - 0.5)


def check_dqn_td_loss(student_fn, batch=None) -> str:
    """Exercise 4: ``student_fn(batch)`` returns DQN's loss on a replay batch (a
    :class:`navlab.experiments.ch03.DQNBatch`): the mean Huber loss between Q(s, a) of the online
    net and the TD target ``r + γ (1 − done) max_a' Q_target(s', a')`` of the *target* net. Compared
    with the loss SB3's ``DQN.train`` computed on the same batch (relative :data:`LOSS_RTOL`); a
    wrong answer that matches a common mistake is named, SB3's number never shown; the kit's code (or a
    read of ``batch.sb3_loss``) is refused as an answer."""
    reject_kit_answer(student_fn, "dqn_td_loss")
    if batch is None:
        from navlab.experiments.ch03 import dqn_fixed_batch

        batch = dqn_fixed_batch()
    got = student_fn(batch)
    if got is None:
        return NOT_ATTEMPTED
    got = as_float(got, "the loss")
    want = batch.sb3_loss
    if _close(got, want):
        return f"correct: {got:.5f}, SB3's DQN.train computed {want:.5f} on the same batch"
    idx = np.arange(len(batch.actions))
    q_sa = batch.q_online[idx, batch.actions]
    r, g, nd = batch.rewards, batch.gamma, 1.0 - batch.dones
    mistakes = {
        "the TD target used the online net, not the target net": _huber(q_sa - (r + g * nd * batch.q_next_online.max(1))).mean(),
        "squared error instead of SB3's Huber (smooth L1) loss": (0.5 * (q_sa - (r + g * nd * batch.q_next_target.max(1))) ** 2).mean(),
        "squared error (without the ½) instead of the Huber loss": ((q_sa - (r + g * nd * batch.q_next_target.max(1))) ** 2).mean(),
        "the target bootstraps after terminal transitions (forgot (1 − done))": _huber(q_sa - (r + g * batch.q_next_target.max(1))).mean(),
        "max_a Q(s, a) instead of Q(s, a) for the action taken": _huber(batch.q_online.max(1) - (r + g * nd * batch.q_next_target.max(1))).mean(),
    }
    named = [why for why, v in mistakes.items() if _close(got, float(v))]
    # SB3's number is not printed: it would hand the answer to a student who only prints it back
    raise AssertionError(f"your loss {got:.5f} is {direction(got, want)} compared with SB3's on the same batch"
                         + (f": looks like {named[0]}" if named else
                            "; check the TD target (target net, (1 − done)) and the Huber loss, averaged over the batch"))


# --------------------------------------------------------------------------- exercise 5: A2C
#: Exercise 5a's random rollouts: (T, n_envs, λ = 1: A2C's n-step returns) each
ADVANTAGE_SHAPES = ((5, 8, 1.0), (16, 3, 1.0), (7, 1, 1.0))


def check_a2c_advantages(student_fn, batch=None, seed: int = 0) -> str:
    """Exercise 5a: ``student_fn(rewards, values, episode_starts, last_values, last_dones, gamma)``
    returns A2C's advantages (T, n_envs): the n-step return bootstrapped from V after the rollout
    (or cut where an episode ends) minus V(s_t). Compared with SB3's ``RolloutBuffer`` (λ = 1, as the
    chapter's A2C) on the rollout ``batch`` of the chapter's A2C and on random rollouts, by the shared
    :func:`navlab.exercises.checks.check_advantages` (SB3's values never shown; the kit's code refused)."""
    cases = random_rollouts(seed, ADVANTAGE_SHAPES)
    if batch is not None:
        cases.insert(0, (batch.rewards, batch.values, batch.episode_starts, batch.last_values, batch.last_dones,
                         batch.gamma, 1.0))
    return check_advantages(
        student_fn, cases, pass_lambda=False, label="SB3's RolloutBuffer, λ = 1", not_answered=NOT_ATTEMPTED,
        hint="go backwards from the last step; the return after the last step is V(last) unless that step ended its "
             "episode; episode_starts[t + 1] = 1 means step t ended one (nothing from t + 1 on belongs to it); the "
             "advantage is the return minus V(s_t).")


def check_a2c_losses(student_fn, batch=None) -> str:
    """Exercise 5b: ``student_fn(advantages, returns, values, log_prob, entropy)`` returns
    ``(policy_loss, value_loss, entropy_loss)`` of A2C: −mean(A·log π(a|s)), mean((R − V)²) and
    −mean(entropy). Compared with what SB3's ``A2C.train`` logged on the same rollout (relative
    :data:`LOSS_RTOL`); a wrong loss is named with its direction, never SB3's number; the kit's code (or a
    read of ``batch.sb3_losses``) is refused as an answer."""
    reject_kit_answer(student_fn, "a2c_losses")
    if batch is None:
        from navlab.experiments.ch03 import a2c_fixed_rollout

        batch = a2c_fixed_rollout()
    got = student_fn(batch.advantages.copy(), batch.returns.copy(), batch.values.copy(), batch.log_prob.copy(),
                     batch.entropy.copy())
    if got is None:
        return NOT_ATTEMPTED
    try:
        pl, vl, el = (float(x) for x in got)
    except (TypeError, ValueError) as err:
        raise AssertionError(f"return three numbers (policy_loss, value_loss, entropy_loss), got {got!r}") from err
    w = batch.sb3_losses
    for name, value, hint in (("policy_loss", pl, "minimise −A·log π: a positive advantage should raise log π"),
                              ("value_loss", vl, "the critic regresses V(s_t) on the return: squared error, mean"),
                              ("entropy_loss", el, "SB3 minimises −entropy (a bonus for exploring)")):
        # SB3's number is not printed: a student could paste it back as a constant
        assert _close(value, w[name]), (f"{name}: yours {value:.5f} is {direction(value, w[name])} compared with "
                                        f"SB3's. Hint: {hint}.")
    return ("correct: policy {policy_loss:.4f}, value {value_loss:.4f}, entropy {entropy_loss:.4f} "
            "(SB3's A2C.train on the same rollout)").format(**w)
