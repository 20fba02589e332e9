"""Chapter 02's full DQN trains in checkpointed chunks: a chunked run equals one learn() call (ε decays over the
whole run), a killed run resumes, and the full agents are named apart from the quick set."""

import json

import numpy as np
import pytest

from navlab.agents.sb3.checkpoint import RunProgressSchedule
from navlab.experiments import ch02, ch02_train

SMOKE = ch02.CONFIG.smoke


def _same(m1, m2):
    a, b = m1.policy.state_dict(), m2.policy.state_dict()
    return all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)


def test_chunked_training_equals_one_learn_call(tmp_path):
    m1, e1 = ch02.train_agent(SMOKE, 0)
    m2, e2 = ch02.train_agent(SMOKE, 0, run_dir=tmp_path, chunk=30)  # ε decays over the first 90 steps
    assert _same(m1, m2)
    assert e1["history"] == e2["history"]
    assert e1["validation_mean_distance_m"] == e2["validation_mean_distance_m"]
    assert json.loads((tmp_path / "state.json").read_text())["steps_done"] == 300
    assert not (tmp_path / "latest_replay.pkl").exists()


def test_without_the_run_schedule_a_chunked_run_would_restart_epsilon():
    base = lambda p: 0.05 + (1.0 - 0.05) * max(0.0, (p - 0.7) / 0.3)  # noqa: E731  ε over the first 30 %
    # the third of ten chunks starts at 20 % of the run: ε is part-way down, not back at 1
    s = RunProgressSchedule(base, start=20, length=10, total=100)
    assert s(1.0) == pytest.approx(base(0.8)) and s(1.0) < 1.0
    assert s(0.0) == pytest.approx(base(0.7))
    assert RunProgressSchedule(s, 0, 100, 100)(0.5) == pytest.approx(base(0.5))  # never wrapped twice
    with pytest.raises(ValueError):
        RunProgressSchedule(base, start=5, length=0, total=10)


def test_a_killed_run_resumes(tmp_path, monkeypatch):
    real = ch02_train.history_callback
    calls = {"n": 0}

    def dies(*a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(ch02_train, "history_callback", dies)
    with pytest.raises(KeyboardInterrupt):
        ch02.train_agent(SMOKE, 0, run_dir=tmp_path, chunk=100)
    assert json.loads((tmp_path / "state.json").read_text())["steps_done"] == 200
    monkeypatch.setattr(ch02_train, "history_callback", real)
    model, extra = ch02.train_agent(SMOKE, 0, run_dir=tmp_path, chunk=100)
    assert model.num_timesteps == 300 and extra["resumed_at"] == [200]


def test_full_agents_are_named_apart():
    assert ch02.dqn_name(0, "quick") == ch02.dqn_name(0, "smoke") == "dqn_seed0"
    assert ch02.dqn_name(1, "full") == "dqn_full_seed1"


def test_chunking_comes_from_the_config(tmp_path, monkeypatch):
    """checkpoint_every is a field of the config (full: 20 000), so a config turns chunking on by itself; the
    run then checkpoints into train_run_dir (here under $NAVLAB_CH02_RUNS)."""
    import dataclasses

    assert ch02.CONFIG.full.checkpoint_every == 20_000 and ch02.CONFIG.quick.checkpoint_every is None
    monkeypatch.setenv("NAVLAB_CH02_RUNS", str(tmp_path))
    cfg = dataclasses.replace(SMOKE, timesteps=200, keep_at=200, checkpoint_every=100)
    model, extra = ch02.train_agent(cfg, 0)
    state = json.loads((tmp_path / "dqn_seed0" / "state.json").read_text())
    assert state["steps_done"] == 200 and state["budget"] == "smoke" and extra["checkpoint_every"] == 100
    assert extra["timesteps"] == 200 and [len(c) for c in state["chunk_wall"]] == [2, 2]
    with pytest.raises(TypeError, match="Ch02Config"):
        ch02.train_agent("smoke", 0)  # leaf functions take the config object, not a budget name
