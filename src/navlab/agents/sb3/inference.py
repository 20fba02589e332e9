"""Greedy actions of a trained Stable-Baselines3 DQN, one observation at a time, without ``predict``'s per-call cost.

``model.predict(obs, deterministic=True)`` does, on every call: ``set_training_mode(False)`` (a walk over every
module), the observation checks of ``obs_to_tensor`` and ``is_image_space`` (twice), then one forward pass. On
ch02's 1 x 180 x 320 depth images that bookkeeping cost more than the network (cProfile of ``ch02.run`` at quick,
28 000 calls: 89.7 s in ``predict``, of which 24.2 s in ``conv2d``). :func:`greedy_q_policy` does the bookkeeping
once and then, per call, exactly predict's tensor operations (``obs.float() / 255.0`` where SB3 normalises the
image, the features extractor, the Q head, ``argmax``), so the Q-values and the action are bit-identical
(tests/test_sb3_inference.py holds them equal on recorded flights and shows the check catching a missing
normalisation). Only public attributes of SB3's ``QNetwork`` are read (``features_extractor``, ``q_net``,
``observation_space``, ``normalize_images``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:  # SB3 imports torch: keep importing this module cheap
    import torch

__all__ = ["greedy_q_policy", "q_function", "q_values"]


def _prepared(model: Any) -> tuple[Any, tuple[int, ...], bool]:
    from gymnasium import spaces
    from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first

    policy = model.policy
    q_net = policy.q_net
    space = q_net.observation_space
    if not isinstance(space, spaces.Box):
        raise TypeError(f"greedy_q_policy needs a Box observation space, got {type(space).__name__}")
    image = is_image_space(space)
    if image and not is_image_space_channels_first(space):
        raise ValueError("greedy_q_policy needs channel-first images (predict would transpose these)")
    policy.set_training_mode(False)  # what predict does on every call; it never switches back
    return q_net, tuple(space.shape), bool(image and q_net.normalize_images)


def q_values(model: Any, obs: np.ndarray) -> "torch.Tensor":
    """Q(obs, ·) as ``model.predict`` computes it before its argmax: shape (1, n_actions), float32."""
    q_net, shape, scale = _prepared(model)
    return _forward(q_net, shape, scale, obs)


def _forward(q_net: Any, shape: tuple[int, ...], scale: bool, obs: np.ndarray) -> "torch.Tensor":
    import torch as th

    x = th.as_tensor(np.asarray(obs).reshape((-1, *shape)), device=q_net.device)
    with th.no_grad():
        x = x.float()
        if scale:  # SB3's preprocess_obs for an image Box
            x = x / 255.0
        return q_net.q_net(q_net.features_extractor(x))


def greedy_q_policy(model: Any) -> Callable[[np.ndarray], int]:
    """``obs -> int(model.predict(obs, deterministic=True)[0])`` for a DQN, the bookkeeping done once.

    Args:
        model: a Stable-Baselines3 ``DQN`` (its policy is put in eval mode, as ``predict`` does).

    Returns:
        A function of one observation (the env's shape and dtype) returning the greedy action index.
    """
    q_net, shape, scale = _prepared(model)
    return lambda obs: int(_forward(q_net, shape, scale, obs).argmax(dim=1)[0])


def q_function(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> Q(obs, ·)`` as a float array of shape (n_actions,), the bookkeeping done once (:func:`q_values`)."""
    q_net, shape, scale = _prepared(model)
    return lambda obs: _forward(q_net, shape, scale, obs)[0].numpy()
