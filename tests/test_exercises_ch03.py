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
        with pytest.raises(AssertionError) as err:
            ex.check_octile_overhead(answer, start)
        assert not any(f.format(right) in str(err.value) for f in ("{:.1f}", "{:.2f}", "{:g}")), why  # no answer shown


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
        with pytest.raises(AssertionError, match="not quite") as err:
            ex.check_nlos_drop(answer)
        assert not any(f.format(right) in str(err.value) for f in ("{:.1f}", "{:.2f}", "{:g}")), why  # no answer shown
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
    # a BS moved onto the start-0 route (candidates from a coarse 60 m search over the shipped agents):
    # the best of them is a right answer
    candidates = [(2, 270.0, 390.0), (2, 270.0, 330.0), (0, 270.0, 330.0), (1, 450.0, 450.0)]
    best = max(candidates, key=lambda p: ex.disagreement(*p))
    assert ex.disagreement(*best) >= ref + ex.DISAGREEMENT_MARGIN_DB
    assert "correct" in ex.check_disagreement(best)
    with pytest.raises(ValueError):
        ex.check_disagreement((0, 60.0, 420.0))  # inside building 0


# ------------------------------------------------------------------ exercise 1, graded in parts
@pytest.mark.parametrize("start", range(len(START_POINTS)))
def test_broken_line_check_needs_the_parts_not_only_the_total(start):
    s = START_POINTS[start]
    dx, dy = abs(GOAL[0] - s[0]), abs(GOAL[1] - s[1])
    diag, straight = math.sqrt(2) * min(dx, dy), max(dx, dy) - min(dx, dy)
    over = diag + straight - math.hypot(dx, dy)
    assert "correct" in ex.check_broken_line((diag, straight, over), start)
    assert "correct" in ex.check_broken_line((round(diag), round(straight), round(over)), start)
    wrong = {
        "one imported call: the total as diagonal, nothing straight": (ex.octile_length(s, GOAL), 0.0, over),
        "diagonal without sqrt(2)": (min(dx, dy), straight, over),
        "parts swapped": (straight, diag, over),
        "the broken line's length as the overhead": (diag, straight, diag + straight),
    }
    for why, answer in wrong.items():
        with pytest.raises(AssertionError) as err:
            ex.check_broken_line(answer, start)
        msg = str(err.value)
        for x in answer:  # the student's own number may be echoed; the right parts may not
            msg = msg.replace(f"is not {x:g} m", "")
        for w in (diag, straight, over):
            assert not any(f.format(w) in msg for f in ("{:.1f}", "{:.2f}", "{:g}")), (why, msg)
    with pytest.raises(AssertionError, match="three numbers"):
        ex.check_broken_line(over, start)
    assert ex.check_broken_line(None) == ex.NOT_ATTEMPTED


# ------------------------------------------------------------------ exercise 4: DQN's TD loss vs SB3's
import numpy as np  # noqa: E402
import torch  # noqa: E402


@pytest.fixture(scope="module")
def dqn_batch():
    from navlab.experiments.ch03 import dqn_fixed_batch

    return dqn_fixed_batch(seed=0)


def _td(batch, next_q, dones=True, loss="huber", q_sa=None):
    idx = np.arange(len(batch.actions))
    q = batch.q_online[idx, batch.actions] if q_sa is None else q_sa
    target = batch.rewards + batch.gamma * (1 - batch.dones if dones else 1.0) * next_q.max(1)
    if loss == "huber":
        return torch.nn.functional.smooth_l1_loss(torch.tensor(q), torch.tensor(target)).item()
    return float(np.mean((q - target) ** 2))


