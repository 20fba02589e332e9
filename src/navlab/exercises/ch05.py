"""Checks for chapter 05's exercises.

1. :func:`check_interaction_row` — derive the two rows of the interaction matrix of one point and
   check them against a finite difference of the projection (the student's function is compared
   with the finite difference, not with the kit's formula).
2. :func:`check_critic_target` — compute DDPG's critic target ``y = r + γ (1 - d) Q'(s', μ'(s'))``
   for a fixed batch, checked against the value computed with SB3's own target networks.

A wrong answer is told what is wrong (which entries or transitions, the sign or size of the error, a hint at
the equation), never the expected values: ``tests/test_ch05_exercises.py`` checks that they are not in the
message.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from navlab.agents.sb3.ddpg import critic_target

__all__ = ["NOT_ATTEMPTED", "projection_fd_rows", "check_interaction_row", "fixed_batch", "check_critic_target"]

NOT_ATTEMPTED = "not attempted yet: fill in the cell above and run this check again"
_TWIST = ("v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z")


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def projection_fd_rows(point_cam: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """(2, 6) central finite difference of ``(X/Z, Y/Z)`` of a static point under each unit camera twist."""
    P = np.asarray(point_cam, float)
    cols = []
    for k in range(6):
        tw = np.zeros(6)
        tw[k] = 1.0

        def proj(t: float) -> np.ndarray:
            q = P - t * (tw[:3] + _skew(tw[3:]) @ P)
            return q[:2] / q[2]

        cols.append((proj(h) - proj(-h)) / (2 * h))
    return np.stack(cols, axis=1)


def check_interaction_row(student_fn: Callable[[float, float, float], np.ndarray | None], n_cases: int = 20,
                          seed: int = 0) -> str:
    """``student_fn(x, y, Z) -> (2, 6)`` rows ``[L_x; L_y]`` for a point at normalised ``(x, y)``, depth Z."""
    rng = np.random.default_rng(seed)
    for i in range(n_cases):
        P = np.array([rng.uniform(-1, 1), rng.uniform(-0.8, 0.8), rng.uniform(0.5, 3.0)])
        x, y, z = P[0] / P[2], P[1] / P[2], P[2]
        got = student_fn(x, y, z)
        if got is None:
            return NOT_ATTEMPTED
        got = np.asarray(got, float)
        assert got.shape == (2, 6), f"expected a (2, 6) array (rows L_x, L_y), got shape {got.shape}"
        want = projection_fd_rows(P)
        bad = np.abs(got - want) > 1e-5 * (1 + np.abs(want))
        if bad.any():
            notes = []
            for r, col in zip(*np.nonzero(bad)):
                g, w = got[r, col], want[r, col]
                kind = ("wrong sign" if abs(w) > 1e-9 and abs(g + w) <= 1e-5 * (1 + abs(w))
                        else f"too {'high' if g > w else 'low'}")
                notes.append(f"{('L_x', 'L_y')[r]}[{_TWIST[col]}] {kind}")
            raise AssertionError(
                f"case {i}: x={x:.3f}, y={y:.3f}, Z={z:.3f}: {', '.join(notes)} (against the finite difference of "
                "the projection). Hint: differentiate x = X/Z with Ṗ = −v − ω × P and use X = xZ, Y = yZ; only the "
                "translational columns carry 1/Z")
    return f"matches the finite difference of the projection on {n_cases} random points"


def fixed_batch(model, n: int = 8, seed: int = 0) -> dict[str, np.ndarray]:
    """A fixed batch ``{"rewards" (n,), "next_obs" (n, obs_dim), "dones" (n,)}`` inside the model's spaces."""
    rng = np.random.default_rng(seed)
    low, high = model.observation_space.low, model.observation_space.high
    return {"rewards": rng.normal(0, 1, n), "next_obs": rng.uniform(low, high, size=(n, len(low))).astype(np.float32),
            "dones": (rng.random(n) < 0.25).astype(float)}


def check_critic_target(student_fn: Callable[..., np.ndarray | None], model, seed: int = 0) -> str:
    """``student_fn(model, rewards, next_obs, dones) -> (n,)`` against the target from SB3's target networks."""
    batch = fixed_batch(model, seed=seed)
    got = student_fn(model, batch["rewards"], batch["next_obs"], batch["dones"])
    if got is None:
        return NOT_ATTEMPTED
    got = np.asarray(got, float).reshape(-1)
    want = critic_target(model, batch["rewards"], batch["next_obs"], batch["dones"])
    assert got.shape == want.shape, f"expected {want.shape[0]} targets, got shape {got.shape}"
    bad = ~np.isclose(got, want, atol=1e-5)
    if not bad.any():
        return f"matches SB3's target networks on a batch of {len(want)} transitions (terminal ones included)"
    done = np.asarray(batch["dones"]) > 0
    parts = []
    if (bad & done).any():
        parts.append(f"the terminal transitions {np.flatnonzero(bad & done).tolist()} are off: where done = 1 "
                     "nothing is bootstrapped")
    if (bad & ~done).any():
        err = (got - want)[bad & ~done]
        sign = "too high" if np.all(err > 0) else "too low" if np.all(err < 0) else "off in both directions"
        size = float(np.max(np.abs(err)))
        parts.append(f"the non-terminal transitions {np.flatnonzero(bad & ~done).tolist()} are {sign} (largest error "
                     f"of order {10 ** math.floor(math.log10(size)):g}): the bootstrap term γ·Q′(s′, μ′(s′)) uses the "
                     "*target* actor and critic, with the actor's tanh output as the action")
    raise AssertionError("targets differ from SB3's target networks: " + "; ".join(parts))
