"""Chapter 03's exercise checks: each accepts the right answer and rejects plausible wrong ones."""

from __future__ import annotations

import math

import pytest

from navlab.envs.connectivity_city import GOAL, START_POINTS, default_scene
from navlab.envs.radio import RadioParams
from navlab.exercises import ch03 as ex


# ------------------------------------------------------------------ exercise 1: the broken-line overhead
def _overhead_by_hand(start):
    s = START_POINTS[start]
    dx, dy = abs(GOAL[0] - s[0]), abs(GOAL[1] - s[1])
    return math.sqrt(2) * min(dx, dy) + max(dx, dy) - min(dx, dy) - math.hypot(dx, dy)


@pytest.mark.parametrize("start", range(len(START_POINTS)))
def test_octile_check_accepts_the_overhead_and_rejects_plausible_mistakes(start):
    right = _overhead_by_hand(start)
    assert right == pytest.approx(ex.octile_overhead(start))
    assert "correct" in ex.check_octile_overhead(right, start)
    assert "correct" in ex.check_octile_overhead(round(right), start)  # rounded to the metre is fine
    s = START_POINTS[start]
    dx, dy = abs(GOAL[0] - s[0]), abs(GOAL[1] - s[1])
    wrong = {
        "the broken line's length, not the overhead": ex.octile_length(s, GOAL),
        "Manhattan (4 headings) instead of 8": dx + dy - math.hypot(dx, dy),
        "the diagonal counted as one step per cell, without sqrt(2)": max(dx, dy) - math.hypot(dx, dy),
        "no overhead at all": 0.0,
        "not a number": float("nan"),
    }
    for why, answer in wrong.items():
        if math.isfinite(answer):  # the mistake really gives another number here, else the test proves nothing
            assert abs(answer - right) > ex.OCTILE_TOLERANCE_M, why
        with pytest.raises(AssertionError):
            ex.check_octile_overhead(answer, start)


def test_octile_length_by_hand():
    assert ex.octile_length((0, 0), (30, 30)) == pytest.approx(30 * math.sqrt(2))
    assert ex.octile_length((0, 0), (90, 30)) == pytest.approx(30 * math.sqrt(2) + 60)
    assert ex.octile_length((10, 10), (10, 70)) == pytest.approx(60)


# ------------------------------------------------------------------ exercise 2: the price of a wall
def test_nlos_check_accepts_eq1_and_rejects_plausible_mistakes():
    r = RadioParams()
    d3 = math.dist((250, 400, 100), (250, 250, 20))  # 170 m
    right = 10 * (r.nlos_exponent - r.los_exponent) * math.log10(d3)
    by_hand, model = ex.nlos_drop_db()
    assert by_hand == pytest.approx(right) and model == pytest.approx(right, abs=1e-6)
    assert "correct" in ex.check_nlos_drop(right)
    assert "correct" in ex.check_nlos_drop(round(right, 2))
    wrong = {
        "horizontal distance (150 m) instead of 3-D": 10 * (r.nlos_exponent - r.los_exponent) * math.log10(150),
        "UAV height instead of the height difference": 10 * (r.nlos_exponent - r.los_exponent)
        * math.log10(math.hypot(150, 100)),
        "20 log10 (amplitude) instead of 10 log10 (power)": 20 * (r.nlos_exponent - r.los_exponent) * math.log10(d3),
        "the NLoS pathloss alone, not the difference": 10 * r.nlos_exponent * math.log10(d3),
        "the ratio in linear units, not dB": (r.nlos_exponent - r.los_exponent) * math.log10(d3),
        "a guess": 3.0,
    }
    for why, answer in wrong.items():
        assert abs(answer - right) > ex.NLOS_TOLERANCE_DB, why
        with pytest.raises(AssertionError, match="not quite"):
            ex.check_nlos_drop(answer)
    assert ex.check_nlos_drop(None) == ex.check_octile_overhead(None) == ex.NOT_ATTEMPTED


# ------------------------------------------------------------------ exercise 3: make DQN and A2C disagree
def test_disagreement_rule_needs_a_clear_margin_over_the_default_city(monkeypatch):
    """The rule alone (the flights replaced by a made-up gap): a placement must beat the default city's
    gap by DISAGREEMENT_MARGIN_DB; a hair above it (a BS nudged by a metre) is not an answer."""
    base = default_scene().base_stations[0]
    gaps = {(base.x, base.y): 0.8, (base.x + 1, base.y): 0.81, (400.0, 100.0): 0.8 + ex.DISAGREEMENT_MARGIN_DB,
            (300.0, 100.0): 0.3}
    monkeypatch.setattr(ex, "disagreement", lambda i, x, y, start=0, omega2=0.5, seed=0: gaps[(x, y)])
    assert "correct" in ex.check_disagreement((0, 400.0, 100.0))
    for placement in ((0, base.x + 1, base.y), (0, 300.0, 100.0), (0, base.x, base.y)):
        with pytest.raises(AssertionError, match="not at least"):
            ex.check_disagreement(placement)
    with pytest.raises(ValueError, match="placement must be"):
        ex.check_disagreement((0, 1.0))
    assert ex.check_disagreement(None) == ex.NOT_ATTEMPTED


def test_disagreement_check_on_the_pretrained_agents():
    base = default_scene().base_stations[0]
    ref = ex.disagreement(0, base.x, base.y)
    assert math.isfinite(ref)
    assert ex.disagreement(0, base.x, base.y) == ref  # greedy flights: the same placement, the same gap
    with pytest.raises(AssertionError):
        ex.check_disagreement((0, base.x, base.y))  # the default city cannot beat itself
    with pytest.raises(AssertionError):
        ex.check_disagreement((0, base.x + 1.0, base.y))  # nor a BS nudged by a metre
    # a BS moved next to the start-0 path (candidates from a coarse 60 m search over the shipped agents):
    # the best of them is a right answer
    candidates = [(2, 90.0, 390.0), (2, 90.0, 270.0), (2, 150.0, 330.0), (0, 330.0, 450.0)]
    best = max(candidates, key=lambda p: ex.disagreement(*p))
    assert ex.disagreement(*best) >= ref + ex.DISAGREEMENT_MARGIN_DB
    assert "correct" in ex.check_disagreement(best)
    with pytest.raises(ValueError):
        ex.check_disagreement((0, 110.0, 200.0))  # inside building 0
