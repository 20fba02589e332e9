"""Checks for chapter 06's exercises (notebook ``06_safersac``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; ``None`` is reported as not
answered. ``tests/test_ch06_exercises.py`` shows each check rejecting plausible wrong answers.

* Exercise 1 — SAC's critic target for a fixed batch, checked against the same computation with SB3's own
  networks: :func:`sac_target_batch`, :func:`check_sac_target`;
* Exercise 2 — the AASP closed form (Eqs. 6-9): :func:`check_aasp_closed_form` tests a student function
  ``f(d_min, rho_left, rho_right, theta_obs, dt, v_base, omega_base) -> (v_max, omega_min, omega_max)`` on cases
  that include the tie, the density tie, the infeasible case and a base box other than the default;
* Exercise 3 — ray mapping (Eq. 10): :func:`check_ray_map`.

A wrong answer is told what is wrong (which case, which element, the direction or size of the error, a hint at
the equation), never the expected answer.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np

from navlab.agents.safersac.aasp import adaptive_bounds, ray_map

WB = math.pi / 6


# --------------------------------------------------------------------------- exercise 1
def sac_target_batch(seed: int = 0, batch_size: int = 8) -> dict:
    """A fixed batch and a small SB3 SAC on Pendulum-v1 with its networks: everything Exercise 1 needs.

    Returns dict with ``model`` (SB3 SAC), ``rewards``, ``dones`` (B, 1), ``next_obs`` (B, 3), ``gamma``,
    ``ent_coef`` (α), ``next_actions``, ``next_log_prob`` (sampled once with torch seed ``seed``, so the target
    is deterministic), and ``q1_next``, ``q2_next`` (target critics at (s', a')).
    """
    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC

    th.manual_seed(seed)
    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=[16, 16]), seed=seed,
                device="cpu", ent_coef=0.2)
    rng = np.random.default_rng(seed)
    next_obs = th.as_tensor(rng.uniform(-1, 1, (batch_size, 3)), dtype=th.float32)
    rewards = th.as_tensor(rng.uniform(-10, 0, (batch_size, 1)), dtype=th.float32)
    dones = th.as_tensor((rng.random((batch_size, 1)) < 0.25).astype(np.float32))
    with th.no_grad():
        th.manual_seed(seed)
        a, logp = model.actor.action_log_prob(next_obs)
        q1, q2 = model.critic_target(next_obs, a)
    return {"model": model, "rewards": rewards.numpy(), "dones": dones.numpy(), "next_obs": next_obs.numpy(),
            "gamma": float(model.gamma), "ent_coef": float(model.ent_coef_tensor.item()),
            "next_actions": a.numpy(), "next_log_prob": logp.numpy().reshape(-1, 1), "q1_next": q1.numpy(),
            "q2_next": q2.numpy()}


def reference_target(batch: dict) -> np.ndarray:
    """SB3's SAC target, recomputed with SB3's networks: ``r + (1-d)·γ·(min(Q1', Q2') - α·log π(a'|s'))``."""
    import torch as th

    model = batch["model"]
    with th.no_grad():
        nobs = th.as_tensor(batch["next_obs"])
        a = th.as_tensor(batch["next_actions"])
        q = th.cat(model.critic_target(nobs, a), dim=1).min(dim=1, keepdim=True).values
        q = q - model.ent_coef_tensor * th.as_tensor(batch["next_log_prob"])
        y = th.as_tensor(batch["rewards"]) + (1 - th.as_tensor(batch["dones"])) * model.gamma * q
    return y.numpy()


def check_sac_target(answer: Any, batch: dict) -> str:
    """Exercise 1: ``answer`` (B, 1) must equal SAC's soft TD target for ``batch`` (to 1e-4)."""
    if answer is None:
        return "not answered yet: compute the target as an array of shape (B, 1)"
    y = np.asarray(answer, dtype=float)
    want = reference_target(batch)
    if y.shape != want.shape:
        y = y.reshape(want.shape) if y.size == want.size else y
    assert y.shape == want.shape, f"the target has shape {want.shape}, got {np.asarray(answer).shape}"
    err = float(np.max(np.abs(y - want)))
    assert err < 1e-4, (f"largest difference from SB3's target {err:.4g}: remember the minimum over the twin target "
                        "critics, the entropy term -α·log π(a'|s'), and (1 - done)")
    return f"correct: matches SB3's SAC target (max |difference| {err:.2g})"


