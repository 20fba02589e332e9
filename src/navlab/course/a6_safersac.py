"""What assignment A6 (SAC with the AASP, chapter 06) calls.

The world (:data:`A6_ENV`, :func:`a6_env`, :class:`A6NavEnv`) is chapter 06's own SaferSAC navigation
task, :class:`navlab.envs.aero.ch06.SaferSACNavEnv`, made small enough for a plain-PyTorch SAC to learn
in seconds on one CPU core: level ``elementary`` at ``scale = 0.25`` (a 66 m square, the goal 30 m away
on the boundary of ±30 m, 4 cylinders of 1-3 m radius), 40 decisions of Δt = 0.5 s, a LiDAR of 16 rays in
8 sectors, a 4 × 2 depth camera nobody reads and no depth noise. Everything else is the chapter's: the
multirotor, Eq. 2's reward (progress ×300, −20 crash, −10 leaving the square, +10 at the goal), the base
box ``v_xy ∈ [0.5, 5] m/s``, ``ω ∈ [−π/6, π/6] rad/s`` (the paper's sign: positive turns right) and the
AASP envelope ``ω ∈ [−π/3, π/3]``. Two choices of ours, for speed: the observation is the ``self`` vector
(6) followed by the 8 LiDAR sectors (``[0, 1]`` of the 20 m range, left to right), flattened to 14
numbers; and the climb rate ``v_z`` is fixed at 0 (the goal is at the start's altitude, so the chapter's
third action only costs Eq. 2's ``R_vel``): the command is 2-D, ``(v_xy, ω)`` in m/s and rad/s.

The AASP (Eqs. 6-9) and the ray map (Eq. 10) sit between the policy and the env: the policy's normalised
action ``u ∈ [−1, 1]²`` stands for the base box, and the command sent is ``f_s(u)``, ``u`` mapped into the box
adapted to the LiDAR's ``d_min`` and the two zone densities (:func:`a6_lidar_zones`). The kit's own map
(:func:`a6_reference_command`, from :mod:`navlab.agents.safersac.aasp`) flies every graded evaluation.

The grade (:data:`A6_TARGET`, :func:`grade_sac_training`): the deterministic policy ``tanh(μ(s))``, mapped by
the AASP, flies the 8 episodes of :data:`A6_EVAL_SEEDS` (``reset(seed=k)`` fixes the start yaw and the goal);
the mean return per training seed, mean − std over seeds 0, 1, 2 above the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.agents.safersac.aasp import adaptive_bounds_batch, map_action, zone_statistics
from navlab.course.grading import TrainingTarget
from navlab.envs.aero.ch06 import Ch06Params, SaferSACNavEnv, lidar_paper_angles

__all__ = ["A6_DT", "A6_ENV", "A6_EPS", "A6_EVAL_SEEDS", "A6_OMEGA_BASE", "A6_SETTINGS", "A6_TARGET",
           "A6_THETA_OBS", "A6_V_BASE", "A6NavEnv", "SACSettings", "a6_env", "a6_lidar_zones",
           "a6_random_score", "a6_reference_command", "evaluate_sac_actor", "grade_sac_training",
           "make_sac_actor", "make_sac_critic"]

#: the small chapter-06 world of A6 (see the module docstring); ``action_box="envelope"`` so that a
#: command adapted by the AASP (|ω| up to 2 ω_base) is inside the env's action space
A6_ENV = Ch06Params(level="elementary", scale=0.25, max_steps=40, action_box="envelope", lidar_rays=16,
                    lidar_sectors=8, camera_size=(4, 2), depth_noise=False)
#: θ_obs (m), the AASP's obstacle threshold (the paper's 8 m); also the density threshold of the zones
A6_THETA_OBS = 8.0
#: Δt (s), the decision period of the displacement constraint (the env's ``dt``)
A6_DT = float(A6_ENV.dt)
#: the base box: ``v_xy ∈ A6_V_BASE`` m/s, ``ω ∈ [−A6_OMEGA_BASE, A6_OMEGA_BASE]`` rad/s (the paper's)
A6_V_BASE: tuple[float, float] = tuple(float(v) for v in A6_ENV.v_base)  # type: ignore[assignment]
A6_OMEGA_BASE = float(A6_ENV.omega_base)
#: ε (m), the paper's safety margin of the displacement constraint
A6_EPS = 1.0
#: the evaluation episodes: ``reset(seed=k)`` for each k (start yaw and goal fixed by k)
A6_EVAL_SEEDS: tuple[int, ...] = tuple(range(60_000, 60_008))

_N_SELF = 6


class A6NavEnv(gym.Env):
    """Chapter 06's navigation task with a flat observation and a 2-D physical command.

    Observation ``(14,)`` float32: ``self`` (6: ``d_goal/D_total``, sin ψ, cos ψ, altitude error, v_xy/v_max,
    v_z/v_z,max; ψ the heading error, positive = goal to the right) then the LiDAR sectors (8, in ``[0, 1]``
    of the range, left to right in the paper's angles :attr:`lidar_angles`). Action ``(2,)`` float32: the
    physical command ``(v_xy, ω)`` in the AASP envelope ``[0.5, 5] m/s × [−π/3, π/3] rad/s`` (paper's sign);
    ``v_z = 0``. Reward, ends and ``info``: those of :class:`~navlab.envs.aero.ch06.SaferSACNavEnv`.
    """

    metadata = {"render_modes": []}

    def __init__(self, params: Ch06Params = A6_ENV) -> None:
        if params.action_box != "envelope":
            raise ValueError("A6NavEnv needs action_box='envelope' (AASP commands reach ±2 ω_base)")
        self.inner = SaferSACNavEnv(params)
        self.params = params
        n = _N_SELF + params.lidar_sectors
        inner_self = self.inner.observation_space["self"]
        low = np.concatenate([inner_self.low, np.zeros(params.lidar_sectors, np.float32)])
        high = np.concatenate([inner_self.high, np.ones(params.lidar_sectors, np.float32)])
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), (n,), np.float32)
        w = 2.0 * params.omega_base
        self.action_space = spaces.Box(np.array([params.v_base[0], -w], np.float32),
                                       np.array([params.v_base[1], w], np.float32), (2,), np.float32)
        self.lidar_angles = lidar_paper_angles(params.lidar_sectors)
        self.lidar_range = float(params.lidar_range)

    @staticmethod
    def _flat(obs: dict) -> np.ndarray:
        return np.concatenate([obs["self"], obs["lidar"]]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, info = self.inner.reset(seed=seed, options=options)
        return self._flat(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"the command is (v_xy, omega), two finite numbers; got {np.asarray(action).tolist()}")
        lo, hi = self.action_space.low.astype(float), self.action_space.high.astype(float)
        if np.any(a < lo - 1e-4) or np.any(a > hi + 1e-4):
            raise ValueError(f"the command {a.tolist()} is outside the AASP envelope {lo.tolist()} .. {hi.tolist()}")
        a = np.clip(a, lo, hi)
        u = np.clip(self.inner.action_for([a[0], 0.0, a[1]]), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.inner.step(u)
        return self._flat(obs), reward, terminated, truncated, info


def a6_env() -> A6NavEnv:
    """A fresh env of :data:`A6_ENV` (a new random start yaw and goal at each ``reset``)."""
    return A6NavEnv(A6_ENV)


def a6_lidar_zones(obs: Any) -> tuple[Any, Any, Any]:
    """``(d_min, ρ_left, ρ_right)`` of A6 observations, the inputs of Eqs. 6-8.

    ``obs``: one observation ``(14,)`` or a batch ``(B, 14)``; its LiDAR part (the last 8 numbers) is turned
    back into metres. ``d_min`` (m) is the nearest sector over both zones; ``ρ`` = (number of sectors nearer
    than θ_obs) / (their mean distance), points/m, for the left (−90°..0°) and right (0°..90°) zones.
    Returns floats for one observation, arrays ``(B,)`` for a batch.
    """
    o = np.asarray(obs, dtype=float)
    d = np.clip(o[..., _N_SELF:], 0.0, 1.0) * A6_ENV.lidar_range
    return zone_statistics(d, lidar_paper_angles(A6_ENV.lidar_sectors), threshold=A6_THETA_OBS)


def a6_reference_command(u: Any, obs: Any) -> np.ndarray:
    """The kit's AASP policy map: normalised actions ``u`` (B, 2) or (2,) in [−1, 1] at observations ``obs``
    → physical commands ``(v_xy, ω)`` of the same shape (Eq. 9's box, Eq. 10's ray map)."""
    u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
    one = u.ndim == 1
    u2, o2 = np.atleast_2d(u), np.atleast_2d(np.asarray(obs, float))
    d_min, rl, rr = a6_lidar_zones(o2)
    v_max, w_min, w_max, _ = adaptive_bounds_batch(d_min, rl, rr, theta_obs=A6_THETA_OBS, dt=A6_DT,
                                                   v_base=A6_V_BASE, omega_base=A6_OMEGA_BASE, eps=A6_EPS)
    lo_v, hi_v = A6_V_BASE
    base = np.stack([lo_v + 0.5 * (u2[:, 0] + 1.0) * (hi_v - lo_v), np.zeros(len(u2)), A6_OMEGA_BASE * u2[:, 1]], -1)
    mapped = map_action(base, np.stack([v_max, w_min, w_max], -1), v_base=A6_V_BASE, omega_base=A6_OMEGA_BASE)
    out = mapped[:, [0, 2]]
    return out[0] if one else out


@dataclass(frozen=True)
class SACSettings:
    """The hyperparameters of A6's SAC (CleanRL's ``sac_continuous_action.py`` names where they exist).

    Attributes:
        total_steps: env steps of one training run (also the replay capacity: nothing is overwritten).
        learning_starts: steps of uniformly random policy actions ``u`` before the first update.
        batch_size: transitions per update.
        gamma: discount γ.
        tau: soft-update rate of the two target critics, ``φ̄ ← τφ + (1 − τ)φ̄`` after each update.
        policy_lr, q_lr: Adam step sizes of the actor and of the two critics (one optimiser for both).
        alpha: the entropy temperature α, fixed (no automatic tuning: one number less that moves).
        hidden: units of each of the two hidden layers of the actor and of each critic.
    """

    total_steps: int = 1_200
    learning_starts: int = 200
    batch_size: int = 64
    gamma: float = 0.9
    tau: float = 0.02
    policy_lr: float = 3e-3
    q_lr: float = 3e-3
    alpha: float = 0.5
    hidden: int = 32


#: the settings the hidden test trains a student's loop with (3 seeds)
A6_SETTINGS = SACSettings()

#: the grade: the deterministic policy's mean return over the 8 evaluation episodes, per seed; mean − std
#: above 150. The uniform random policy (mapped by the AASP) scores −87.2 (generator seed 0; −121.9 and
#: −135.1 with seeds 1, 2), the worked solution's untrained actor (its loop without the actor's Adam step)
#: −154 ± 52; the worked solution 253.9, 249.2 and 240.5 on seeds 0, 1, 2 (247.9 ± 6.8, mean − std 241.1;
#: a straight flight to the goal is worth about 300 minus the per-step penalties). One graded run (3 seeds ×
#: 1 200 steps) costs about 46 s of CPU, 70 s of wall time on the kit's busy 2-core container (CPU only).
#: Measured there, December 2026.
A6_TARGET = TrainingTarget(threshold=150.0, seeds=(0, 1, 2), what="mean return over A6's 8 evaluation episodes")


def make_sac_actor(env: Any | None = None, hidden: int = A6_SETTINGS.hidden):
    """The Gaussian policy's network: ``actor(obs (B, 14))`` → ``(mean (B, 2), log_std (B, 2))``, the
    parameters of the *pre-tanh* Gaussian; ``log_std`` is squashed into [−5, 2] (CleanRL's bounds).
    Two ReLU hidden layers of ``hidden`` units."""
    import torch
    from torch import nn

    env = env if env is not None else a6_env()
    n_obs, n_act = int(env.observation_space.shape[0]), int(env.action_space.shape[0])

    class Actor(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.body = nn.Sequential(nn.Linear(n_obs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
            self.mean = nn.Linear(hidden, n_act)
            self.log_std = nn.Linear(hidden, n_act)

        def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            h = self.body(obs)
            log_std = -5.0 + 3.5 * (torch.tanh(self.log_std(h)) + 1.0)  # in [−5, 2]
            return self.mean(h), log_std

    return Actor()


def make_sac_critic(env: Any | None = None, hidden: int = A6_SETTINGS.hidden):
    """One critic ``Q(s, u)``: ``critic(obs (B, 14), u (B, 2))`` → (B, 1), ``u`` the policy's normalised
    action in [−1, 1]² (the command is ``f_s(u)``, a bijection fixed by ``s``, so ``Q(s, u)`` is Eq. 12's
    ``Q(s, f_s(u))`` by another name). Two ReLU hidden layers of ``hidden`` units."""
    import torch
    from torch import nn

    env = env if env is not None else a6_env()
    n_in = int(env.observation_space.shape[0]) + int(env.action_space.shape[0])

    class Critic(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                     nn.Linear(hidden, 1))

        def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
            return self.net(torch.cat([obs, action], dim=-1))

    return Critic()


def _fly(policy: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int]) -> np.ndarray:
    """One episode per seed with ``policy(obs) → u`` (2,) mapped by the kit's AASP; the returns."""
    env = a6_env()
    returns = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        total, done = 0.0, False
        while not done:
            u = np.clip(np.asarray(policy(obs), float).reshape(2), -1.0, 1.0)
            obs_next, r, terminated, truncated, _ = env.step(a6_reference_command(u, obs).astype(np.float32))
            total += r
            obs = obs_next
            done = terminated or truncated
        returns.append(total)
    return np.asarray(returns)


def evaluate_sac_actor(actor: Any, seeds: Sequence[int] = A6_EVAL_SEEDS) -> np.ndarray:
    """Episodes of the deterministic policy ``u = tanh(mean(s))`` (no sampling), each command mapped by the
    kit's AASP (:func:`a6_reference_command`), one per seed of ``seeds``: the returns."""
    import torch

    torch.set_num_threads(1)

    def policy(obs):
        with torch.no_grad():
            mean, _ = actor(torch.as_tensor(np.asarray(obs, np.float32)).unsqueeze(0))
            return torch.tanh(mean)[0].numpy()

    return _fly(policy, seeds)


def a6_random_score(seed: int = 0, seeds: Sequence[int] = A6_EVAL_SEEDS) -> float:
    """The uniform random policy's (``u`` uniform in [−1, 1]², mapped by the AASP) mean return over the same
    evaluation episodes (the floor A6's target sits above)."""
    rng = np.random.default_rng(seed)
    return float(_fly(lambda obs: rng.uniform(-1.0, 1.0, 2), seeds).mean())


def grade_sac_training(train_sac: Callable[[SACSettings, int], Any], settings: SACSettings = A6_SETTINGS,
                       target: TrainingTarget = A6_TARGET):
    """Train ``train_sac(settings, seed)`` once per seed of ``target`` and decide the target.

    ``train_sac`` returns the trained actor (:func:`make_sac_actor`'s interface), or a tuple whose first
    item is it. Each actor's score is :func:`evaluate_sac_actor`'s mean return. Returns ``(scores, decision)``.
    """
    return target.grade(train_sac, settings, evaluate_sac_actor)
