"""Checks for chapter 02's exercises. Each check raises ``AssertionError`` with a hint on a wrong
answer and returns a one-line message on a right one (``NOT_ATTEMPTED`` while the answer is None).

A wrong answer is told what is wrong (which element, the direction and size of the error, the mistake it
looks like, a hint at the equation), never the expected answer: ``tests/test_ch02_exercises.py`` checks that
the expected value is not in the message."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from navlab.agents.sb3.internals import replay_samples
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
    cfg = ch02.CONFIG.smoke  # a tiny DQN whatever the notebook's budget: the exercise needs a batch, not an agent
    env = ch02.make_env(cfg)
    env.reset(seed=seed)
    model = ch02.build_model(env, cfg, seed)
    model.learn(timesteps)
    buf = model.replay_buffer
    n = buf.size()
    dones = np.flatnonzero(buf.dones[:n, 0] > 0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=batch_size)
    idx[: min(2, len(dones))] = dones[:2]
    batch = replay_samples(buf, idx)  # given rows, raw (SB3 has no public call for them)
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
    got = float(got)
    if abs(got - want) < 1e-5:
        return f"matches SB3's DQN loss on the same batch: {want:.6f}"
    named = [why for why, value in _loss_mistakes(data).items() if abs(got - value) < 1e-5]
    raise AssertionError(f"your loss ({got:.6f}) is too {'high' if got > want else 'low'}, by {_relative(got, want)} "
                         f"of SB3's: " + (f"it looks like {named[0]}; " if named else "") + hint)


def _huber(e: np.ndarray) -> np.ndarray:
    return np.where(np.abs(e) < 1.0, 0.5 * e**2, np.abs(e) - 0.5)


def _loss_mistakes(data: LossBatch) -> dict[str, float]:
    """The losses of the common mistakes on ``data``, so that a wrong answer can be told which one it made."""
    idx = np.arange(len(data.actions))
    q_sa = data.q[idx, data.actions]
    r, g, nd = data.rewards, data.gamma, 1.0 - data.dones
    y = r + g * nd * data.q_next_target.max(axis=1)
    return {
        "the squared error of the paper's Eq. 3 instead of SB3's Huber loss": float(np.mean((q_sa - y) ** 2)),
        "½ × squared error instead of SB3's Huber loss": float(np.mean(0.5 * (q_sa - y) ** 2)),
        "a target that bootstraps after a collision (forgot 1 − done)":
            float(np.mean(_huber(q_sa - (r + g * data.q_next_target.max(axis=1))))),
        "max_a Q(s, a) instead of Q(s, a) of the action taken": float(np.mean(_huber(data.q.max(axis=1) - y))),
        "the online net's Q(s, ·) in the target instead of the target net's Q(s', ·)":
            float(np.mean(_huber(q_sa - (r + g * nd * data.q.max(axis=1))))),
    }


def _relative(got: float, want: float) -> str:
    """The size of an error as a coarse band of the right value (never the value itself)."""
    rel = abs(got - want) / max(abs(want), 1e-12)
    for limit, text in ((0.01, "less than 1 %"), (0.1, "1-10 %"), (0.5, "10-50 %"), (1.0, "50-100 %")):
        if rel < limit:
            return text
    return "more than 100 %"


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
        if not np.isclose(got, want, atol=1e-9):
            median = float(np.median(pings))
            if previous is None:
                why = "this is a first reading (previous is None): step 4 outputs the median itself"
            elif np.isclose(got, median) and abs(median - previous) > 0.3:
                why = "you output the median, but it is more than the tolerance away from the previous output (step 5)"
            elif abs(got - previous) > 0.3 + 1e-9:
                why = "your output moved more than the tolerance away from the previous output (step 5)"
            else:
                why = "steps 3–5: sort, take the median, and clamp it to previous ± tolerance"
            raise AssertionError(f"reading {k}: pings {np.round(pings, 2).tolist()}, previous output {previous}: "
                                 f"your output {got} is too {'high' if got > want else 'low'}; {why}")
        previous = want
    return f"correct on {n_cases} readings (outliers and first readings included)"


# ---------------------------------------------------------------- exercise 3: Eq. 11 corrected
def check_theta(student_theta: Callable[[int, float, int], float | None], fov_h_deg: float = 90.0, n: int = 5) -> str:
    """``student_theta(i, fov_h_deg, n)``: the corrected Eq. 11 for column i = 0..n−1."""
    want = angles_corrected(fov_h_deg, 60.0, n)[0]
    got = [student_theta(i, fov_h_deg, n) for i in range(n)]
    if any(g is None for g in got):
        return NOT_ATTEMPTED
    if np.allclose(got, want):
        return f"right: θ = {want.tolist()} degrees"
    g = np.asarray(got, dtype=float)
    off = [f"θ_{i} is too {'high' if gi > wi else 'low'}" for i, (gi, wi) in enumerate(zip(g, want))
           if not math.isclose(gi, wi, rel_tol=1e-9, abs_tol=1e-9)]
    if np.all(g <= 0):
        why = "every angle is ≤ 0, like the printed Eq. 11: every action would turn the same way"
    elif not np.isclose(g.sum(), 0.0):
        why = "the angles are not symmetric about 0: the middle column must be straight ahead"
    elif np.max(np.abs(g)) < math.radians(fov_h_deg) / 2 + 1e-9 and np.max(np.abs(g)) < 2:
        why = "these look like radians: the check wants degrees"
    else:
        why = "the spacing is off: N equal cells span the field of view, one angle per cell centre"
    raise AssertionError(f"for FOV_h = {fov_h_deg:g}°, N = {n}: {', '.join(off)}. {why}")