# --------------------------------------------------------------------------- exercise 2
class AASPCase(NamedTuple):
    """One case of :func:`check_aasp_closed_form`: the inputs of Eq. 9 and what the case tests."""

    d_min: float
    rho_left: float
    rho_right: float
    theta_obs: float
    dt: float
    v_base: tuple[float, float]
    omega_base: float
    note: str


_VB, _OTHER_VB, _OTHER_WB = (0.5, 5.0), (1.0, 8.0), math.pi / 4
AASP_EPS = 1.0  # ε (m), the paper's safety margin; the student's function uses it implicitly

AASP_CASES = [
    AASPCase(12.0, 1.0, 2.0, 8.0, 0.5, _VB, WB, "beyond θ_obs"),
    AASPCase(8.0, 1.0, 2.0, 8.0, 0.5, _VB, WB, "the tie d_min = θ_obs"),
    AASPCase(4.0, 1.0, 2.0, 8.0, 0.5, _VB, WB, "inside θ_obs, left zone freer"),
    AASPCase(4.0, 2.0, 1.0, 8.0, 0.5, _VB, WB, "inside θ_obs, right zone freer"),
    AASPCase(4.0, 1.0, 1.0, 8.0, 0.5, _VB, WB, "inside θ_obs, the density tie ρ_left = ρ_right"),
    AASPCase(6.5, 0.0, 3.0, 7.0, 0.25, _VB, WB, "inside θ_obs, left zone freer"),
    AASPCase(9.0, 3.0, 0.0, 10.0, 1.0, _VB, WB, "inside θ_obs, right zone freer"),
    # infeasible: (d_min - ε)/Δt < 0.5·v_base,max (below 2.25 m at Δt = 0.5 s with the default box)
    AASPCase(1.6, 1.0, 2.0, 8.0, 0.5, _VB, WB, "infeasible (Eq. 9 has no solution)"),
    AASPCase(2.0, 2.0, 2.0, 8.0, 0.5, _VB, WB, "infeasible, density tie"),
    # another base box: v ∈ [1, 8] m/s, ω_base = π/4
    AASPCase(12.0, 1.0, 2.0, 10.0, 0.5, _OTHER_VB, _OTHER_WB, "another base box, beyond θ_obs"),
    AASPCase(5.0, 1.0, 2.0, 10.0, 0.5, _OTHER_VB, _OTHER_WB, "another base box, left zone freer"),
    AASPCase(5.0, 3.0, 1.0, 10.0, 0.5, _OTHER_VB, _OTHER_WB, "another base box, right zone freer"),
    AASPCase(2.5, 3.0, 1.0, 10.0, 0.5, _OTHER_VB, _OTHER_WB, "another base box, infeasible"),
]


def _pi_text(w: float) -> str:
    for k in range(1, 13):
        if abs(w * k - math.pi) < 1e-12:
            return "π" if k == 1 else f"π/{k}"
    return f"{w:g}"


def _case_text(c: AASPCase) -> str:
    return (f"d_min={c.d_min:g} m, ρ_left={c.rho_left:g}, ρ_right={c.rho_right:g}, θ_obs={c.theta_obs:g} m, "
            f"Δt={c.dt:g} s, base box v ∈ [{c.v_base[0]:g}, {c.v_base[1]:g}] m/s, ω_base={_pi_text(c.omega_base)}")


def _aasp_hint(c: AASPCase) -> str:
    if c.d_min >= c.theta_obs:
        hint = "J ≡ 0 here (φ = 1 − d_min/θ_obs ≤ 0, Eq. 6): nothing is adapted"
    else:
        hint = ("J is linear in (v_max, ω_min, ω_max) with weight φ > 0: each bound J contains goes to the end of its "
                "interval in Eq. 9 that its coefficient favours (Eqs. 7-8); the yaw bound J does not contain keeps "
                "its base value")
        if c.rho_left == c.rho_right:
            hint += "; ρ_left = ρ_right falls in Eq. 8's \"otherwise\" branch"
        if (c.d_min - AASP_EPS) / c.dt < 0.5 * c.v_base[1]:
            hint += (f"; here (d_min − ε)/Δt (ε = {AASP_EPS:g} m) is below v_max's lower limit, so Eq. 9 has no "
                     "solution: return the least-violating box the notebook describes (keep v_max inside its "
                     "envelope, ω as in any case inside θ_obs; do not raise)")
    if c.v_base != _VB or c.omega_base != WB:
        hint += "; the base box is not the default here: use v_base and omega_base, no hard-coded speeds or π/6"
    return hint


