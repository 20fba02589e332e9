import json

import gymnasium as gym
import pytest
from stable_baselines3 import A2C

from navlab.pretrained import PretrainedMismatchError, diff_params, load_pretrained, read_record, save_pretrained


def test_save_load_and_mismatch(tmp_path):
    env = gym.make("CartPole-v1")
    model = A2C("MlpPolicy", env, n_steps=8, seed=0, device="cpu")
    params = {"name": "CartPole-v1", "limits": [1, 2], "nested": {"w": 0.5}}
    path = save_pretrained(model, tmp_path / "agent", command="navlab train x", seed=3, budget="smoke",
                           env_params=params)
    assert path.exists() and path.with_suffix(".json").exists()
    assert not list(tmp_path.glob("*.tmp"))
    rec = read_record(path)
    assert rec.seed == 3 and rec.budget == "smoke" and rec.algorithm == "A2C"
    loaded = load_pretrained(path, params)
    action, _ = loaded.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)
    changed = {"name": "CartPole-v1", "limits": [1, 3], "nested": {"w": 0.5}}
    with pytest.raises(PretrainedMismatchError) as err:
        load_pretrained(path, changed)
    assert "limits" in str(err.value) and "navlab train x" in str(err.value)
    json.loads(path.with_suffix(".json").read_text())


def test_diff_params_names_each_difference():
    diffs = diff_params({"a": 1, "b": {"c": 2}, "d": 0}, {"a": 1, "b": {"c": 3}, "e": 0})
    assert any(d.startswith("b.c") for d in diffs)
    assert any(d.startswith("d:") for d in diffs) and any(d.startswith("e:") for d in diffs)
