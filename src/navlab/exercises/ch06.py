"""Checks for chapter 06's exercises (notebook ``06_safersac``).

Each check returns a message and raises ``AssertionError`` on a wrong answer; ``None`` is reported as not
answered. ``tests/test_ch06_exercises.py`` shows each check rejecting plausible wrong answers.

* Exercise 1 — SAC's critic target for a fixed batch, checked against the same computation with SB3's own
  networks: :func:`sac_target_batch`, :func:`check_sac_target`;
* Exercise 2 — the AASP closed form (Eqs. 6-9): :func:`check_aasp_closed_form` tests a student function
  ``f(d_min, rho_left, rho_right, theta_obs, dt) -> (v_max, omega_min, omega_max)`` on cases that include the
  tie and the density tie;
* Exercise 3 — ray mapping (Eq. 10): :func:`check_ray_map`.
"""

from __future__ import annotations

import math
from typing import Any, Callable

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
AASP_CASES = [  # (d_min, rho_left, rho_right, theta_obs, dt)
    (12.0, 1.0, 2.0, 8.0, 0.5), (8.0, 1.0, 2.0, 8.0, 0.5), (4.0, 1.0, 2.0, 8.0, 0.5), (4.0, 2.0, 1.0, 8.0, 0.5),
    (4.0, 1.0, 1.0, 8.0, 0.5), (6.5, 0.0, 3.0, 7.0, 0.25), (9.0, 3.0, 0.0, 10.0, 1.0),
]


def check_aasp_closed_form(f: Callable[..., Any] | None) -> str:
    """Exercise 2: ``f(d_min, rho_left, rho_right, theta_obs, dt)`` must return Eq. 9's optimum (base values for
    the bounds J does not decide) on every case of :data:`AASP_CASES` (all feasible)."""
    if f is None:
        return "not answered yet: define a function and pass it"
    for d, rl, rr, th, dt in AASP_CASES:
        want = adaptive_bounds(d, rl, rr, theta_obs=th, dt=dt)
        try:
            got = tuple(float(x) for x in f(d, rl, rr, th, dt))
        except Exception as err:  # noqa: BLE001 - report any failure of the student's function
            raise AssertionError(f"your function failed on d_min={d}, ρ_left={rl}, ρ_right={rr}: {err!r}") from err
        assert len(got) == 3 and np.allclose(got, want, atol=1e-6), (
            f"d_min={d}, ρ_left={rl}, ρ_right={rr}, θ_obs={th}: expected (v_max, ω_min, ω_max) = "
            f"({want[0]:.3f}, {want[1]:.3f}, {want[2]:.3f}), got {tuple(round(g, 3) for g in got)}")
    return f"correct on all {len(AASP_CASES)} cases (including d_min = θ_obs and ρ_left = ρ_right)"


# --------------------------------------------------------------------------- exercise 3
def check_ray_map(answer: Any, a: float = 4.0, v_max: float = 2.5) -> str:
    """Exercise 3: the mapped speed of ``a`` m/s from [0.5, 5] into [0.5, v_max] (Eq. 10)."""
    if answer is None:
        return "not answered yet"
    want = ray_map(a, 0.5, 5.0, 0.5, v_max)
    assert abs(float(answer) - want) < 1e-3, (f"expected {want:.4f} m/s: c = 2.75, λ = 2.25, c^m = {(0.5 + v_max) / 2}, "
                                              f"λ^m = {(v_max - 0.5) / 2}")
    return f"correct: {a} m/s maps to {want:.4f} m/s"
