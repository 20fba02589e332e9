"""What assignment A5 (visual servoing, chapter 05) calls.

Part 1, classic IBVS on the λ frontier: the step response of a student's control law on chapter 05's
simulator (:data:`A5_STEP_STARTS`, :func:`step_response`), the gain grid (:data:`A5_GAINS`) and the
rule that picks a gain on it (:data:`A5_MAX_PO`, :data:`A5_BAND`).

Part 2, DDPG in the student's own loop: the small servo world it trains on (:data:`A5_ENV`,
:func:`a5_env`), the settings of the graded run (:class:`DDPGSettings`, :data:`A5_SETTINGS`), the
networks every answer uses (:func:`make_servo_actor`, :func:`make_servo_critic`), the kit's evaluation of a
trained actor on fixed starts (:func:`evaluate_servo_actor`, :func:`servo_random_score`) and the grade of
a training loop (:data:`A5_TARGET`, :func:`grade_ddpg_training`).

The world is :class:`navlab.envs.servo.ServoEnv` (Sampedro et al. §4.4.2: the bucket's ROI error and
its filtered derivative in, a world velocity in [−0.5, 0.5] m/s out, Eq. 7's shaping-difference
reward, −100 when the bucket leaves the image) with two sizes changed so that a DDPG written in
plain PyTorch learns in 1 200 steps on a CPU: episodes of 60 steps (3 s) instead of 400, and starts
in a 1 m × 1 m square around the bucket instead of 2 m × 2 m. Eq. 7's reward telescopes, so an
episode's return is Eq. 6's shaping at the end minus at the start: 100 × (how much the normalised
error shrank), less the derivative and action terms.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, Sequence

import numpy as np

from navlab.course.grading import TrainingTarget
from navlab.envs.servo import ServoEnv, ServoParams, project_corners, roi_error, zoh_step

__all__ = ["A5_BAND", "A5_ENV", "A5_EVAL_STARTS", "A5_GAINS", "A5_MAX_PO", "A5_SETTINGS", "A5_STEP_SECONDS",
           "A5_STEP_STARTS", "A5_TARGET", "DDPGSettings", "a5_env", "evaluate_servo_actor", "grade_ddpg_training",
           "make_servo_actor", "make_servo_critic", "servo_random_score", "step_response"]

# ------------------------------------------------------------------------------ part 1: the λ frontier
#: vehicle starts of the step responses (m, world x and y; the bucket stays at the origin)
A5_STEP_STARTS: tuple[tuple[float, float], ...] = ((0.6, 0.4), (-0.5, 0.3), (0.3, -0.5))
#: length of one step response, s (100 commands at 20 Hz)
A5_STEP_SECONDS = 5.0
#: the λ_IBVS grid of the sweep (1/s)
A5_GAINS: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
#: the settling band: settled once |e| stays within this share of the initial error
A5_BAND = 0.05
#: the tuning rule: the fastest-settling gain of the grid whose mean overshoot is at most this (%)
A5_MAX_PO = 2.0


def step_response(policy: Callable[[np.ndarray], np.ndarray], starts: Sequence[Sequence[float]] = A5_STEP_STARTS,
                  seconds: float = A5_STEP_SECONDS, params: ServoParams | None = None) -> np.ndarray:
    """Closed-loop runs of ``policy`` towards a static bucket: the pixel error of each step.

    ``policy(corners_px)`` takes the four projected corners p0..p3 of one vehicle, shape (4, 2) in
    pixels, and returns its world velocity command (2,) in m/s; it is saturated to ±``v_max`` and goes
    through chapter 05's velocity lag, as every controller of the chapter does. No pixel noise.

    Returns:
        (T + 1, B, 2): the ROI-centre error in pixels (x, y) of each of the B starts, from t = 0 (the
        start, before any command) to ``T = seconds / dt`` commands later.
    """
    p = params or ServoParams()
    pos = np.atleast_2d(np.asarray(starts, float)).copy()
    vel = np.zeros_like(pos)
    target = np.zeros_like(pos)
    size = np.array([p.camera.width, p.camera.height], float)
    n = int(round(seconds / p.dt))

    def error(at: np.ndarray) -> np.ndarray:
        return roi_error(project_corners(at, target, p, noise=0.0), p.camera) * size

    errors = [error(pos)]
    for _ in range(n):
        corners = project_corners(pos, target, p, noise=0.0)
        cmd = np.stack([np.asarray(policy(c), float).reshape(2) for c in corners])
        pos, vel = zoh_step(pos, vel, np.clip(cmd, -p.v_max, p.v_max), p.dt, p.tau)
        errors.append(error(pos))
    return np.asarray(errors)


def _reference_step_metrics(e: np.ndarray, dt: float, band: float = A5_BAND) -> tuple[float, float]:
    """(overshoot %, settling time s) of one axis' error (T + 1,) from t = 0 (the hidden tests' reference)."""
    e = np.asarray(e, float)
    e0 = e[0]
    po = max(0.0, float(np.max(-np.sign(e0) * e))) / abs(e0) * 100.0
    outside = np.flatnonzero(np.abs(e) > band * abs(e0))
    if outside[-1] == len(e) - 1:
        return po, float("inf")  # not settled within the run
    return po, float((outside[-1] + 1) * dt)


@lru_cache(maxsize=1)
def _reference_frontier() -> tuple[tuple[float, float, float], ...]:
    """``(gain, mean overshoot %, mean settling s)`` per gain of :data:`A5_GAINS` with the kit's IBVS
    (:class:`navlab.agents.ibvs.VehicleIBVS`), averaged over the starts and both axes."""
    from navlab.agents.ibvs import VehicleIBVS

    p = ServoParams()
    rows = []
    for gain in A5_GAINS:
        ctrl = VehicleIBVS(p, gain=gain, mode="mean")
        err = step_response(ctrl, params=p)
        m = np.array([_reference_step_metrics(err[:, b, ax], p.dt) for b in range(err.shape[1]) for ax in (0, 1)])
        rows.append((float(gain), float(m[:, 0].mean()), float(m[:, 1].mean())))
    return tuple(rows)


def _acceptable_gains(max_po: float = A5_MAX_PO) -> list[float]:
    """The gains the tuning rule picks on the reference frontier (the fastest settling among those
    overshooting at most ``max_po``; ties within 1 % all count)."""
    ok = [(g, ts) for g, po, ts in _reference_frontier() if po <= max_po]
    best = min(ts for _, ts in ok)
    return [g for g, ts in ok if ts <= best * 1.01]


# ------------------------------------------------------------------------------ part 2: DDPG
#: the small servo world of A5's DDPG: 60-step episodes (3 s), starts within ±0.5 m of the bucket
A5_ENV = ServoParams(max_steps=60, start_half_width=0.5)
#: fixed evaluation starts (m), drawn once from ``default_rng(50_500)`` in the start square
A5_EVAL_STARTS: tuple[tuple[float, float], ...] = tuple(
    (float(x), float(y)) for x, y in np.round(np.random.default_rng(50_500).uniform(-0.5, 0.5, (6, 2)), 3))


def a5_env() -> ServoEnv:
    """A fresh servo env of :data:`A5_ENV` (a new random start at each ``reset``)."""
    return ServoEnv(A5_ENV)


@dataclass(frozen=True)
class DDPGSettings:
    """The hyperparameters of A5's DDPG (CleanRL's ``ddpg_continuous_action.py`` names where they exist).

    Attributes:
        total_steps: env steps of one training run (also the replay capacity: nothing is overwritten).
        learning_starts: steps of uniformly random actions before the first update.
        train_freq: one critic and one actor step every ``train_freq`` env steps.
        batch_size: transitions per update.
        gamma: discount γ.
        tau: soft-update rate of both target networks, ``θ̄ ← τθ + (1 − τ)θ̄`` after each update.
        actor_lr, critic_lr: Adam step sizes.
        exploration_noise: std of the Gaussian noise added to the actor's action, as a share of
            ``v_max`` (0.15 × 0.5 m/s); the noisy action is clipped to the action box.
        hidden: units of the actor's hidden layer (the critic has twice as many).
    """

    total_steps: int = 1_200
    learning_starts: int = 240
    train_freq: int = 2
    batch_size: int = 48
    gamma: float = 0.9
    tau: float = 0.02
    actor_lr: float = 3e-3
    critic_lr: float = 3e-3
    exploration_noise: float = 0.15
    hidden: int = 32


#: the settings the hidden test trains a student's loop with (3 seeds of 1 200 steps)
A5_SETTINGS = DDPGSettings()

#: the grade: the deterministic actor's mean return from the 6 evaluation starts, per seed; mean − std
#: above 2. Standing still scores 0, the random policy −2.47; the worked solution 5.33 ± 1.16 over seeds
#: 0-2 (a perfect centring from these starts is worth about 10-15). Measured on the kit's 2-core
#: container, December 2026.
A5_TARGET = TrainingTarget(threshold=2.0, seeds=(0, 1, 2), what="mean return from A5's 6 evaluation starts")


def make_servo_actor(env: Any | None = None, hidden: int = A5_SETTINGS.hidden):
    """The deterministic actor μ(s): observation (B, 4) float32 → world velocity (B, 2) in
    [−v_max, v_max] m/s (one tanh hidden layer, a tanh output scaled by ``v_max``)."""
    import torch
    from torch import nn

    env = env if env is not None else a5_env()
    v_max = float(env.action_space.high[0])

    class Actor(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = nn.Sequential(nn.Linear(int(env.observation_space.shape[0]), hidden), nn.Tanh(),
                                     nn.Linear(hidden, int(env.action_space.shape[0])), nn.Tanh())

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            return v_max * self.net(obs)

    return Actor()


def make_servo_critic(env: Any | None = None, hidden: int = A5_SETTINGS.hidden):
    """The critic Q(s, a): ``critic(obs (B, 4), action (B, 2))`` → (B, 1) (one ReLU hidden layer of
    ``2 · hidden`` units on the concatenated input)."""
    import torch
    from torch import nn

    env = env if env is not None else a5_env()
    n_in = int(env.observation_space.shape[0]) + int(env.action_space.shape[0])

    class Critic(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = nn.Sequential(nn.Linear(n_in, 2 * hidden), nn.ReLU(), nn.Linear(2 * hidden, 1))

        def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
            return self.net(torch.cat([obs, action], dim=-1))

    return Critic()


def _fly(policy: Callable[[np.ndarray], np.ndarray], starts: Sequence[Sequence[float]]) -> np.ndarray:
    env = a5_env()
    v_max = float(env.action_space.high[0])
    returns = []
    for start in starts:
        obs, _ = env.reset(options={"start": np.asarray(start, float)})
        total, done = 0.0, False
        while not done:
            a = np.clip(np.asarray(policy(obs), np.float32).reshape(2), -v_max, v_max)
            obs, r, terminated, truncated, _ = env.step(a)
            total += r
            done = terminated or truncated
        returns.append(total)
    return np.asarray(returns)


def evaluate_servo_actor(actor: Any, starts: Sequence[Sequence[float]] = A5_EVAL_STARTS) -> np.ndarray:
    """Episodes of the deterministic actor (no noise) from the fixed ``starts``: one return per start."""
    import torch

    torch.set_num_threads(1)

    def policy(obs):
        with torch.no_grad():
            return actor(torch.as_tensor(np.asarray(obs, np.float32)).unsqueeze(0))[0].numpy()

    return _fly(policy, starts)


def servo_random_score(seed: int = 0, starts: Sequence[Sequence[float]] = A5_EVAL_STARTS) -> float:
    """The uniform random policy's mean return from the same starts (the floor A5's target sits above)."""
    rng = np.random.default_rng(seed)
    v_max = A5_ENV.v_max
    return float(_fly(lambda obs: rng.uniform(-v_max, v_max, 2), starts).mean())


def grade_ddpg_training(train_ddpg: Callable[[DDPGSettings, int], Any], settings: DDPGSettings = A5_SETTINGS,
                        target: TrainingTarget = A5_TARGET):
    """Train ``train_ddpg(settings, seed)`` once per seed of ``target`` and decide the target.

    ``train_ddpg`` returns the trained actor, or a tuple whose first item is it. Each actor's score is
    :func:`evaluate_servo_actor`'s mean return. Returns ``(scores, decision)``.
    """
    return target.grade(train_ddpg, settings, evaluate_servo_actor)
