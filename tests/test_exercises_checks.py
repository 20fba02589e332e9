"""navlab.exercises.checks: the soundness guards every exercise check shares."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from navlab.exercises import checks


def _own(x, y):
    return float(np.mean(np.minimum(x, y)))


class _Callable:
    def __call__(self, x):
        from navlab.agents.sb3.reference import sb3_gae

        return sb3_gae


def test_own_code_is_accepted():
    for fn in (_own, lambda x, y: _own(x, y) + 1, functools.partial(_own, 1.0), np.mean,
               lambda b: b.rewards.sum()):
        checks.reject_kit_answer(fn)  # no error


@pytest.mark.parametrize("fn", [
    pytest.param(lambda *a: __import__("navlab"), id="an import by name"),
    pytest.param(checks.close, id="a kit function"),
    pytest.param(lambda b: b.sb3_loss, id="a batch's sb3 field"),
    pytest.param(functools.partial(checks.close, rtol=1.0), id="a partial of the kit"),
    pytest.param(_Callable(), id="a callable object that imports the kit"),
    pytest.param(lambda *a, f=checks.direction: f(*a), id="a default"),
])
def test_kit_code_is_refused(fn):
    with pytest.raises(AssertionError, match="your own code"):
        checks.reject_kit_answer(fn)


def test_kit_code_in_a_closure_or_a_helper_is_refused():
    from stable_baselines3.common.buffers import RolloutBuffer

    def outer():
        buf = RolloutBuffer

        def inner(*a):
            return buf

        return inner

    with pytest.raises(AssertionError, match="RolloutBuffer"):
        checks.reject_kit_answer(outer())


def test_direction_never_says_the_reference():
    for got, want in ((3.0, 1.234567), (0.1, 1.234567), (1.1, 1.234567), (-1.0, 1.234567)):
        msg = checks.direction(got, want)
        assert "1.23" not in msg and ("too high" in msg) == (got > want)
    assert "sign" in checks.direction(-1.0, 1.234567)


def test_random_rollouts_are_fixed_and_start_episodes_at_zero():
    a, b = checks.random_rollouts(4, ((5, 2, 0.9),)), checks.random_rollouts(4, ((5, 2, 0.9),))
    for x, y in zip(a[0], b[0]):
        np.testing.assert_array_equal(x, y)
    assert (a[0][2][0] == 1).all() and a[0][6] == 0.9 and 0.8 <= a[0][5] <= 0.99
