"""The pretrained store: user vs shipped sets, the budget guard, the parameter check, get-or-train."""

import json

import gymnasium as gym
import pytest
from stable_baselines3 import A2C

from navlab import pretrained as P
from navlab.pretrained import (PretrainedBudgetError, PretrainedMismatchError, diff_params, find_pretrained,
                               get_or_train, list_pretrained, load_pretrained, save_pretrained)

PARAMS = {"name": "CartPole-v1", "limits": [1, 2], "nested": {"w": 0.5}}


@pytest.fixture
def shipped_root(tmp_path, monkeypatch):
    """A temporary data/ folder, so these tests never touch the kit's shipped agents."""
    data = tmp_path / "data"
    (data / "pretrained").mkdir(parents=True)
    monkeypatch.setenv("NAVLAB_DATA", str(data))
    return data / "pretrained"


def _model():
    return A2C("MlpPolicy", gym.make("CartPole-v1"), n_steps=8, seed=0, device="cpu")


def test_save_writes_user_folder_by_default_and_loads(shipped_root):
    path = save_pretrained(_model(), "chX", "agent", command="navlab train chX", seed=3, budget="smoke",
                           env_params=PARAMS)
    assert path.parent == P.user_dir("chX") and path.exists() and path.with_suffix(".json").exists()
    assert not list(shipped_root.rglob("*.zip"))
    assert not list(path.parent.glob("*.tmp")) and not list(path.parent.glob(".*"))
    rec = find_pretrained("chX", "agent")
    assert (rec.seed, rec.budget, rec.algorithm, rec.source) == (3, "smoke", "A2C", "user")
    assert rec.algorithm_path == "stable_baselines3.a2c.a2c:A2C"
    env = gym.make("CartPole-v1")
    loaded = load_pretrained("chX", "agent", PARAMS)
    action, _ = loaded.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)
    changed = {"name": "CartPole-v1", "limits": [1, 3], "nested": {"w": 0.5}}
    with pytest.raises(PretrainedMismatchError) as err:
        load_pretrained("chX", "agent", changed)
    assert "limits" in str(err.value) and "navlab train chX" in str(err.value)
    json.loads(path.with_suffix(".json").read_text())


def test_user_agents_hide_shipped_ones_and_describe_says_which(shipped_root):
    save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="quick", env_params=PARAMS, ship=True)
    save_pretrained(_model(), "chX", "b", command="c", seed=0, budget="quick", env_params=PARAMS, ship=True)
    assert [r.source for r in list_pretrained("chX")] == ["shipped", "shipped"]
    save_pretrained(_model(), "chX", "a", command="c", seed=1, budget="smoke", env_params=PARAMS)
    recs = {r.name: r for r in list_pretrained("chX")}
    assert recs["a"].source == "user" and recs["a"].seed == 1 and recs["b"].source == "shipped"
    assert find_pretrained("chX", "a", source="shipped").seed == 0
    line = P.describe_set("chX")
    assert "1 user-trained" in line and "1 shipped" in line
    assert "no pretrained agents" in P.describe_set("chY")


def test_a_smaller_budget_never_replaces_a_larger_one(shipped_root):
    save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="quick", env_params=PARAMS, ship=True)
    with pytest.raises(PretrainedBudgetError, match="quick"):
        save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="smoke", env_params=PARAMS, ship=True)
    assert find_pretrained("chX", "a").budget == "quick"
    save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="full", env_params=PARAMS, ship=True)
    save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="smoke", env_params=PARAMS, ship=True, force=True)
    assert find_pretrained("chX", "a").budget == "smoke"


def test_get_or_train_trains_once_then_loads(shipped_root):
    calls = []

    def train_fn():
        calls.append(1)
        return _model(), {"note": "trained"}

    m1, r1 = get_or_train("chX", "g", env_params=PARAMS, train_fn=train_fn, budget="smoke", seed=0, command="c")
    m2, r2 = get_or_train("chX", "g", env_params=PARAMS, train_fn=train_fn, budget="smoke", seed=0, command="c")
    assert calls == [1] and r2.extra == {"note": "trained"} and r2.source == "user"
    # a larger budget than the stored one, or other env parameters, trains again
    get_or_train("chX", "g", env_params=PARAMS, train_fn=train_fn, budget="quick", seed=0, command="c")
    get_or_train("chX", "g", env_params={**PARAMS, "limits": [0, 0]}, train_fn=train_fn, budget="quick", seed=0,
                 command="c", retrain=True)
    assert len(calls) == 3


def test_bad_names_and_budgets(shipped_root):
    with pytest.raises(ValueError, match="letters"):
        P.agent_name("a b")
    with pytest.raises(ValueError, match="budget"):
        save_pretrained(_model(), "chX", "a", command="c", seed=0, budget="huge", env_params=PARAMS)
    with pytest.raises(FileNotFoundError, match="navlab train chX"):
        load_pretrained("chX", "nope", PARAMS)


def test_diff_params_names_each_difference():
    diffs = diff_params({"a": 1, "b": {"c": 2}, "d": 0}, {"a": 1, "b": {"c": 3}, "e": 0})
    assert any(d.startswith("b.c") for d in diffs)
    assert any(d.startswith("d:") for d in diffs) and any(d.startswith("e:") for d in diffs)


def test_cli_train_needs_ship_to_touch_the_kit_agents(capsys):
    """`navlab train ch03 --budget smoke` (the old accident) leaves the shipped quick agents alone."""
    from navlab.cli import main

    def snapshot():
        return {p.name: p.stat().st_mtime_ns for p in P.shipped_dir("ch03").glob("*")}

    before = snapshot()
    assert before and main(["train", "ch03", "--budget", "smoke", "--seed", "0", "--no-progress"]) == 0
    assert snapshot() == before
    assert len(list(P.user_dir("ch03").glob("*.zip"))) == 6
