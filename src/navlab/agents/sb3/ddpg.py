"""DDPG with one learning rate for the actor and another for the critic (Lillicrap et al. 2016), on SB3.

Stable-Baselines3's :class:`~stable_baselines3.DDPG` (a TD3 special case) gives every network one
learning rate. Sampedro et al. (§5.3.1) use Adam with 1e-4 for the actor and 1e-3 for the critic, as
Lillicrap et al. did. :class:`TwoRateDDPG` overrides only what it must:

* ``__init__`` takes ``actor_learning_rate`` and ``critic_learning_rate`` (floats or SB3 schedules);
  SB3's single ``learning_rate`` is set to the critic's (it only initialises the optimisers);
* ``_setup_model`` puts each optimiser on its own rate right after SB3 builds them;
* ``_update_learning_rate`` (called by ``TD3.train`` before each update) sets each optimiser from its
  own schedule and logs both.

:func:`lillicrap_ou_noise` builds the Ornstein–Uhlenbeck exploration noise of Lillicrap et al.
(θ = 0.15, σ = 0.2). SB3's :class:`~stable_baselines3.common.noise.OrnsteinUhlenbeckActionNoise`
discretises ``dx = θ(μ - x) dt + σ dW`` with a default ``dt = 0.01``: per control step that is a
process with increments of σ√dt = 0.02 and a correlation time of 1/(θ dt) ≈ 667 steps — nearly a
constant offset over a 400-step episode — whereas the DDPG paper's reference implementation steps
``x += θ(μ - x) + σ N(0, 1)`` once per action, i.e. ``dt = 1`` (correlation time ≈ 7 steps, lag-1
correlation 1 - θ = 0.85). We use ``dt = 1``. SB3 adds action noise to the
*scaled* action (the actor's tanh output in [-1, 1]), so σ = 0.2 is in those units (0.1 m/s on the
±0.5 m/s action of ch05); its stationary standard deviation is σ / √(2θ - θ²) ≈ 0.38.

:class:`EpisodeQLogger` records, per finished episode, the return and the critic's mean and summed
``Q(s, π(s))`` over the episode's states (Fig. 10 of Sampedro et al.).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import FloatSchedule, update_learning_rate

__all__ = ["TwoRateDDPG", "DDPGConfig", "lillicrap_ou_noise", "make_ddpg", "EpisodeQLogger", "critic_target"]


class TwoRateDDPG(DDPG):
    """SB3 DDPG whose actor and critic Adam optimisers use separate learning rates.

    Args:
        policy, env: as :class:`stable_baselines3.DDPG`.
        actor_learning_rate: actor rate (float or schedule of the remaining progress 1 → 0).
        critic_learning_rate: critic rate (float or schedule).
        **kwargs: every other :class:`stable_baselines3.DDPG` argument except ``learning_rate``.
    """

    def __init__(self, policy: Any, env: Any, actor_learning_rate: float | Callable = 1e-4,
                 critic_learning_rate: float | Callable = 1e-3, **kwargs: Any):
        if "learning_rate" in kwargs:
            raise TypeError("TwoRateDDPG takes actor_learning_rate and critic_learning_rate, not learning_rate")
        for name, lr in (("actor_learning_rate", actor_learning_rate), ("critic_learning_rate", critic_learning_rate)):
            if not callable(lr) and not float(lr) > 0:
                raise ValueError(f"{name} must be positive (or a schedule), got {lr!r}")
        self.actor_learning_rate = actor_learning_rate
        self.critic_learning_rate = critic_learning_rate
        super().__init__(policy, env, learning_rate=critic_learning_rate, **kwargs)

    def _rates(self) -> tuple[float, float]:
        p = self._current_progress_remaining
        return (float(FloatSchedule(self.actor_learning_rate)(p)), float(FloatSchedule(self.critic_learning_rate)(p)))

    def _setup_model(self) -> None:
        super()._setup_model()
        actor_lr, critic_lr = self._rates()
        update_learning_rate(self.actor.optimizer, actor_lr)
        update_learning_rate(self.critic.optimizer, critic_lr)

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        actor_lr, critic_lr = self._rates()
        self.logger.record("train/actor_learning_rate", actor_lr)
        self.logger.record("train/critic_learning_rate", critic_lr)
        for opt in optimizers if isinstance(optimizers, list) else [optimizers]:
            update_learning_rate(opt, actor_lr if opt is self.actor.optimizer else critic_lr)


def lillicrap_ou_noise(action_dim: int, theta: float = 0.15, sigma: float = 0.2, dt: float = 1.0) -> OrnsteinUhlenbeckActionNoise:
    """OU noise ``x_{k+1} = x_k + θ(0 - x_k) dt + σ √dt N(0, I)`` per control step, ``dt = 1`` (Lillicrap et al.)."""
    if action_dim < 1 or not theta > 0 or not sigma >= 0 or not dt > 0:
        raise ValueError(f"need action_dim >= 1, theta > 0, sigma >= 0, dt > 0; got {action_dim}, {theta}, {sigma}, {dt}")
    return OrnsteinUhlenbeckActionNoise(mean=np.zeros(action_dim), sigma=sigma * np.ones(action_dim), theta=theta, dt=dt)


@dataclass(frozen=True)
class DDPGConfig:
    """DDPG hyperparameters of Sampedro et al. §4.4.2/§5.3.1; the rest as Lillicrap et al. (2016).

    Attributes:
        actor_lr, critic_lr: Adam rates (1e-4, 1e-3; §5.3.1).
        hidden: hidden layers of actor and critic (300, 200; §4.4.2).
        gamma, tau: discount and soft target update (0.99, 0.001; Lillicrap).
        batch_size, buffer_size: 64 and 1e6 (Lillicrap).
        ou_theta, ou_sigma, ou_dt: exploration noise (0.15, 0.2, one unit per step; Lillicrap).
        learning_starts: steps before the first update (SB3's default 100; Lillicrap gives none).

    Deviations from Lillicrap et al. (SB3's DDPG): no batch normalisation; the action enters the
    critic at its input, not at the second layer; SB3's default (PyTorch) initialisation instead of
    the ±3e-3 uniform final layers; no L2 weight decay (1e-2) on the critic; truncation at 400 steps
    is not a terminal state for the critic's target (SB3 ``handle_timeout_termination``).
    """

    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    hidden: tuple[int, ...] = (300, 200)
    gamma: float = 0.99
    tau: float = 0.001
    batch_size: int = 64
    buffer_size: int = 1_000_000
    ou_theta: float = 0.15
    ou_sigma: float = 0.2
    ou_dt: float = 1.0
    learning_starts: int = 100

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def make_ddpg(env: Any, config: DDPGConfig = DDPGConfig(), seed: int | None = None, verbose: int = 0) -> TwoRateDDPG:
    """A :class:`TwoRateDDPG` on ``env`` with ``config`` (CPU)."""
    act_dim = int(np.prod(env.action_space.shape))
    return TwoRateDDPG(
        "MlpPolicy", env,
        actor_learning_rate=config.actor_lr, critic_learning_rate=config.critic_lr,
        buffer_size=config.buffer_size, learning_starts=config.learning_starts, batch_size=config.batch_size,
        tau=config.tau, gamma=config.gamma,
        action_noise=lillicrap_ou_noise(act_dim, config.ou_theta, config.ou_sigma, config.ou_dt),
        # foreach Adam: the same update, fewer Python-level kernel calls (about 1.4x faster on CPU)
        policy_kwargs=dict(net_arch=dict(pi=list(config.hidden), qf=list(config.hidden)),
                           optimizer_kwargs=dict(foreach=True)),
        seed=seed, device="cpu", verbose=verbose,
    )


def critic_target(model: DDPG, rewards: np.ndarray, next_obs: np.ndarray, dones: np.ndarray) -> np.ndarray:
    """The critic's regression target of DDPG, ``y = r + γ (1 - d) Q'(s', μ'(s'))``, for a batch.

    Computed with the model's *target* networks exactly as ``TD3.train`` does with DDPG's settings
    (one critic, no target-policy noise). Shapes: rewards (B,), next_obs (B, obs_dim), dones (B,);
    returns (B,).
    """
    with th.no_grad():
        nxt = th.as_tensor(np.asarray(next_obs, np.float32))
        a = model.actor_target(nxt).clamp(-1, 1)
        q = th.cat(model.critic_target(nxt, a), dim=1).min(dim=1).values.numpy()
    return np.asarray(rewards, float) + (1.0 - np.asarray(dones, float)) * model.gamma * q


class EpisodeQLogger(BaseCallback):
    """Per finished episode (single env): return, length, and the critic's ``Q(s, π(s))`` over its states.

    Attributes:
        episodes: list of dicts ``{"timestep", "return", "length", "q_mean", "q_sum"}``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.episodes: list[dict[str, float]] = []
        self._obs: list[np.ndarray] = []
        self._ret = 0.0

    def _on_step(self) -> bool:
        obs = self.locals.get("new_obs")
        last = getattr(self.model, "_last_obs", None)
        self._obs.append(np.array(last[0] if last is not None else obs[0], np.float32))
        self._ret += float(self.locals["rewards"][0])
        if bool(self.locals["dones"][0]):
            with th.no_grad():
                s = th.as_tensor(np.stack(self._obs))
                q = self.model.critic.q1_forward(s, self.model.actor(s)).numpy().ravel()
            self.episodes.append({"timestep": int(self.num_timesteps), "return": self._ret, "length": len(self._obs),
                                  "q_mean": float(q.mean()), "q_sum": float(q.sum())})
            self._obs, self._ret = [], 0.0
        return True


def actor_controller(model: DDPG) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The deterministic actor as a batch controller ``(features, obs (B, obs_dim)) -> actions (B, act_dim)``.

    Observations are clipped to the model's observation space; actions are returned in the env's
    units (SB3's tanh output unscaled to the action bounds). ``features`` is ignored (it lets the
    function stand in for any ``(corners, state)`` controller of :mod:`navlab.envs.servo`).
    """
    low, high = model.observation_space.low, model.observation_space.high

    def act(_features: Any, obs: np.ndarray) -> np.ndarray:
        o = np.clip(np.asarray(obs, np.float32), low, high)
        with th.no_grad():
            a = model.actor(th.as_tensor(o)).numpy()
        return model.policy.unscale_action(a)

    return act
