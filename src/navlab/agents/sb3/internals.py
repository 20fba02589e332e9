"""Every call into Stable-Baselines3's *private* API that navlab makes, one function each.

The chapters use SB3 through its public API (``learn``, ``predict``, ``collect_rollouts``, ``train``,
``buffer.sample``). Two things the course needs have no public entry point:

* collecting **one** rollout outside ``learn`` (a fixed batch for the GAE / PPO exercises, ch03's
  A2C losses): ``collect_rollouts`` is public but needs the set-up that only ``learn`` performs;
* reading **given** replay-buffer rows (ch02's DQN exercises and targets): ``ReplayBuffer.sample``
  draws the indices itself.

Keeping both here, behind one function each, means an SB3 upgrade that renames or changes them
breaks one module and ``tests/test_sb3_internals.py`` (which pins their behaviour on the SB3 version
in ``constraints.txt``), not every chapter that needs them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # SB3 imports torch: keep importing this module cheap
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.buffers import ReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.type_aliases import MaybeCallback, ReplayBufferSamples


def setup_learn(model: "BaseAlgorithm", total_timesteps: int, *, reset_num_timesteps: bool = True,
                callback: "MaybeCallback" = None) -> "BaseCallback":
    """Prepare ``model`` for ``collect_rollouts`` / ``train`` outside ``learn``, as ``learn`` does.

    Wraps the private ``BaseAlgorithm._setup_learn(total_timesteps, callback, reset_num_timesteps)``
    and then calls ``callback.on_training_start(...)``: exactly the two steps ``learn`` runs before its
    loop (SB3 2.x ``OnPolicyAlgorithm.learn``). ``_setup_learn`` is unavoidable because it alone resets
    the environment into ``model._last_obs`` / ``_last_episode_starts``, sets ``_total_timesteps``
    (which ``_update_current_progress_remaining``, hence the learning-rate and clip schedules, divide
    by), configures the logger ``train`` records into and binds the callback to the model.

    Args:
        model: an SB3 algorithm with an environment.
        total_timesteps: the timesteps the caller will collect (env steps summed over the envs).
        reset_num_timesteps: ``True`` sets ``model.num_timesteps`` to 0 and resets the environment;
            ``False`` keeps the counter (and then adds it to the model's total, as ``learn`` does) and
            resets the environment only if it never was.
        callback: SB3's ``MaybeCallback`` (``None``, a callback, a list of them, or a function).

    Returns:
        The callback ``collect_rollouts`` takes, bound to ``model`` and already started
        (``on_training_start`` has been called: do not call it again).
    """
    _, cb = model._setup_learn(int(total_timesteps), callback=callback, reset_num_timesteps=reset_num_timesteps)
    cb.on_training_start(locals(), globals())  # learn() passes its own locals/globals; callbacks only keep references
    return cb


def replay_samples(buffer: "ReplayBuffer", indices: np.ndarray, model: "BaseAlgorithm | None" = None) -> "ReplayBufferSamples":
    """The replay-buffer rows ``indices`` as ``buffer.sample`` would return them had it drawn them.

    Wraps the private ``ReplayBuffer._get_samples(indices, env=model._vec_normalize_env)``; it is
    unavoidable because ``sample(batch_size)``, the public call, draws the indices itself and a
    course exercise or a reproduced figure needs given rows. With ``model`` the observations and
    rewards are normalised by the model's ``VecNormalize`` (if any), as ``model.train`` samples them;
    ``model=None`` reads them raw.

    Note (SB3 2.x): ``_get_samples`` draws one env index per row with NumPy's *global* RNG
    (``np.random.randint(0, n_envs, len(indices))``) even when ``n_envs == 1``, exactly as
    ``sample`` does; callers that need bit-identical runs must keep that draw.

    Args:
        buffer: an SB3 ``ReplayBuffer`` (not the dict variant).
        indices: (B,) integer row positions in ``[0, buffer.buffer_size)``.
        model: the algorithm that owns ``buffer``, or ``None``.

    Returns:
        ``ReplayBufferSamples`` of tensors on ``buffer.device``: ``observations`` (B, *obs_shape),
        ``actions`` (B, action_dim), ``next_observations`` (B, *obs_shape), ``dones`` (B, 1) (time-outs
        excluded when ``handle_timeout_termination``), ``rewards`` (B, 1).
    """
    env: Any = None if model is None else model._vec_normalize_env
    return buffer._get_samples(np.asarray(indices), env=env)
