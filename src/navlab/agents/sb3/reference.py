"""SB3's own numbers, computed on given data: the references the course's exercises are checked against.

* :func:`sb3_gae` — GAE advantages and returns by SB3's ``RolloutBuffer.compute_returns_and_advantage``
  on given arrays (chapter 03's A2C advantages are its λ = 1 case, chapter 04's GAE exercise the
  general one);
* :func:`ppo_fixed_batch` — one rollout of SB3's PPO on a given env and SB3's clipped surrogate on it
  (:class:`PPOBatch`; chapter 04's Exercise 5).

Chapter-neutral on purpose: the chapter that uses a reference passes its own env and hyperparameters
(``navlab.experiments.ch04.ppo_fixed_batch`` is CA1 with agent C_1_1's weights). The checks
themselves live in :mod:`navlab.exercises.checks`, which also refuses these functions as answers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np


def sb3_gae(rewards: np.ndarray, values: np.ndarray, episode_starts: np.ndarray, last_values: np.ndarray,
            last_dones: np.ndarray, gamma: float, gae_lambda: float) -> tuple[np.ndarray, np.ndarray]:
    """SB3's own ``RolloutBuffer.compute_returns_and_advantage`` on given arrays.

    Args:
        rewards, values, episode_starts: (T, n_envs) each; ``episode_starts[t] = 1`` where step t began an episode.
        last_values: (n_envs,) V(s_T), the critic's value after the rollout.
        last_dones: (n_envs,) 1 where the last step ended its episode.
        gamma: the discount γ; gae_lambda: GAE's λ (1: the n-step returns of A2C).

    Returns:
        ``(advantages, returns)``, (T, n_envs) float32 each (returns = advantages + values).
    """
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.buffers import RolloutBuffer

    T, n_envs = np.shape(rewards)
    buf = RolloutBuffer(T, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), device="cpu",
                        gamma=gamma, gae_lambda=gae_lambda, n_envs=n_envs)
    buf.rewards[:] = rewards
    buf.values[:] = values
    buf.episode_starts[:] = episode_starts
    buf.pos, buf.full = T, True
    buf.compute_returns_and_advantage(torch.as_tensor(np.asarray(last_values, dtype=np.float32)),
                                      np.asarray(last_dones, dtype=np.float32))
    return buf.advantages.copy(), buf.returns.copy()


@dataclass
class PPOBatch:
    """One rollout of SB3's PPO and SB3's numbers on it.

    ``advantages`` (N,) GAE advantages SB3 computed (γ = ``gamma``, λ = ``gae_lambda``);
    ``log_prob_old`` (N,) log π_old(a|s) recorded while collecting; ``log_prob_new`` (N,) the same
    actions under the policy after a (seeded) change of its weights, as after some epochs of
    updates; ``clip_range`` ε; ``sb3_policy_loss`` and ``sb3_clip_fraction``: what SB3's
    ``PPO.train`` logged (``train/policy_gradient_loss``, ``train/clip_fraction``) for this batch in
    one minibatch, without advantage normalisation."""

    advantages: np.ndarray
    log_prob_old: np.ndarray
    log_prob_new: np.ndarray
    clip_range: float
    gamma: float
    gae_lambda: float
    sb3_policy_loss: float
    sb3_clip_fraction: float


def ppo_fixed_batch(env: Any, ppo_kwargs: Mapping[str, Any], seed: int = 0, n_steps: int = 256,
                    perturbation: float = 0.1) -> PPOBatch:
    """Collect ``n_steps`` steps of SB3's PPO (``ppo_kwargs``, overridden to one minibatch of the whole
    rollout, one epoch and no advantage normalisation) on ``env``, change the policy's action head by
    seeded Gaussian noise of scale ``perturbation`` (so that π_new ≠ π_old and some ratios leave
    [1 − ε, 1 + ε]), and let SB3's ``PPO.train`` compute its clipped surrogate on that batch.

    ``env`` must have a continuous (``Box``) action space: the batch keeps actions as (N, action_dim)
    rows. Uses one torch thread (the same numbers on any machine's thread count)."""
    import torch
    from gymnasium import spaces
    from stable_baselines3 import PPO

    from navlab.agents.sb3.internals import setup_learn

    if not isinstance(env.action_space, spaces.Box):
        raise ValueError(f"ppo_fixed_batch needs a Box action space, got {env.action_space}")
    torch.set_num_threads(1)
    kw = {**dict(ppo_kwargs), "n_steps": n_steps, "batch_size": n_steps, "n_epochs": 1, "normalize_advantage": False}
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kw)
    buf = model.rollout_buffer
    callback = setup_learn(model, n_steps)  # what learn() does before its first rollout
    model.collect_rollouts(model.env, callback, buf, n_rollout_steps=n_steps)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.policy.action_net.parameters():
            p.add_(perturbation * torch.randn(p.shape, generator=gen))
        obs = torch.as_tensor(buf.observations.reshape(n_steps, -1))
        acts = torch.as_tensor(buf.actions.reshape(n_steps, -1))
        _, log_prob_new, _ = model.policy.evaluate_actions(obs, acts)
    batch = PPOBatch(buf.advantages.reshape(-1).copy(), buf.log_probs.reshape(-1).copy(),
                     log_prob_new.numpy().reshape(-1), float(model.clip_range(1.0)), float(model.gamma),
                     float(model.gae_lambda), float("nan"), float("nan"))
    model.train()
    batch.sb3_policy_loss = float(model.logger.name_to_value["train/policy_gradient_loss"])
    batch.sb3_clip_fraction = float(model.logger.name_to_value["train/clip_fraction"])
    return batch
