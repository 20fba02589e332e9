"""Checks for chapter 02's exercises. Each check raises ``AssertionError`` with a hint on a wrong
answer and returns a one-line message on a right one (``NOT_ATTEMPTED`` while the answer is None)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from navlab.envs.aero import UltrasonicFilter
from navlab.envs.aero.forest_flight import angles_corrected
from navlab.experiments import ch02

NOT_ATTEMPTED = "not attempted yet: fill in the cell above and run this check again"


# ---------------------------------------------------------------- exercise 1: the DQN loss
@dataclass
class LossBatch:
    """A fixed replay batch as numpy arrays, and the model it came from.

    ``q`` (B, 25): Q(s, ·) of the online network; ``q_next_target`` (B, 25): Q_target(s', ·);
    ``actions`` (B,) ints; ``rewards`` (B,); ``dones`` (B,) 0/1; ``gamma``.
    """

    q: np.ndarray
    q_next_target: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    gamma: float
    model: Any
    batch: Any


def loss_exercise_batch(seed: int = 0, timesteps: int = 400, batch_size: int = 32) -> LossBatch:
    """Train a tiny DQN for ``timesteps`` steps (seconds) and take a fixed batch of ``batch_size``
    transitions from its replay buffer that holds at least two collisions (done = 1)."""
    import torch

    from navlab.seeding import seed_everything

    seed_everything(seed)
    env = ch02.make_env("smoke")
    env.reset(seed=seed)
    model = ch02.build_model(env, "smoke", seed)
    model.learn(timesteps)
    buf = model.replay_buffer
    n = buf.size()
    dones = np.flatnonzero(buf.dones[:n, 0] > 0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=batch_size)
    idx[: min(2, len(dones))] = dones[:2]
    batch = buf._get_samples(idx, env=None)
    with torch.no_grad():
        q = model.q_net(batch.observations).numpy()
        qn = model.q_net_target(batch.next_observations).numpy()
    return LossBatch(q, qn, batch.actions.numpy().ravel().astype(int), batch.rewards.numpy().ravel(),
                     batch.dones.numpy().ravel(), float(model.gamma), model, batch)


def check_dqn_loss(student_loss: Callable[..., float | None], data: LossBatch) -> str:
    """``student_loss(q, q_next_target, actions, rewards, dones, gamma) -> float`` must equal the
    loss Stable-Baselines3's ``DQN.train`` computes on the same batch (to 1e-5)."""
    got = student_loss(data.q, data.q_next_target, data.actions, data.rewards, data.dones, data.gamma)
    if got is None:
        return NOT_ATTEMPTED
    want = ch02.sb3_loss_on_batch(data.model, data.batch)
    hint = ("the target is r + γ·(1 − done)·max_a' Q_target(s', a'); SB3 compares it with Q(s, a) of the "
            "action taken through the Huber (smooth L1, δ = 1) loss, averaged over the batch")
    assert np.isfinite(got), f"your loss is {got}; {hint}"
    assert abs(float(got) - want) < 1e-5, f"SB3's loss on this batch is {want:.6f}, yours {float(got):.6f}: {hint}"
    return f"matches SB3's DQN loss on the same batch: {want:.6f}"


# ---------------------------------------------------------------- exercise 2: the filter step
def check_filter_step(student_step: Callable[..., float | None], n_cases: int = 200, seed: int = 0) -> str:
    """``student_step(pings, previous, tolerance) -> output`` (previous = None for the first
    reading) must give the outputs of :class:`UltrasonicFilter` (reference ``"output"``) on random
    ping sequences with outliers."""
    rng = np.random.default_rng(seed)
    f = UltrasonicFilter(0.3, reference="output")
    previous = None
    for k in range(n_cases):
        if k % 40 == 0:
            f.reset()
            previous = None
        d = 100 + 5 * np.sin(k / 7)
        pings = d + rng.normal(0, 0.3, 5)
        if rng.random() < 0.3:
            pings[rng.integers(5)] = rng.uniform(2, 400)
        got = student_step(pings.copy(), previous, 0.3)
        if got is None:
            return NOT_ATTEMPTED
        want = f.update(pings)
        assert np.isclose(got, want, atol=1e-9), (
            f"reading {k}: pings {np.round(pings, 2).tolist()}, previous output {previous}: expected {want:.4f}, "
            f"got {got}. Steps 3–5: sort, take the median, and clamp it to previous ± tolerance")
        previous = want
    return f"correct on {n_cases} readings (outliers and first readings included)"


# ---------------------------------------------------------------- exercise 3: Eq. 11 corrected
def check_theta(student_theta: Callable[[int, float, int], float | None], fov_h_deg: float = 90.0, n: int = 5) -> str:
    """``student_theta(i, fov_h_deg, n)``: the corrected Eq. 11 for column i = 0..n−1."""
    want = angles_corrected(fov_h_deg, 60.0, n)[0]
    got = [student_theta(i, fov_h_deg, n) for i in range(n)]
    if any(g is None for g in got):
        return NOT_ATTEMPTED
    assert np.allclose(got, want), (f"expected {want.tolist()} degrees, got {got}: the angles must be symmetric "
                                    "about 0 and span the field of view in N equal cells")
    return f"right: θ = {want.tolist()} degrees"
