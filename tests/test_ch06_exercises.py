"""Chapter 06 exercise checks accept the right answers and reject plausible wrong ones."""

import math
import re

import numpy as np
import pytest

from navlab.agents.safersac.aasp import AASPInfeasibleError, adaptive_bounds, solve_aasp
from navlab.exercises import ch06 as ex

WB = math.pi / 6


def test_sac_target_check():
    b = ex.sac_target_batch(seed=1)
    q = np.minimum(b["q1_next"], b["q2_next"]) - b["ent_coef"] * b["next_log_prob"]
    right = b["rewards"] + (1 - b["dones"]) * b["gamma"] * q
    assert "correct" in ex.check_sac_target(right, b)
    assert "not answered" in ex.check_sac_target(None, b)
    wrongs = [
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (np.minimum(b["q1_next"], b["q2_next"])),  # no entropy term
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (b["q1_next"] - b["ent_coef"] * b["next_log_prob"]),  # Q1 only
        b["rewards"] + b["gamma"] * q,  # ignores done
        b["rewards"] + (1 - b["dones"]) * b["gamma"] * (np.minimum(b["q1_next"], b["q2_next"]) + b["ent_coef"] * b["next_log_prob"]),
    ]
    assert np.any(b["dones"] == 1)
    for w in wrongs:
        with pytest.raises(AssertionError):
            ex.check_sac_target(w, b)


def _reveals(msg, values, inputs=()):
    """Which of ``values`` (the expected answer) the message prints in a usual format; values equal to one
    of ``inputs`` (given to the student anyway, e.g. a base-box bound) are not counted."""
    out = []
    for v in values:
        if any(abs(v - x) < 1e-9 for x in inputs):
            continue
        forms = {f"{v:.2f}", f"{v:.3f}", f"{v:.4f}", repr(round(v, 3)), repr(round(v, 4)), f"{v:g}"}
        out += [f for f in forms if f in msg]
    return out


def _right_aasp(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):
    if d >= th:
        return (v_base[1], -omega_base, omega_base)
    v = 0.5 * v_base[1]
    return (v, -2 * omega_base, omega_base) if rl < rr else (v, -omega_base, 2 * omega_base)


def _hard_coded(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):  # right for the default box only
    return _right_aasp(d, rl, rr, th, dt)


def _respects_displacement(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):
    """Pushes v_max below its envelope where Eq. 9 is infeasible (v_max <= (d_min - ε)/Δt kept, the floor broken)."""
    v, wmin, wmax = _right_aasp(d, rl, rr, th, dt, v_base, omega_base)
    return (min(v, (d - 1.0) / dt), wmin, wmax)


def _raises_when_infeasible(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):
    if d < th and (d - 1.0) / dt < 0.5 * v_base[1]:
        raise ValueError("infeasible")
    return _right_aasp(d, rl, rr, th, dt, v_base, omega_base)


def _base_box_when_infeasible(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):
    if d < th and (d - 1.0) / dt < 0.5 * v_base[1]:
        return (v_base[1], -omega_base, omega_base)
    return _right_aasp(d, rl, rr, th, dt, v_base, omega_base)


def _wrong_tie(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):  # d == θ treated as active
    return _right_aasp(d, rl, rr, th + 1e-9, dt, v_base, omega_base)


def _wrong_side(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):  # steers toward the denser side
    return _right_aasp(d, rr, rl, th, dt, v_base, omega_base)


def _wrong_density_tie(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):  # ρ_left == ρ_right → ω_min branch
    return _right_aasp(d, rl, rr + 1e-9 if rl == rr else rr, th, dt, v_base, omega_base)


def _wrong_velocity(d, rl, rr, th, dt, v_base=(0.5, 5.0), omega_base=WB):  # the displacement bound as v_max
    v, wmin, wmax = _right_aasp(d, rl, rr, th, dt, v_base, omega_base)
    return (min(v_base[1], (d - 1) / dt) if d < th else v, wmin, wmax)


def _five_args(d, rl, rr, th, dt):  # the old signature: no base box
    return _right_aasp(d, rl, rr, th, dt)


OLD_CASES = [c for c in ex.AASP_CASES if "infeasible" not in c.note and "another base box" not in c.note]


