"""Checks for chapter 03's exercises (notebook ``03_dqn_vs_a2c_connectivity``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; an answer left as
``None`` is reported as not attempted. ``tests/test_exercises_ch03.py`` shows each check rejecting
plausible wrong answers.

* Exercise 1 — the broken-line overhead of 8 headings: :func:`octile_length`,
  :func:`check_octile_overhead`;
* Exercise 2 — the price of a wall (Eq. 1, LoS vs NLoS exponent): :func:`lone_bs_scene`,
  :func:`check_nlos_drop`;
* Exercise 3 — make DQN and A2C disagree: :func:`disagreement`, :func:`check_disagreement`.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from navlab.envs.connectivity_city import GOAL, START_POINTS, default_scene
from navlab.envs.radio import BaseStation, Building, RadioParams, Scene, sinr_db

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
