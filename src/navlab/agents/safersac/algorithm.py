"""SaferSAC: Stable-Baselines3 ``SAC`` with FPER, AASP and ray mapping (a subclass overriding only what it must).

What differs from ``stable_baselines3.SAC`` (everything else is SB3's own code path):

* ``_sample_action``: the exploration action ``a`` in the base box A (policy sample, or a uniform one
  during warm-up) is ray-mapped into the AASP box of the current observation, ``a^m = f_s(a)`` (Eq. 10);
  the env receives ``a^m`` and the replay buffer stores ``a^m`` (SB3 scaled units), so the critic learns
  ``Q(s, a^m)``. Since ``a^m`` may use yaw rates up to ``2 ω_base``, the env's normalised action space
  ``[-1, 1]^3`` must stand for the AASP *envelope* (checked in ``_setup_model``), while the actor's tanh
  output is read in the base box A (for a base-box env, e.g. the SAC baseline, the two coincide).
* ``predict``: the deterministic or stochastic policy action is mapped the same way (evaluation).
* ``train``: SAC's losses with (i) the critic evaluated at mapped actions for the actor loss and the
  target (Eq. 12: ``Q(s, f_s(a))`` with ``a ~ π_θ``; the entropy term keeps ``log π_θ(a|s)`` by Eq. 11),
  (ii) FPER importance weights in the critic loss and TD-error priority updates, (iii) β annealed
  linearly from the buffer's initial β to ``beta_final`` over training.

The AASP box is a function of the observation's LiDAR part only (:class:`AASPConfig`), so the same
map applies to ``s`` and ``s'`` drawn from the buffer. ``aasp=None`` is the "w/o AASP" ablation
(FPER still on); ``replay_buffer_class=PERReplayBuffer`` the "w/o FPER" one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import SAC
from stable_baselines3.common.utils import polyak_update

from navlab.agents.safersac.aasp import adaptive_bounds_batch, map_action, zone_statistics
from navlab.agents.safersac.fper import FPERReplayBuffer
from navlab.agents.sb3.callbacks import LossRecorder  # re-exported: it lived here first
from navlab.agents.sb3.internals import (count_updates, last_obs, progress_remaining, update_learning_rate,
                                         vec_normalize_env)

__all__ = ["AASPConfig", "SaferSAC", "LossRecorder"]


@dataclass(frozen=True)
class AASPConfig:
    """Where the LiDAR sits in the observation and the AASP parameters (Eqs. 6-9).

    Attributes:
        lidar_start, lidar_stop: slice of the flat observation holding the LiDAR sectors, normalised
            to [0, 1] by ``lidar_range``.
        lidar_range: LiDAR maximum range (m).
        lidar_angles: sector centre angles (rad, paper's sign: negative = left zone), one per sector.
        dt: decision period Δt (s).
        theta_obs, eps, v_base, omega_base: as in :func:`~navlab.agents.safersac.aasp.adaptive_bounds`.
        action_dims: indices of (v_xy, ω) in the action vector.
    """

    lidar_start: int
    lidar_stop: int
    lidar_range: float
    lidar_angles: tuple[float, ...]
    dt: float
    theta_obs: float = 8.0
    eps: float = 1.0
    v_base: tuple[float, float] = (0.5, 5.0)
    omega_base: float = math.pi / 6
    vz_max: float = 2.0

    def base_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The policy's base box A: ``v_xy ∈ v_base``, ``v_z ∈ ±vz_max``, ``ω ∈ ±ω_base``."""
        return (np.array([self.v_base[0], -self.vz_max, -self.omega_base]),
                np.array([self.v_base[1], self.vz_max, self.omega_base]))

    def envelope(self) -> tuple[np.ndarray, np.ndarray]:
        """Every command AASP can produce: ``ω`` up to ``±2 ω_base`` (Eq. 9's bounds)."""
        lo, hi = self.base_box()
        lo[2], hi[2] = -2 * self.omega_base, 2 * self.omega_base
        return lo, hi

    def envelope_scale(self, command: np.ndarray) -> np.ndarray:
        """Physical command in the envelope → the env's normalised action in [-1, 1]^3."""
        lo, hi = self.envelope()
        return 2.0 * (np.asarray(command, dtype=float) - lo) / (hi - lo) - 1.0

    def base_unscale(self, u: np.ndarray) -> np.ndarray:
        """``u ∈ [-1, 1]^3`` → physical action in the base box A."""
        lo, hi = self.base_box()
        return lo + 0.5 * (np.asarray(u, dtype=float) + 1.0) * (hi - lo)

    def __post_init__(self) -> None:
        if self.lidar_stop - self.lidar_start != len(self.lidar_angles):
            raise ValueError(f"AASPConfig: the LiDAR slice [{self.lidar_start}:{self.lidar_stop}] and "
                             f"{len(self.lidar_angles)} angles disagree")
        if self.lidar_range <= 0:
            raise ValueError(f"AASPConfig: lidar_range must be > 0 m, got {self.lidar_range}")

    def bounds(self, obs: np.ndarray) -> np.ndarray:
        """AASP boxes ``(v_max, ω_min, ω_max)`` for a batch of flat observations, shape ``(B, 3)``."""
        obs = np.asarray(obs, dtype=float).reshape(-1, np.shape(obs)[-1])
        d = np.clip(obs[:, self.lidar_start:self.lidar_stop], 0.0, 1.0) * self.lidar_range
        d_min, rl, rr = zone_statistics(d, np.asarray(self.lidar_angles), threshold=self.theta_obs)
        v, wmin, wmax, _ = adaptive_bounds_batch(d_min, rl, rr, theta_obs=self.theta_obs, dt=self.dt,
                                                 v_base=self.v_base, omega_base=self.omega_base, eps=self.eps)
        return np.stack([v, wmin, wmax], axis=-1)


class SaferSAC(SAC):
    """SAC + FPER + AASP/ray mapping. Extra arguments:

    Args:
        aasp: :class:`AASPConfig`, or ``None`` for the "w/o AASP" ablation.
        beta_final: final importance-sampling exponent of a prioritized buffer (annealed from its initial β).
        All other arguments are SB3 ``SAC``'s; ``replay_buffer_class`` defaults to :class:`FPERReplayBuffer`.
    """

    def __init__(self, policy: Any, env: Any, *, aasp: AASPConfig | None = None, beta_final: float = 1.0,
                 replay_buffer_class: Any = FPERReplayBuffer, **kwargs: Any):
        self.aasp = aasp
        self.beta_final = float(beta_final)
        self._beta0: float | None = None
        self.beta_span: tuple[int, int] | None = None  # see _beta_progress
        if isinstance(replay_buffer_class, type) and issubclass(replay_buffer_class, FPERReplayBuffer):
            rbk = dict(kwargs.get("replay_buffer_kwargs") or {})
            rbk.setdefault("seed", kwargs.get("seed"))  # the buffer's own sampling generator follows the seed
            kwargs["replay_buffer_kwargs"] = rbk
        super().__init__(policy, env, replay_buffer_class=replay_buffer_class, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.aasp is not None:
            sp = self.action_space
            if sp.shape != (3,) or np.any(np.abs(sp.low + 1) > 1e-6) or np.any(np.abs(sp.high - 1) > 1e-6):
                raise ValueError(
                    "SaferSAC with AASP needs an env whose normalised action space Box(-1, 1, (3,)) stands for the "
                    f"AASP envelope {self.aasp.envelope()[0].tolist()} .. {self.aasp.envelope()[1].tolist()} "
                    f"(ch06: action_box='envelope'); got {sp}")

    # ---------------------------------------------------------------- Eq. 10
    # The actor's tanh output u ∈ [-1, 1]^3 is read in the *base* box A (AASPConfig.base_unscale);
    # a^m = f_s(a) lies in the envelope, which the env's normalised action [-1, 1]^3 spans
    # (AASPConfig.envelope_scale). Without AASP this is plain SAC.
    def _map_u(self, obs: np.ndarray, u: np.ndarray) -> np.ndarray:
        mapped = map_action(self.aasp.base_unscale(u), self.aasp.bounds(obs), v_base=self.aasp.v_base,
                            omega_base=self.aasp.omega_base)
        return self.aasp.envelope_scale(mapped)

    def _map_u_torch(self, obs: th.Tensor, u: th.Tensor) -> th.Tensor:
        if self.aasp is None:
            return u
        kw = dict(dtype=u.dtype, device=u.device)
        blo, bhi = (th.as_tensor(x, **kw) for x in self.aasp.base_box())
        elo, ehi = (th.as_tensor(x, **kw) for x in self.aasp.envelope())
        bounds = th.as_tensor(self.aasp.bounds(obs.detach().cpu().numpy()), **kw)
        phys = blo + 0.5 * (u + 1.0) * (bhi - blo)
        mapped = map_action(phys, bounds, v_base=self.aasp.v_base, omega_base=self.aasp.omega_base)
        return 2.0 * (mapped - elo) / (ehi - elo) - 1.0

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
                       ) -> tuple[np.ndarray, np.ndarray]:
        if self.aasp is None:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        if self.num_timesteps < learning_starts and not (self.use_sde and self.use_sde_at_warmup):
            u = np.random.uniform(-1.0, 1.0, size=(n_envs, self.action_space.shape[0]))  # warm-up: uniform in A
        else:
            unscaled, _ = super().predict(last_obs(self), deterministic=False)  # unmapped policy sample
            u = self.policy.scale_action(unscaled)
        if action_noise is not None:
            u = np.clip(u + action_noise(), -1, 1)
        buffer_action = self._map_u(last_obs(self), u).astype(np.float32)  # Eq. 10: a^m, stored and executed
        return buffer_action, buffer_action

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
                ) -> tuple[np.ndarray, Any]:
        actions, state = super().predict(observation, state, episode_start, deterministic)
        if self.aasp is None:
            return actions, state
        shape = actions.shape
        u = np.asarray(actions).reshape(-1, shape[-1])  # the env's space is [-1, 1]^3: u itself
        mapped = self._map_u(np.asarray(observation), u)
        return mapped.reshape(shape).astype(actions.dtype), state

    # ---------------------------------------------------------------- β schedule
    def _beta_progress(self) -> float:
        """Fraction of the annealing done: of the current ``learn`` call by default (SB3's progress), or of
        :attr:`beta_span` ``(first, last)`` timesteps when set, so that a stage trained in several ``learn``
        chunks (a checkpointed paper-scale run) anneals exactly as one call over the stage would."""
        span = getattr(self, "beta_span", None)
        if span is None:
            return 1.0 - progress_remaining(self)
        first, last = span
        return float(min(max((self.num_timesteps - first) / max(last - first, 1), 0.0), 1.0))

    # ---------------------------------------------------------------- SAC update with Eqs. 11-12 and FPER
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        update_learning_rate(self, optimizers)
        buf = self.replay_buffer
        prioritized = hasattr(buf, "update_priorities")
        if prioritized:  # β annealing toward 1 (Schaul et al.)
            if self._beta0 is None:
                self._beta0 = float(buf.beta)
            buf.beta = self._beta0 + (self.beta_final - self._beta0) * self._beta_progress()

        ent_coef_losses, ent_coefs, actor_losses, critic_losses = [], [], [], []
        for gradient_step in range(gradient_steps):
            data = buf.sample(batch_size, env=vec_normalize_env(self))
            discounts = data.discounts if data.discounts is not None else self.gamma
            weights = getattr(data, "weights", None)
            if self.use_sde:
                self.actor.reset_noise()

            actions_pi, log_prob = self.actor.action_log_prob(data.observations)  # a ~ π_θ(.|s)
            log_prob = log_prob.reshape(-1, 1)
            ent_coef_loss = None
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.item())
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.item())
            if ent_coef_loss is not None and self.ent_coef_optimizer is not None:
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()

            with th.no_grad():
                next_actions, next_log_prob = self.actor.action_log_prob(data.next_observations)
                next_actions_m = self._map_u_torch(data.next_observations, next_actions)  # critic at a'^m
                next_q = th.cat(self.critic_target(data.next_observations, next_actions_m), dim=1)
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)  # Eq. 11: log π_θ(a'|s')
                target_q = data.rewards + (1 - data.dones) * discounts * next_q

            current_q = self.critic(data.observations, data.actions)  # stored actions are already a^m
            if weights is not None:  # PER importance weights
                critic_loss = 0.5 * sum((weights * (q - target_q) ** 2).mean() for q in current_q)
            else:
                critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            if prioritized:  # p_i = mean over the twin critics of |δ_i| (+ ε in the buffer)
                td = th.stack([(q - target_q).abs() for q in current_q], dim=0).mean(dim=0)
                buf.update_priorities(data.buffer_ids, data.indices, td.detach().cpu().numpy().ravel())

            # Eq. 12: ∇θ [α log π_θ(a|s) - Q(s, f_s(a))]
            q_pi = th.cat(self.critic(data.observations, self._map_u_torch(data.observations, actions_pi)), dim=1)
            min_q_pi, _ = th.min(q_pi, dim=1, keepdim=True)
            actor_loss = (ent_coef * log_prob - min_q_pi).mean()
            actor_losses.append(actor_loss.item())
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", count_updates(self, gradient_steps), exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(ent_coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if prioritized:
            self.logger.record("train/per_beta", float(buf.beta))
        if len(ent_coef_losses) > 0:
            self.logger.record("train/ent_coef_loss", np.mean(ent_coef_losses))