def _passes(f, cases):
    return all(np.allclose(f(*c[:5], v_base=c.v_base, omega_base=c.omega_base),
                           adaptive_bounds(*c[:3], theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base,
                                           omega_base=c.omega_base)) for c in cases)


def test_aasp_cases_cover_the_infeasible_case_and_another_base_box():
    notes = [c.note for c in ex.AASP_CASES]
    feasible = [solve_aasp(*c[:3], theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base, omega_base=c.omega_base,
                           eps=ex.AASP_EPS).feasible for c in ex.AASP_CASES]
    assert [("infeasible" in n) for n in notes] == [not f for f in feasible]
    assert sum(not f for f in feasible) >= 2 and any(not f and c.v_base != (0.5, 5.0)
                                                    for f, c in zip(feasible, ex.AASP_CASES))
    other = [c for c in ex.AASP_CASES if (c.v_base, c.omega_base) != ((0.5, 5.0), WB)]
    assert any(c.d_min >= c.theta_obs for c in other) and any(c.rho_left < c.rho_right for c in other)
    assert any(c.d_min == c.theta_obs for c in ex.AASP_CASES) and any(c.rho_left == c.rho_right for c in ex.AASP_CASES)
    for c in [c for c, f in zip(ex.AASP_CASES, feasible) if not f]:  # the documented infeasible behaviour
        with pytest.raises(AASPInfeasibleError):
            adaptive_bounds(*c[:3], theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base, omega_base=c.omega_base,
                            strict=True)
        assert adaptive_bounds(*c[:3], theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base,
                               omega_base=c.omega_base)[0] == 0.5 * c.v_base[1]


def test_aasp_check():
    assert "correct" in ex.check_aasp_closed_form(_right_aasp)
    assert "not answered" in ex.check_aasp_closed_form(None)
    assert "not answered" in ex.check_aasp_closed_form(lambda *a, **k: None)
    for f in (_wrong_tie, _wrong_side, _wrong_density_tie, _wrong_velocity, _five_args):
        with pytest.raises(AssertionError):
            ex.check_aasp_closed_form(f)


@pytest.mark.parametrize("wrong", [_hard_coded, _respects_displacement, _raises_when_infeasible,
                                   _base_box_when_infeasible])
def test_aasp_check_rejects_answers_that_only_the_new_cases_catch(wrong):
    """Right on every feasible case with the default box (the check's old cases), wrong on the new ones."""
    assert _passes(wrong, OLD_CASES)
    with pytest.raises(AssertionError, match="infeasible|another base box"):
        ex.check_aasp_closed_form(wrong)


@pytest.mark.parametrize("wrong", [_wrong_tie, _wrong_side, _wrong_density_tie, _wrong_velocity, _hard_coded,
                                   _respects_displacement, _base_box_when_infeasible])
def test_aasp_check_does_not_print_the_expected_bounds(wrong):
    with pytest.raises(AssertionError) as info:
        ex.check_aasp_closed_form(wrong)
    msg = str(info.value)
    k = int(re.search(r"case (\d+) of", msg).group(1))
    c = ex.AASP_CASES[k - 1]
    want = adaptive_bounds(*c[:3], theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base, omega_base=c.omega_base)
    assert "too" in msg  # it names the bound that is off and the direction
    assert _reveals(msg, want, inputs=c[:5] + c.v_base) == [], msg


RAY_WRONGS = {"proportional scaling": 4.0 * 2.5 / 5.0, "clipping": 2.5, "shifting": 4.0 - 2.5,
              "base centre kept": 2.75 + (1.0 / 2.25) * (4.0 - 2.75), "half-widths swapped": 1.5 + (2.25 / 1.0) * 1.25,
              "rounded to one decimal": 2.1}


def test_ray_map_check():
    right = 0.5 + (2.5 - 0.5) / 4.5 * (4.0 - 0.5)
    assert "correct" in ex.check_ray_map(right)
    assert "not answered" in ex.check_ray_map(None)
    for name, w in RAY_WRONGS.items():
        with pytest.raises(AssertionError) as info:
            ex.check_ray_map(w)
        assert _reveals(str(info.value), [right]) == [], (name, str(info.value))
