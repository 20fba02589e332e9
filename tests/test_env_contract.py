"""The env contract (issue 8, item 6), checked for every env registered under ``navlab/``.

The ids are read from ``gymnasium.registry`` after importing every module of ``navlab.envs``, so an
env another chapter registers later is checked without editing this file. For each id:

* ``import navlab.envs`` alone registers it (checked in a fresh interpreter);
* ``gymnasium.make(id, render_mode="rgb_array")`` works and Gymnasium's ``check_env`` passes,
  render check included, without a warning;
* ``render()`` before ``reset()`` returns a frame or raises an error that says to call ``reset()``;
* ``step()`` rejects a NaN, an out-of-space and a wrong-shape action with a ``ValueError``, and
  the env still steps afterwards;
* the fuzz test: 10 000 random actions from the action space (every id gets the full 10 000 steps),
  every observation finite and inside the observation space, every reward finite. It runs the
  registered default arguments, which for the kit's own envs are the cheap configurations (the
  USV ids use direct thruster commands, not the SLSQP allocation, and no wind and waves; those run
  in tests/test_ch04_env.py). An env class whose default is slow may name a cheaper configuration
  for this test in a class attribute ``contract_fuzz_kwargs`` (a dict of keyword arguments for
  ``gymnasium.make``; fewer steps are not an option);
* its parameters (:func:`navlab.envs.env_params`) are JSON-able and the same for two instances.

The chapter envs' own parameter checks (``params()`` covering every config field, the shipped
pretrained records still matching) are at the end.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import pkgutil
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import navlab.envs
from navlab.envs import env_params


def _import_all_env_modules() -> None:
    for info in pkgutil.walk_packages(navlab.envs.__path__, "navlab.envs."):
        importlib.import_module(info.name)


_import_all_env_modules()
IDS = sorted(k for k in gym.registry if k.startswith("navlab/"))
FUZZ_STEPS = 10_000

#: Contract violations found in envs this file's author does not own, reported to the lead
#: (issue 8). Each is a strict xfail: once the env is fixed the test passes, the xfail turns into
#: a failure, and the entry must be deleted. (test name, env id) -> what is wrong.
KNOWN_VIOLATIONS: dict[tuple[str, str], str] = {
}


def _ids(test: str) -> list:
    """``IDS`` with a strict xfail on the ids listed in :data:`KNOWN_VIOLATIONS` for ``test``."""
    return [pytest.param(i, marks=pytest.mark.xfail(strict=True, reason=KNOWN_VIOLATIONS[(test, i)]))
            if (test, i) in KNOWN_VIOLATIONS else i for i in IDS]


def _fuzz_kwargs(env_id: str) -> dict:
    from gymnasium.envs.registration import load_env_creator

    entry = gym.spec(env_id).entry_point
    creator = load_env_creator(entry) if isinstance(entry, str) else entry
    return dict(getattr(creator, "contract_fuzz_kwargs", {}) or {})


def test_the_kit_s_own_envs_are_registered():
    assert set(navlab.envs.NAVLAB_ENV_IDS) <= set(IDS)
    assert {"navlab/GridWorld-v0", "navlab/ConnectivityCity-v0", "navlab/USV-CA1-v0"} <= set(IDS)


def test_import_navlab_envs_registers_every_env():
    code = ("import gymnasium as gym, navlab.envs; "
            "print('\\n'.join(sorted(k for k in gym.registry if k.startswith('navlab/'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1]).stdout.split()
    missing = sorted(set(IDS) - set(out))
    assert not missing, (f"{missing} register only when their module is imported; import it in "
                         f"src/navlab/envs/__init__.py so that `import navlab.envs` registers it")


def _make(env_id: str, **kwargs):
    return gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", _ids("check_env"))
def test_make_and_check_env(env_id):
    env = _make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    messages = [str(w.message) for w in caught if "gymnasium" in (w.filename or "") or "WARN" in str(w.message)]
    assert not messages, f"check_env warned for {env_id}: {messages}"
    env.close()


@pytest.mark.parametrize("env_id", _ids("render_before_reset"))
def test_render_before_reset_works_or_says_why(env_id):
    env = _make(env_id, render_mode="rgb_array").unwrapped  # unwrapped: bypass OrderEnforcing
    try:
        frame = env.render()
    except Exception as err:  # noqa: BLE001 - any error type, as long as it says why
        assert "reset" in str(err), f"{env_id}: render() before reset() raised an unclear error: {err!r}"
        return
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8


def _bad_actions(space: spaces.Space) -> list[tuple[str, object]]:
    """A NaN, an out-of-space and a wrong-shape action for ``space``."""
    if isinstance(space, spaces.Discrete):
        top = int(space.start + space.n)
        return [("nan", float("nan")), ("above the range", top), ("below the range", int(space.start) - 1),
                ("a float", float(space.start) + 0.5), ("wrong shape", np.array([int(space.start)] * 2))]
    if isinstance(space, spaces.Box):
        mid = np.zeros(space.shape)
        finite_low = np.where(np.isfinite(space.low), space.low, -1.0)
        finite_high = np.where(np.isfinite(space.high), space.high, 1.0)
        mid = ((finite_low + finite_high) / 2).astype(space.dtype)
        nan = mid.copy().astype(float)
        nan.flat[0] = np.nan
        out = [("nan", nan), ("wrong shape", np.append(mid, mid.flat[0]))]
        if np.isfinite(space.high.flat[0]):
            high = mid.copy().astype(float)
            high.flat[0] = float(space.high.flat[0]) + 1.0 + abs(float(space.high.flat[0]))
            out.append(("above the range", high))
        if np.isfinite(space.low.flat[0]):
            low = mid.copy().astype(float)
            low.flat[0] = float(space.low.flat[0]) - 1.0 - abs(float(space.low.flat[0]))
            out.append(("below the range", low))
        return out
    pytest.skip(f"no bad-action cases written for {type(space).__name__} action spaces")


@pytest.mark.parametrize("env_id", _ids("bad_actions"))
def test_step_rejects_nan_out_of_space_and_wrong_shape_actions(env_id):
    env = _make(env_id).unwrapped
    env.reset(seed=0)
    env.action_space.seed(0)
    for what, action in _bad_actions(env.action_space):
        with pytest.raises(ValueError, match="action"):
            env.step(action)
            pytest.fail(f"{env_id}: step() accepted {what} action {action!r}")
    obs, reward, *_ = env.step(env.action_space.sample())  # the env is still usable
    assert env.observation_space.contains(obs) and math.isfinite(reward)


def _finite(obs) -> bool:
    if isinstance(obs, dict):
        return all(_finite(v) for v in obs.values())
    if isinstance(obs, tuple):
        return all(_finite(v) for v in obs)
    arr = np.asarray(obs)
    return not np.issubdtype(arr.dtype, np.floating) or bool(np.all(np.isfinite(arr)))


@pytest.mark.slow
@pytest.mark.parametrize("env_id", _ids("fuzz"))
def test_fuzz_random_actions(env_id):
    env = _make(env_id, **_fuzz_kwargs(env_id))
    env.action_space.seed(123)
    obs, _ = env.reset(seed=123)
    assert env.observation_space.contains(obs) and _finite(obs)
    episodes = 0
    for t in range(FUZZ_STEPS):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert _finite(obs), f"{env_id}: non-finite observation at step {t}: {obs}"
        assert env.observation_space.contains(obs), f"{env_id}: observation outside its space at step {t}: {obs}"
        assert isinstance(terminated, (bool, np.bool_)) and isinstance(truncated, (bool, np.bool_))
        assert math.isfinite(float(reward)), f"{env_id}: reward {reward} at step {t}"
        if terminated or truncated:
            episodes += 1
            obs, _ = env.reset()
            assert env.observation_space.contains(obs) and _finite(obs)
    assert episodes >= 1, f"{env_id}: no episode ended in {FUZZ_STEPS} random steps"


def _jsonable(value):
    return json.loads(json.dumps(value, default=lambda o: o.item() if isinstance(o, np.generic) else o.tolist()))


@pytest.mark.parametrize("env_id", _ids("params"))
def test_params_are_jsonable_and_reproducible(env_id):
    a, b = _make(env_id).unwrapped, _make(env_id).unwrapped
    pa = env_params(a)
    assert isinstance(pa, dict) and pa
    assert _jsonable(pa) == _jsonable(env_params(b))


def test_env_params_rejects_an_env_without_parameters():
    class Bare(gym.Env):
        observation_space = spaces.Discrete(2)
        action_space = spaces.Discrete(2)

    with pytest.raises(TypeError, match="params"):
        env_params(Bare())


def test_register_refuses_ids_outside_navlab():
    with pytest.raises(ValueError, match="navlab/"):
        navlab.envs.register("Other-v0", "navlab.envs.gridworld:GridWorld")


# --------------------------------------------------------------------------- params() coverage
def _field_names(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_gridworld_params_cover_every_reward_field():
    from navlab.envs import GridRewards, GridWorld

    p = GridWorld().params()
    assert set(p["rewards"]) == _field_names(GridRewards)
    assert set(p) == {"rows", "rewards", "max_steps"}


def test_city_params_cover_every_config_and_scene_field():
    from navlab.envs.connectivity_city import CityConfig, ConnectivityCity
    from navlab.envs.radio import BaseStation, Building, RadioParams, Scene

    p = ConnectivityCity().params()
    assert set(p["config"]) == _field_names(CityConfig)
    assert set(p["scene"]) == _field_names(Scene)
    assert set(p["scene"]["radio"]) == _field_names(RadioParams)
    assert all(len(b) == len(_field_names(Building)) for b in p["scene"]["buildings"])
    assert all(len(s) == len(_field_names(BaseStation)) for s in p["scene"]["base_stations"])


def test_usv_params_cover_every_field():
    from navlab.envs.usv import AllocationParams, DisturbanceParams, RewardConfig, ScenarioConfig, USVParams
    from navlab.envs.usv.env import AS_DICT_RENAMED, HullParams

    d = USVParams(disturbance=True).as_dict()
    recorded = {AS_DICT_RENAMED.get(name, name) for name in _field_names(USVParams)}
    assert set(d) == recorded | {"scenario_config"}
    assert set(d["reward"]) == _field_names(RewardConfig)
    assert set(d["hull"]) == _field_names(HullParams)
    assert set(d["thrust"]) == _field_names(AllocationParams)
    assert set(d["disturbance_params"]) == _field_names(DisturbanceParams)
    assert set(d["scenario_config"]) == _field_names(ScenarioConfig)
    assert USVParams(disturbance=False).as_dict()["disturbance_params"] is None  # not in force
    assert env_params(navlab.envs.USVEnv(USVParams(scenario="CA2"))) == USVParams(scenario="CA2").as_dict()


def test_a_new_config_field_cannot_escape_the_record():
    """Add a field to each config (a subclass stands for an edit of the class): it shows up."""
    from navlab.envs.connectivity_city import CityConfig, ConnectivityCity
    from navlab.envs.usv import USVParams

    @dataclasses.dataclass(frozen=True)
    class CityConfigPlus(CityConfig):
        wind_gust: float = 3.0

    @dataclasses.dataclass(frozen=True)
    class USVParamsPlus(USVParams):
        current_speed: float = 0.4

    assert ConnectivityCity(config=CityConfigPlus()).params()["config"]["wind_gust"] == 3.0
    assert USVParamsPlus().as_dict()["current_speed"] == 0.4


# --------------------------------------------------------------------------- shipped pretrained agents
def _records(chapter: str) -> list[tuple[Path, dict]]:
    from navlab.paths import data_path

    # agent records only: ch04's evaluation cache (evaluation_<n>episodes.json) lives beside them
    return [(p, json.loads(p.read_text())["env_params"]) for p in sorted(Path(data_path("pretrained", chapter)).glob("*.json"))
            if not p.name.startswith("evaluation_")]


def test_shipped_ch03_records_match_the_current_params():
    from navlab.envs.connectivity_city import ConnectivityCity
    from navlab.pretrained import diff_params

    records = _records("ch03")
    assert records, "no shipped ch03 agents found"
    for path, rec in records:
        env = ConnectivityCity(rec["action_mode"], omega=(rec["config"]["omega1"], rec["config"]["omega2"]))
        assert diff_params(rec, _jsonable(env.params())) == [], path.name


def test_shipped_ch04_records_match_the_current_params():
    from navlab.envs.usv import RewardConfig, USVParams
    from navlab.pretrained import diff_params

    records = _records("ch04")
    assert records, "no shipped ch04 agents found"
    for path, rec in records:
        params = USVParams(scenario=rec["scenario"], reward=RewardConfig(**rec["reward"]),
                           allocation=rec["allocation"], disturbance=rec["disturbance"])
        assert diff_params(rec, _jsonable(params.as_dict())) == [], path.name