def test_dqn_batch_is_fixed_and_has_what_the_exercise_needs(dqn_batch):
    from navlab.experiments.ch03 import dqn_fixed_batch

    again = dqn_fixed_batch(seed=0)
    np.testing.assert_array_equal(again.actions, dqn_batch.actions)
    assert again.sb3_loss == pytest.approx(dqn_batch.sb3_loss)
    assert dqn_batch.dones.sum() >= 1 and (dqn_batch.dones == 0).any()  # terminal transitions are in it
    assert not np.allclose(dqn_batch.q_next_online, dqn_batch.q_next_target)  # the target net lags


def test_dqn_check_accepts_the_td_loss_and_rejects_plausible_mistakes(dqn_batch):
    b = dqn_batch
    assert "correct" in ex.check_dqn_td_loss(lambda bb: _td(bb, bb.q_next_target), b)
    assert ex.check_dqn_td_loss(lambda bb: None, b) == ex.NOT_ATTEMPTED
    wrong = {
        "online net": (lambda bb: _td(bb, bb.q_next_online), "online net"),
        "mse": (lambda bb: _td(bb, bb.q_next_target, loss="mse"), "squared error"),
        "no done": (lambda bb: _td(bb, bb.q_next_target, dones=False), "terminal"),
        "max not taken action": (lambda bb: _td(bb, bb.q_next_target, q_sa=bb.q_online.max(1)), "action taken"),
    }
    for why, (fn, named) in wrong.items():
        with pytest.raises(AssertionError, match=named) as err:
            ex.check_dqn_td_loss(fn, b)
        # the message must not hand over SB3's loss (a student could paste it back)
        assert f"{b.sb3_loss:.5f}" not in str(err.value) and f"{b.sb3_loss:.4f}" not in str(err.value), why
    big = 10.0 * b.sb3_loss + 1.0  # a constant (reading .sb3_loss inside the answer is refused)
    with pytest.raises(AssertionError, match="too high") as err:
        ex.check_dqn_td_loss(lambda bb: big, b)
    assert f"{b.sb3_loss:.5f}" not in str(err.value)


# ------------------------------------------------------------------ exercise 5: A2C vs SB3
@pytest.fixture(scope="module")
def a2c_batch():
    from navlab.experiments.ch03 import a2c_fixed_rollout

    return a2c_fixed_rollout(seed=0)


def _adv(r, v, st, lv, ld, g, cut=True, bootstrap=True, baseline=True):
    T = len(r)
    ret = np.zeros_like(r)
    nxt = lv * (1 - ld) if bootstrap else np.zeros_like(lv)
    for t in reversed(range(T)):
        if t < T - 1 and cut:
            nxt = nxt * (1 - st[t + 1])
        ret[t] = r[t] + g * nxt
        nxt = ret[t]
    return ret - v if baseline else ret


def test_a2c_rollout_has_episode_ends(a2c_batch):
    assert a2c_batch.episode_starts[1:].sum() >= 1
    np.testing.assert_allclose(a2c_batch.returns, a2c_batch.advantages + a2c_batch.values, rtol=1e-5)


def test_a2c_advantage_check_accepts_n_step_returns_and_rejects_mistakes(a2c_batch):
    assert "correct" in ex.check_a2c_advantages(_adv, a2c_batch)
    assert ex.check_a2c_advantages(lambda *a: None, a2c_batch) == ex.NOT_ATTEMPTED
    wrong = [lambda *a, m=m: _adv(*a, **m) for m in ({"cut": False}, {"bootstrap": False}, {"baseline": False})]
    # ignoring last_dones: the bootstrap after an ended episode
    wrong.append(lambda r, v, st, lv, ld, g: _adv(r, v, st, lv, np.zeros_like(ld), g))
    for fn in wrong:
        with pytest.raises(AssertionError, match="entries differ") as err:
            ex.check_a2c_advantages(fn, a2c_batch)
        _assert_no_reference_entry(str(err.value), a2c_batch)