def check_aasp_closed_form(f: Callable[..., Any] | None) -> str:
    """Exercise 2: ``f(d_min, rho_left, rho_right, theta_obs, dt, v_base=(0.5, 5.0), omega_base=π/6)`` must return
    Eq. 9's optimum (base values for the bounds J does not decide; the least-violating box of
    :func:`~navlab.agents.safersac.aasp.adaptive_bounds` where Eq. 9 is infeasible) on every case of
    :data:`AASP_CASES`: the tie, the density tie, two infeasible cases and a base box other than the default.

    A wrong answer is told which case and which bound is off and in which direction, never the expected values.
    """
    if f is None:
        return "not answered yet: define a function and pass it"
    for k, c in enumerate(AASP_CASES, start=1):
        want = adaptive_bounds(c.d_min, c.rho_left, c.rho_right, theta_obs=c.theta_obs, dt=c.dt, v_base=c.v_base,
                               omega_base=c.omega_base, eps=AASP_EPS)
        where = f"case {k} of {len(AASP_CASES)} ({c.note}: {_case_text(c)})"
        try:
            out = f(c.d_min, c.rho_left, c.rho_right, c.theta_obs, c.dt, v_base=c.v_base, omega_base=c.omega_base)
        except TypeError as err:
            raise AssertionError(f"{where}: calling your function failed ({err}); it must accept "
                                 "(d_min, rho_left, rho_right, theta_obs, dt, v_base, omega_base) as in the "
                                 "template") from err
        except Exception as err:  # noqa: BLE001 - report any failure of the student's function
            raise AssertionError(f"{where}: your function raised {err!r}. {_aasp_hint(c)}") from err
        if out is None:
            if k == 1:
                return "not answered yet: fill in my_bounds() above"
            raise AssertionError(f"{where}: your function returned None")
        try:
            got = tuple(float(x) for x in out)
        except (TypeError, ValueError) as err:
            raise AssertionError(f"{where}: return three numbers (v_max, omega_min, omega_max), got {out!r}") from err
        assert len(got) == 3, f"{where}: return three numbers (v_max, omega_min, omega_max), got {len(got)}"
        off = [f"{name} is too {'high' if g > w else 'low'}"
               for name, g, w in zip(("v_max", "omega_min", "omega_max"), got, want) if not abs(g - w) <= 1e-6]
        rest = " (the other bound is right)" if len(off) == 2 else " (the others are right)" if len(off) == 1 else ""
        assert not off, f"{where}: {', '.join(off)}{rest}. Hint: {_aasp_hint(c)}"
    return (f"correct on all {len(AASP_CASES)} cases (including d_min = θ_obs, ρ_left = ρ_right, the infeasible "
            "case and another base box)")


# --------------------------------------------------------------------------- exercise 3
def check_ray_map(answer: Any, a: float = 4.0, v_max: float = 2.5) -> str:
    """Exercise 3: the mapped speed of ``a`` m/s from [0.5, 5] into [0.5, v_max] (Eq. 10).

    A wrong answer is told the direction and order of magnitude of its error and, for the mistakes recognised
    (outside the adapted interval, proportional scaling, clipping), what is wrong; never the expected value.
    """
    if answer is None:
        return "not answered yet: set mapped to a speed in m/s"
    got = float(answer)
    want = float(ray_map(a, 0.5, 5.0, 0.5, v_max))
    err = got - want
    if abs(err) < 1e-3:
        return f"correct: {a:g} m/s maps to {want:.4f} m/s"
    eq = ("Eq. 10: a^m = c^m + (λ^m/λ)(a − c), with c, λ the centre and half-width of the base interval [0.5, 5] and "
          "c^m, λ^m those of the adapted interval [0.5, v_max]")
    if not 0.5 <= got <= v_max:
        why = ("your speed lies outside the adapted interval [0.5, v_max]: Eq. 10 maps the base interval onto it, "
               "end to end")
    elif abs(got - a * v_max / 5.0) < 1e-3:
        why = "that is proportional scaling a·v_max/5, which would send 0.5 m/s below the adapted interval's lower end"
    elif abs(got - v_max) < 1e-3:
        why = "that is clipping to v_max: Eq. 10 is affine and keeps the action's relative position, it does not clip"
    else:
        size = next(s for lim, s in ((0.01, "less than 0.01"), (0.1, "less than 0.1"), (1.0, "less than 1"))
                    if abs(err) < lim) if abs(err) < 1.0 else "more than 1"
        why = f"your speed is too {'high' if err > 0 else 'low'}, by {size} m/s"
    raise AssertionError(f"{why}. {eq}")
