"""Chapter 03's algorithms on a fixed batch, the references of notebook 03's Exercises 4 and 5 (the
student's TD loss and A2C losses against SB3's own); re-exported by :mod:`navlab.experiments.ch03`.

Both use the smoke config's hyperparameters (``CONFIG.smoke``): the batches are small by design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navlab.experiments.ch03_train import CONFIG, build_model, make_env


@dataclass
class DQNBatch:
    """One replay batch of the chapter's DQN and SB3's loss on it.

    Arrays (B transitions): ``observations`` (B, 20), ``actions`` (B,) int in 0..7, ``rewards`` (B,),
    ``next_observations`` (B, 20), ``dones`` (B,) 1.0 where the episode *terminated* (a time-limit
    truncation is 0: the episode did not end, it was cut), ``q_online`` (B, 8) the online net's
    Q(s, ·), ``q_next_online`` (B, 8) the online net's Q(s', ·), ``q_next_target`` (B, 8) the
    target net's Q(s', ·); ``gamma``; ``sb3_loss`` the Huber loss SB3's ``DQN.train`` computed on
    exactly this batch (logged ``train/loss``, before its gradient step)."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_observations: np.ndarray
    dones: np.ndarray
    q_online: np.ndarray
    q_next_online: np.ndarray
    q_next_target: np.ndarray
    gamma: float
    sb3_loss: float


