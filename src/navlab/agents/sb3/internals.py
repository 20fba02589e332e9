"""Every call into Stable-Baselines3's *private* API that navlab makes, one function each.

The chapters use SB3 through its public API (``learn``, ``predict``, ``collect_rollouts``, ``train``,
``buffer.sample``). Two things the course needs have no public entry point:

* collecting **one** rollout outside ``learn`` (a fixed batch for the GAE / PPO exercises, ch03's
  A2C losses): ``collect_rollouts`` is public but needs the set-up that only ``learn`` performs;
* reading **given** replay-buffer rows (ch02's DQN exercises and targets): ``ReplayBuffer.sample``
  draws the indices itself;
* a SAC subclass that changes how actions are drawn and how it trains (ch06's SaferSAC: Eq. 10's ray
  mapping inside ``_sample_action``, Eqs. 11-12 and FPER inside ``train``) needs the observation the
  algorithm is about to act on (:func:`last_obs`), the progress of the current ``learn`` call
  (:func:`progress_remaining`, for PER's β annealing), SB3's update counter (:func:`count_updates`), its
  learning-rate schedule step (:func:`update_learning_rate`) and its ``VecNormalize`` (:func:`vec_normalize_env`).
  Overriding ``OffPolicyAlgorithm._sample_action`` is itself SB3's extension point for a custom
  exploration (it has no public name); :data:`SAMPLE_ACTION_PARAMETERS` is the signature the override
  relies on, and the test pins it.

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


#: ``OffPolicyAlgorithm._sample_action``'s parameters on the pinned SB3 (SaferSAC overrides it with these)
SAMPLE_ACTION_PARAMETERS: tuple[str, ...] = ("self", "learning_starts", "action_noise", "n_envs")


def last_obs(model: "BaseAlgorithm") -> Any:
    """The observation ``model`` acts on at its next env step during ``learn`` (private ``_last_obs``).

    Set by ``_setup_learn``'s reset and replaced after every step of ``collect_rollouts``; shape
    ``(n_envs, *obs_shape)`` (a dict of such arrays for a ``Dict`` space). Raises ``RuntimeError``
    before the model was ever set up to learn (SB3 leaves it ``None``).
    """
    obs = model._last_obs
    if obs is None:
        raise RuntimeError("the model has no current observation yet: call learn (or setup_learn) first")
    return obs


def progress_remaining(model: "BaseAlgorithm") -> float:
    """SB3's progress of the current ``learn`` call, 1 at its start down to 0 at its end (private
    ``_current_progress_remaining``: the value SB3's learning-rate schedules read)."""
    return float(model._current_progress_remaining)


def count_updates(model: "BaseAlgorithm", gradient_steps: int) -> int:
    """Add ``gradient_steps`` to SB3's update counter (private ``_n_updates``, logged as
    ``train/n_updates`` and saved with the model), as SB3's own ``train`` does; returns the new count."""
    model._n_updates += int(gradient_steps)
    return int(model._n_updates)


def update_learning_rate(model: "BaseAlgorithm", optimizers: Any) -> None:
    """Set each optimiser's learning rate from ``model``'s schedule at the current progress and log it
    (private ``_update_learning_rate``, what SB3's ``train`` calls before its updates). Honours a
    subclass's override (ch05's two-rate DDPG)."""
    model._update_learning_rate(optimizers)


def vec_normalize_env(model: "BaseAlgorithm") -> Any:
    """``model``'s ``VecNormalize`` wrapper, or ``None`` (private ``_vec_normalize_env``; SB3's ``train``
    passes it to ``replay_buffer.sample`` so that sampled observations and rewards are normalised)."""
    return model._vec_normalize_env
