"""Pretrained ch04 agents: the shipped set and its records, load + brief evaluation, mismatch error,
the evaluation cache (hit, miss on any change, never a stale or corrupt entry), training and resuming."""

import json

import numpy as np
import pandas as pd
import pytest

from navlab.envs.usv import grid_names
from navlab.experiments import ch04, ch04_eval
from navlab.pretrained import PretrainedMismatchError, list_pretrained, load_pretrained

RECORDS = list_pretrained("ch04", source="shipped")


def test_shipped_set_is_the_reproduction_plans_quick_and_full_agents():
    """Every shipped agent is an agent of the reproduction plan at quick or at full (or Exercise 3's),
    trained with SB3's PPO defaults (or the named tuned sensitivity) on the force/moment action, with
    a curve; the full ones are named apart and recorded at full."""
    names = {r.name for r in RECORDS}
    plan = {n for b in ("quick", "full") for j in ch04.training_plan([0], replicates=[1, 2], budget=b) for n in j.names()}
    plan.add(ch04.custom_agent_name(ch04.exercise_reward(), "CA1", 0))
    assert names and names <= plan, f"not in the plan: {sorted(names - plan)}"
    # at least the CA1 grid of the primary seed and its D2 agent (what the chapter's claims need first)
    must = {ch04.agent_file_name("CA1", a, 0) for a in grid_names()} | {"CA1_C_2_1_D2_s0"}
    assert must <= names, f"missing: {sorted(must - names)}"
    total = sum(r.path.stat().st_size + r.path.with_suffix(".json").stat().st_size for r in RECORDS)
    assert total < 25e6  # 57 quick + up to 57 full agents of ~0.17 MB, and their records
    for r in RECORDS:
        b = "full" if "_full_s" in r.name else "quick"
        assert r.budget == b and r.command.startswith(f"navlab train ch04 --budget {b}"), r.name
        assert r.env_params["allocation"] == "qp", r.name
        ppo = r.extra["ppo"]
        assert ppo["name"] in ch04.PPO_SETTINGS and ppo["n_steps"] == ch04.PPO_SETTINGS[ppo["name"]].n_steps
        assert ("_tuned_" in r.name) == (ppo["name"] == "tuned")
        if "_C_" in r.name:
            hist = r.extra["eval_history"]
            assert len(hist) >= 5 and all(0 <= h[1] <= 1 for h in hist), r.name
            assert hist[-1][0] == r.extra["train_steps"] or "_D2_" in r.name


@pytest.mark.parametrize("record", RECORDS, ids=[r.name for r in RECORDS])
def test_load_and_briefly_evaluate(record):
    scenario, reward, disturbed = ch04._record_task(record)
    from navlab.pretrained import load_record_model

    model = load_record_model(record, ch04.USVParams(scenario=scenario, reward=reward, allocation="qp",
                                                     disturbance=disturbed).as_dict())
    ep = ch04.evaluate(model, scenario, reward, n_episodes=1, disturbance=disturbed)
    assert ep["outcome"].iloc[0] in ("target_reached", "collision", "step_limit", "exited_workspace")
    assert np.isfinite(ep["return"].iloc[0])


def test_mismatched_env_parameters_fail_with_the_difference():
    record = next(r for r in RECORDS if r.name == "CA1_C_1_1_s0")
    params = ch04.env_params("CA1", "C_3_1").as_dict()  # other reward weights
    with pytest.raises(PretrainedMismatchError) as err:
        load_pretrained("ch04", record.name, params)
    msg = str(err.value)
    assert "reward.gamma_oa: recorded 0.1, current 5.0" in msg and "navlab train ch04" in msg
    with pytest.raises(PretrainedMismatchError, match="allocation: recorded 'qp', current 'direct'"):
        load_pretrained("ch04", record.name, ch04.env_params("CA1", "C_1_1", allocation="direct").as_dict())