def _assert_no_reference_entry(message, batch, seed=0):
    """A wrong advantage is located (case, step, env) but SB3's value there is not in the message."""
    import re

    from navlab.agents.sb3.reference import sb3_gae
    from navlab.exercises.checks import random_rollouts

    m = re.search(r"case (\d+) .*step (\d+), env (\d+)", message)
    assert m, message
    i, t, e = map(int, m.groups())
    cases = [(batch.rewards, batch.values, batch.episode_starts, batch.last_values, batch.last_dones, batch.gamma, 1.0)]
    r, v, st, lv, ld, g, lam = (cases + random_rollouts(seed, ex.ADVANTAGE_SHAPES))[i]
    want = float(sb3_gae(r, v, st, lv, ld, g, lam)[0][t, e])
    for fmt in ("{:.4f}", "{:.3f}", "{:.2f}", "{:.5g}"):
        assert fmt.format(want) not in message, (fmt, message)


def test_a2c_checks_refuse_the_kits_own_computation(a2c_batch, dqn_batch):
    """The kit's reference (or SB3), or the batch's SB3 numbers, passed as the answer are refused before grading."""
    from navlab.agents.sb3.reference import sb3_gae

    for fn in (lambda r, v, st, lv, ld, g: sb3_gae(r, v, st, lv, ld, g, 1.0)[0],
               lambda *a, f=sb3_gae: f(*a, 1.0)[0]):
        with pytest.raises(AssertionError, match="your own code"):
            ex.check_a2c_advantages(fn, a2c_batch)
    w = a2c_batch.sb3_losses
    for fn in (lambda *a: (a2c_batch.sb3_losses["policy_loss"], a2c_batch.sb3_losses["value_loss"],
                           a2c_batch.sb3_losses["entropy_loss"]),
               lambda *a: tuple(w.values()) and ex.check_a2c_losses):
        with pytest.raises(AssertionError, match="your own code"):
            ex.check_a2c_losses(fn, a2c_batch)
    with pytest.raises(AssertionError, match="your own code"):
        ex.check_dqn_td_loss(lambda bb: bb.sb3_loss, dqn_batch)
    import navlab.agents.sb3.reference as kit

    with pytest.raises(AssertionError, match="your own code"):
        ex.check_dqn_td_loss(lambda bb: kit.sb3_gae, dqn_batch)


def test_a2c_loss_check_accepts_sb3s_losses_and_rejects_mistakes(a2c_batch):
    def right(adv, ret, v, logp, ent):
        return -(adv * logp).mean(), ((ret - v) ** 2).mean(), -ent.mean()

    assert "correct" in ex.check_a2c_losses(right, a2c_batch)
    assert ex.check_a2c_losses(lambda *a: None, a2c_batch) == ex.NOT_ATTEMPTED
    wrong = {
        "policy_loss": lambda adv, ret, v, logp, ent: ((adv * logp).mean(), ((ret - v) ** 2).mean(), -ent.mean()),
        "value_loss": lambda adv, ret, v, logp, ent: (-(adv * logp).mean(), np.abs(ret - v).mean(), -ent.mean()),
        "entropy_loss": lambda adv, ret, v, logp, ent: (-(adv * logp).mean(), ((ret - v) ** 2).mean(), ent.mean()),
    }
    ref = [fmt.format(v) for v in a2c_batch.sb3_losses.values() for fmt in ("{:.5f}", "{:.4f}", "{:.3f}", "{:.5g}")]
    for name, fn in wrong.items():
        with pytest.raises(AssertionError, match=name) as err:
            ex.check_a2c_losses(fn, a2c_batch)
        # SB3's losses are not handed over (a student could paste them back)
        assert not [r for r in ref if r in str(err.value)], str(err.value)
    # the value loss against V of the *next* state is another classic slip
    with pytest.raises(AssertionError, match="value_loss"):
        ex.check_a2c_losses(lambda adv, ret, v, logp, ent: (-(adv * logp).mean(), ((ret - np.roll(v, -1, 0)) ** 2).mean(),
                                                            -ent.mean()), a2c_batch)