def dqn_fixed_batch(seed: int = 0, steps: int = 250, batch_size: int = 64) -> DQNBatch:
    """Train the chapter's DQN (smoke hyperparameters) for ``steps`` steps, so that the online net
    has moved away from its last target copy, draw ``batch_size`` transitions from its replay
    buffer (seeded; every terminal transition in the buffer first, up to a quarter of the batch),
    and let SB3's own ``DQN.train`` compute its loss on that batch. Seconds on a CPU."""
    import torch
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    torch.set_num_threads(1)
    env = make_env("DQN", "random")
    model = build_model("DQN", env, CONFIG.smoke, seed)
    model.learn(int(steps), progress_bar=False)
    buf = model.replay_buffer
    n = buf.buffer_size if buf.full else buf.pos
    dones_all = (buf.dones[:n, 0] * (1 - buf.timeouts[:n, 0])).astype(np.float32)
    rng = np.random.default_rng(seed)
    term = np.flatnonzero(dones_all > 0)
    first = rng.permutation(term)[: batch_size // 4]
    rest = rng.choice(np.setdiff1d(np.arange(n), first), size=batch_size - len(first), replace=False)
    inds = np.concatenate([first, rest])
    inds = inds[rng.permutation(len(inds))]
    obs = buf.observations[inds, 0].astype(np.float32)
    nxt = buf.next_observations[inds, 0].astype(np.float32)
    acts = buf.actions[inds, 0].reshape(-1).astype(np.int64)
    rews = buf.rewards[inds, 0].astype(np.float32)
    dones = dones_all[inds]
    with torch.no_grad():
        t = lambda a: torch.as_tensor(a)  # noqa: E731
        q_online = model.q_net(t(obs)).numpy()
        q_next_online = model.q_net(t(nxt)).numpy()
        q_next_target = model.q_net_target(t(nxt)).numpy()
    if np.allclose(q_next_online, q_next_target):
        raise RuntimeError("the target net equals the online net; choose steps not a multiple of the target interval")
    samples = ReplayBufferSamples(t(obs), t(acts.reshape(-1, 1)), t(nxt), t(dones.reshape(-1, 1)), t(rews.reshape(-1, 1)))
    model.replay_buffer.sample = lambda *a, **k: samples  # SB3's train() on exactly this batch
    model.train(gradient_steps=1, batch_size=batch_size)
    sb3_loss = float(model.logger.name_to_value["train/loss"])
    return DQNBatch(obs, acts, rews, nxt, dones, q_online, q_next_online, q_next_target, float(model.gamma), sb3_loss)


@dataclass
class A2CBatch:
    """One rollout of the chapter's A2C (8 envs × ``n_steps``) and SB3's losses on it.

    Arrays are (n_steps, n_envs): ``rewards``, ``values`` V(s_t) of the critic, ``episode_starts``
    (1.0 where s_t is the first state of an episode), ``log_prob`` log π(a_t|s_t) and ``entropy``
    of the current policy; ``last_values`` (n_envs,) V of the state after the rollout and
    ``last_dones`` (n_envs,) whether the last step ended its episode; ``gamma``, ``gae_lambda``
    (1.0 for A2C: plain n-step returns), ``ent_coef``, ``vf_coef``; SB3's ``advantages`` and
    ``returns`` from ``RolloutBuffer.compute_returns_and_advantage`` and the losses its
    ``A2C.train`` logged on this rollout: ``sb3_losses`` = {policy_loss, value_loss, entropy_loss}."""

    rewards: np.ndarray
    values: np.ndarray
    episode_starts: np.ndarray
    last_values: np.ndarray
    last_dones: np.ndarray
    log_prob: np.ndarray
    entropy: np.ndarray
    gamma: float
    gae_lambda: float
    ent_coef: float
    vf_coef: float
    advantages: np.ndarray
    returns: np.ndarray
    sb3_losses: dict


def a2c_fixed_rollout(seed: int = 0, warmup_steps: int = 400, n_steps: int = 16) -> A2CBatch:
    """Collect one rollout of the chapter's A2C (Table 5.2 hyperparameters, ``n_steps`` per env
    instead of 5 so that episodes end inside it) after ``warmup_steps`` steps of training, then let
    SB3 compute the advantages and its ``A2C.train`` the three losses on that rollout."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    from navlab.agents.sb3.internals import setup_learn

    torch.set_num_threads(1)
    h = CONFIG.smoke.a2c
    venv = make_vec_env(lambda: make_env("A2C", "random"), n_envs=h.n_envs, seed=seed)
    model = sb3.A2C("MlpPolicy", venv, learning_rate=h.learning_rate, gamma=h.gamma, ent_coef=h.ent_coef,
                    n_steps=n_steps, gae_lambda=h.gae_lambda,
                    policy_kwargs={"net_arch": list(h.net_arch), "log_std_init": h.log_std_init}, seed=seed,
                    device="cpu", verbose=0)
    if warmup_steps:
        model.learn(int(warmup_steps), progress_bar=False)
    seen = {}
    buf = model.rollout_buffer
    original = buf.compute_returns_and_advantage

    def spy(last_values, dones):
        seen["last_values"], seen["dones"] = last_values.clone().cpu().numpy().flatten(), np.asarray(dones, float)
        return original(last_values=last_values, dones=dones)

    buf.compute_returns_and_advantage = spy
    callback = setup_learn(model, n_steps * h.n_envs, reset_num_timesteps=False)  # SB3's private set-up, wrapped
    model.collect_rollouts(model.env, callback, buf, n_rollout_steps=n_steps)
    obs = torch.as_tensor(buf.observations.reshape(-1, buf.observations.shape[-1]))
    acts = torch.as_tensor(buf.actions.reshape(-1, buf.actions.shape[-1]))
    with torch.no_grad():
        _, log_prob, entropy = model.policy.evaluate_actions(obs, acts)
    shape = buf.rewards.shape
    batch = A2CBatch(buf.rewards.copy(), buf.values.copy(), buf.episode_starts.copy(), seen["last_values"],
                     seen["dones"], log_prob.numpy().reshape(shape), entropy.numpy().reshape(shape),
                     float(model.gamma), float(model.gae_lambda), float(model.ent_coef), float(model.vf_coef),
                     buf.advantages.copy(), buf.returns.copy(), {})
    model.train()
    batch.sb3_losses = {k: float(model.logger.name_to_value[f"train/{k}"])
                        for k in ("policy_loss", "value_loss", "entropy_loss")}
    return batch