def test_missing_agent_names_the_command():
    with pytest.raises(FileNotFoundError, match="navlab train ch04"):
        ch04.load_agent("CA1", "C_1_1", 77)


def test_parallel_evaluation_equals_sequential_and_repeats():
    a = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=["C_1_1"], cache="off")
    b = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=["C_1_1"], n_jobs=2, cache="off")
    pd.testing.assert_frame_equal(a, b)
    assert list(a["name"].unique()) == ["C_1_1", "C_2_1_D1", "C_2_1_D2"]
    assert a["variation"].tolist()[:3] == ch04.eval_seeds("CA1", 3)  # the same variations for every agent


def test_shipped_evaluation_cache_equals_a_fresh_evaluation():
    """The cache `navlab train` wrote beside the shipped agents holds what evaluate() computes now, on any CPU:
    the outcomes exactly, the rest within ch04.CACHE_TOLERANCE (measured across float paths; its docstring)."""
    agents = ["C_1_1", "C_3_2", "C_2_2"]
    cached = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=agents, cache="read")
    fresh = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=agents, cache="off")
    assert list(cached["outcome"]) == list(fresh["outcome"])
    diff = ch04.cache_differences(cached, fresh)
    assert ch04.within_cache_tolerance(diff) == [], diff
    data = json.loads(ch04.cache_path("shipped", 3).read_text())
    assert any(k.startswith("CA1_C_1_1_s0|") for k in data)


def test_cache_tolerance_rejects_a_wrong_evaluation():
    """The bound is a check: a cache from another agent, or one episode's outcome changed, fails it."""
    a = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=["C_1_1"], cache="read", with_disturbance=False)
    b = ch04.evaluate_grid("CA1", [0], "smoke", progress=False, agents=["C_3_3"], cache="read", with_disturbance=False)
    assert ch04.within_cache_tolerance(ch04.cache_differences(a, a)) == []
    assert ch04.within_cache_tolerance(ch04.cache_differences(a, b))  # another agent's episodes
    moved = a.copy()
    moved["min_distance"] *= 1.05  # 5 % further from every obstacle: five times the bound
    assert any("min_distance" in v for v in ch04.within_cache_tolerance(ch04.cache_differences(a, moved)))
    flipped = a.copy()
    flipped.loc[0, "outcome"] = "collision" if a.loc[0, "outcome"] != "collision" else "target_reached"
    assert "1 outcome(s) differ" in ch04.within_cache_tolerance(ch04.cache_differences(a, flipped))


@pytest.fixture(scope="module")
def _trained_once(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("user_pretrained")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path))
        paths = ch04.train("smoke", [6], progress=False, command="navlab train ch04 --budget smoke --seed 6",
                           scenarios=["CA2"], agents=["C_1_2"])
    return paths, tmp_path


@pytest.fixture()
def user_agent(_trained_once, monkeypatch):
    """A smoke agent in a temporary user folder (CA2 C_1_2, seed 6), trained once for this module."""
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(_trained_once[1]))
    return _trained_once


