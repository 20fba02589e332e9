"""Chapter 06's paper-scale runs train in checkpointed chunks: a chunked run equals one learn() per stage, and
a killed run resumes from its last checkpoint (model, replay buffer, histories)."""

import dataclasses
import json

import numpy as np
import pytest

from navlab.agents.safersac.fper import FPERReplayBuffer
from navlab.agents.sb3 import callbacks
from navlab.experiments import ch06, ch06_train

TINY = dataclasses.replace(ch06.CONFIG.smoke, stage_steps=(40, 20, 20), random_steps=20, max_steps=30,
                           net_arch=(16,), batch_size=16, buffer_size=800, eval_episodes=1)


def _weights(model):
    return {k: v.numpy().copy() for k, v in model.policy.state_dict().items()}


@pytest.mark.parametrize("name", ["sac", "td3", "safersac"])
def test_chunked_training_equals_one_learn_call_per_stage(tmp_path, name):
    m1, e1 = ch06.train_agent(name, 0, TINY)
    m2, e2 = ch06.train_agent(name, 0, TINY, run_dir=tmp_path, chunk=15)
    w1, w2 = _weights(m1), _weights(m2)
    assert all(np.array_equal(w1[k], w2[k]) for k in w1)
    assert e1["stage_start"] == e2["stage_start"] == [0, 40, 60]
    assert e1["actor_loss_updates"] == e2["actor_loss_updates"]
    assert e1["actor_loss_roughness"] == e2["actor_loss_roughness"]
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["steps_done"] == 80 and state["resumed_at"] == []
    assert not (tmp_path / "latest_replay.pkl").exists()  # deleted once the run is complete


def test_a_killed_run_resumes_from_its_last_chunk(tmp_path, monkeypatch):
    calls = {"n": 0}

    class Dies(callbacks.LossRecorder):
        def _on_training_start(self):
            calls["n"] += 1
            if calls["n"] == 3:  # the third chunk (steps 30-40) never finishes
                raise KeyboardInterrupt

    monkeypatch.setattr(ch06_train, "LossRecorder", Dies)
    with pytest.raises(KeyboardInterrupt):
        ch06.train_agent("safersac", 0, TINY, run_dir=tmp_path, chunk=15)
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["steps_done"] == 30 and (tmp_path / "latest_replay.pkl").exists()
    monkeypatch.setattr(ch06_train, "LossRecorder", callbacks.LossRecorder)
    model, extra = ch06.train_agent("safersac", 0, TINY, run_dir=tmp_path, chunk=15)
    assert model.num_timesteps == 80 and extra["resumed_at"] == [30]
    assert extra["stage_start"] == [0, 40, 60]
    assert model.learning_starts == 60 + TINY.random_steps  # the last stage's warm-up
    assert isinstance(model.replay_buffer, FPERReplayBuffer)
    assert extra["buffer_sizes"]["main"] == 80  # the 30 steps before the kill and the 50 after


def test_a_run_folder_of_another_agent_is_refused(tmp_path):
    ch06.train_agent("sac", 0, TINY, run_dir=tmp_path, chunk=40)
    with pytest.raises(ValueError, match="another agent"):
        ch06.train_agent("td3", 0, TINY, run_dir=tmp_path, chunk=40)
    # the identity a run folder checks is the recorded config: a config of other sizes is refused too
    with pytest.raises(ValueError, match=r"differ: config\)"):
        ch06.train_agent("sac", 0, dataclasses.replace(TINY, batch_size=8), run_dir=tmp_path, chunk=40)


def test_fper_buffer_pickles_once_and_keeps_its_views(tmp_path):
    import pickle

    model, _ = ch06.train_agent("safersac", 0, TINY)
    buf = model.replay_buffer
    back = pickle.loads(pickle.dumps(buf))
    assert np.shares_memory(back.stores[0].a["obs"], back.observations)
    for key in buf.stores[0].a:
        assert np.array_equal(back.stores[0].a[key], buf.stores[0].a[key])
    assert back.buffer_sizes() == buf.buffer_sizes()
    assert len(pickle.dumps(buf)) < 1.6 * buf.observations.nbytes * 2 + 1e6  # main arrays written once


def test_full_agents_are_named_apart_from_the_quick_set():
    assert ch06.file_name("safersac", 0, "quick") == "safersac_s0"
    assert ch06.file_name("safersac", 0, "full") == "safersac_full_s0"
    assert ch06.agent_key("safersac_full_s0") == ch06.agent_key("safersac_s0") == "safersac"
    assert ch06.agent_key("safersac_theta5_full_s2") == "safersac_theta5"
