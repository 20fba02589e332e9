"""Lightweight simulators, one per study, all with the Gymnasium API.

Importing ``navlab.envs`` registers every env with Gymnasium under ``navlab/``::

    import gymnasium as gym
    import navlab.envs  # noqa: F401  (registers the ids below)

    env = gym.make("navlab/GridWorld-v0", map_name="environment_1", render_mode="rgb_array")

=======================================  =====================================================
id                                       env (default arguments; others as keywords)
=======================================  =====================================================
``navlab/GridWorld-v0``                  :class:`GridWorld` (``map_name="cliff_world"``)
``navlab/ConnectivityCity-v0``           :class:`ConnectivityCity` (``action_mode="discrete"``)
``navlab/ConnectivityCityContinuous-v0`` :class:`ConnectivityCity` (``action_mode="continuous"``)
``navlab/USV-CA1-v0`` (``-CA2-``, ``-CA3-``)  :class:`USVEnv` (``scenario="CA1"`` ...)
=======================================  =====================================================

Each env truncates its own episodes (no ``TimeLimit`` wrapper is added). A new env registers
itself in its own module with :func:`register` and adds its import at the end of this file, so that
``import navlab.envs`` registers it and the shared contract test (``tests/test_env_contract.py``)
checks it: ``check_env`` through ``gymnasium.make`` (render modes included), ``render()`` before
``reset()`` works or says to call ``reset()``, ``step()`` raises ``ValueError`` on a NaN,
out-of-space or wrong-shape action, 10 000 random steps stay finite and inside the observation
space, and the parameters are JSON-able. An env whose default configuration is too slow for 10 000
steps in CI names a cheaper one in a class attribute ``contract_fuzz_kwargs`` (keyword arguments
for ``gymnasium.make``). Configs are validated on construction with the helpers of
:mod:`navlab.envs._validate` (each error names the field).

:func:`env_params` gives, for any of the kit's envs, the JSON-able parameters recorded with
pretrained agents (``env.params()`` where that is a method, the ``as_dict()`` of the config
dataclass where ``env.params`` is one).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym

from navlab.envs.connectivity_city import ConnectivityCity
from navlab.envs.gridworld import GridRewards, GridWorld, MapError
from navlab.envs.usv import USVEnv, USVParams

__all__ = ["ConnectivityCity", "GridRewards", "GridWorld", "MapError", "USVEnv", "USVParams",
           "NAVLAB_ENV_IDS", "env_params", "register"]

#: The ids this module registers: id -> (entry point, default keyword arguments).
NAVLAB_ENV_IDS: dict[str, tuple[str, dict[str, Any]]] = {
    "navlab/GridWorld-v0": ("navlab.envs.gridworld:GridWorld", {}),
    "navlab/ConnectivityCity-v0": ("navlab.envs.connectivity_city:ConnectivityCity", {"action_mode": "discrete"}),
    "navlab/ConnectivityCityContinuous-v0": ("navlab.envs.connectivity_city:ConnectivityCity",
                                             {"action_mode": "continuous"}),
    "navlab/USV-CA1-v0": ("navlab.envs.usv.env:USVEnv", {"scenario": "CA1"}),
    "navlab/USV-CA2-v0": ("navlab.envs.usv.env:USVEnv", {"scenario": "CA2"}),
    "navlab/USV-CA3-v0": ("navlab.envs.usv.env:USVEnv", {"scenario": "CA3"}),
}


def register(env_id: str, entry_point: str, kwargs: dict[str, Any] | None = None) -> None:
    """Register ``env_id`` (must start with ``navlab/``) once; a second call is a no-op.

    No ``TimeLimit`` is added (``max_episode_steps=None``): the kit's envs truncate themselves.
    """
    if not env_id.startswith("navlab/"):
        raise ValueError(f"navlab env ids start with 'navlab/', got {env_id!r}")
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs or {}), max_episode_steps=None)


def env_params(env: Any) -> dict[str, Any]:
    """The parameters that define ``env``'s task (JSON-able values; for pretrained records).

    ``env`` may be wrapped. Uses ``env.params()`` when ``params`` is a method (GridWorld,
    ConnectivityCity) and ``env.params.as_dict()`` (or ``dataclasses.asdict``) when ``params`` is
    the env's config dataclass (USVEnv).
    """
    base = getattr(env, "unwrapped", env)
    params = getattr(base, "params", None)
    if params is None:
        raise TypeError(f"{type(base).__name__} has no params: every navlab env exposes its parameters")
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        return params.as_dict() if hasattr(params, "as_dict") else dataclasses.asdict(params)
    if callable(params):
        return params()
    raise TypeError(f"{type(base).__name__}.params is neither a method nor a config dataclass")


for _id, (_entry, _kwargs) in NAVLAB_ENV_IDS.items():
    register(_id, _entry, _kwargs)

# Envs that register themselves in their own modules; importing them here makes
# ``import navlab.envs`` register every navlab env (tests/test_env_contract.py checks it).
from navlab.envs import aero as _aero  # noqa: E402,F401  (navlab/AeroForest-v0)
from navlab.envs.aero import ch06 as _aero_ch06  # noqa: E402,F401  (navlab/SaferSACNav-v0)
from navlab.envs import servo as _servo  # noqa: E402,F401  (navlab/RLIBVS-v0)