def test_train_records_resumes_and_caches(user_agent, monkeypatch):
    from navlab.pretrained import read_record, user_dir

    paths, tmp_path = user_agent
    assert [p.name for p in paths] == ["CA2_C_1_2_s6.zip"]
    assert all(p.parent == user_dir("ch04") for p in paths)  # never into the shipped agents
    rec = read_record(paths[0], "user")
    assert (rec.seed, rec.budget, rec.command) == (6, "smoke", "navlab train ch04 --budget smoke --seed 6")
    assert rec.env_params["reward"]["gamma_oa"] == 0.1 and rec.env_params["scenario"] == "CA2"
    assert rec.extra["ppo"]["name"] == "sb3_defaults" and rec.extra["eval_history"]
    mtime = paths[0].stat().st_mtime_ns
    ch04.train("smoke", [6], progress=False, scenarios=["CA2"], agents=["C_1_2"])
    assert paths[0].stat().st_mtime_ns == mtime  # finished agents are skipped
    # train stored the evaluation: evaluate_grid reads it without evaluating again
    calls = []
    real = ch04_eval._evaluate_row  # evaluate_grid's own module: patching the ch04 facade would not reach it
    monkeypatch.setattr(ch04_eval, "_evaluate_row", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    first = ch04.evaluate_grid("CA2", [6], "smoke", progress=False, agents=["C_1_2"], with_disturbance=False)
    assert calls == [] and len(first) == 3
    # a changed weights file is a miss (the key holds its hash), and the stale entry is replaced
    model = ch04.load_agent("CA2", "C_1_2", 6)
    model.policy.action_net.bias.data += 0.5
    from navlab.pretrained import save_pretrained

    save_pretrained(model, "ch04", rec.name, command=rec.command, seed=6, budget="smoke", env_params=rec.env_params,
                    extra=rec.extra)
    ch04.evaluate_grid("CA2", [6], "smoke", progress=False, agents=["C_1_2"], with_disturbance=False)
    assert calls == ["C_1_2"]
    keys = [k for k in json.loads(ch04.cache_path("user", 3).read_text()) if k.startswith("CA2_C_1_2_s6|")]
    assert len(keys) == 1
    # cache="off" always recomputes; an unknown mode is refused
    ch04.evaluate_grid("CA2", [6], "smoke", progress=False, agents=["C_1_2"], with_disturbance=False, cache="off")
    assert calls == ["C_1_2", "C_1_2"]
    with pytest.raises(ValueError, match="cache"):
        ch04.evaluate_grid("CA2", [6], "smoke", agents=["C_1_2"], cache="maybe")


def test_cache_key_changes_with_episodes_env_and_version(user_agent, monkeypatch):
    from navlab.pretrained import find_pretrained

    _, tmp_path = user_agent
    rec = find_pretrained("ch04", "CA2_C_1_2_s6")
    env = ch04.env_params("CA2", "C_1_2")
    k = ch04.evaluation_key(rec, env, 3)
    assert k != ch04.evaluation_key(rec, env, 4)
    assert k != ch04.evaluation_key(rec, ch04.env_params("CA2", "C_1_2", disturbance=True), 3)
    monkeypatch.setattr(ch04_eval, "EVAL_VERSION", ch04.EVAL_VERSION + 1)  # evaluation_key reads it there
    assert k != ch04.evaluation_key(rec, env, 3)


def test_corrupt_cache_is_recomputed_not_trusted(user_agent, monkeypatch):
    _, tmp_path = user_agent
    path = ch04.cache_path("user", 3)
    path.write_text("{ not json")
    calls = []
    real = ch04_eval._evaluate_row  # evaluate_grid's own module: patching the ch04 facade would not reach it
    monkeypatch.setattr(ch04_eval, "_evaluate_row", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    ep = ch04.evaluate_grid("CA2", [6], "smoke", progress=False, agents=["C_1_2"], with_disturbance=False)
    assert calls == ["C_1_2"] and len(ep) == 3
    assert json.loads(path.read_text())  # rewritten as valid JSON


def test_cache_writes_merge_entries():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "evaluation_3episodes.json"
        ch04._write_cache_entries(p, {"A_s0|model=1|env=a": {"outcome": []}})
        ch04._write_cache_entries(p, {"B_s0|model=7|env=a": {"outcome": []}})
        ch04._write_cache_entries(p, {"A_s0|model=1|env=b": {"outcome": []}})  # same weights, other env: kept
        assert sorted(json.loads(p.read_text())) == ["A_s0|model=1|env=a", "A_s0|model=1|env=b", "B_s0|model=7|env=a"]
        ch04._write_cache_entries(p, {"A_s0|model=2|env=a": {"outcome": []}})  # new weights: the old entries go
        assert sorted(json.loads(p.read_text())) == ["A_s0|model=2|env=a", "B_s0|model=7|env=a"]
