"""The SB3 pieces ch02 relies on, pinned on the SB3 version of constraints.txt: rolled_back (the update
counter, weights, optimizer and logger restored) and ProbeRecorder (the training history)."""

import copy

import numpy as np
import pytest

from navlab.agents.sb3.callbacks import ProbeRecorder
from navlab.agents.sb3.checkpoint import rolled_back
from navlab.experiments import ch02

SMOKE = ch02.CONFIG.smoke


@pytest.fixture(scope="module")
def model():
    m = ch02.build_model(ch02.make_env(SMOKE), SMOKE, 0)
    m.learn(250)
    return m


def _state(m):
    return {k: v.detach().clone().numpy() for k, v in m.policy.state_dict().items()}


def test_rolled_back_undoes_a_gradient_step(model):
    before, n0, logger = _state(model), model._n_updates, model.logger
    opt0 = copy.deepcopy(model.policy.optimizer.state_dict()["state"])  # state_dict() holds the live tensors
    with rolled_back(model):
        model.train(gradient_steps=2, batch_size=16)
        # SB3 2.x counts gradient steps in the private _n_updates: the attribute rolled_back restores
        assert model._n_updates == n0 + 2
        assert any(not np.array_equal(before[k], v) for k, v in _state(model).items())
    assert model._n_updates == n0 and model.logger is logger
    assert all(np.array_equal(before[k], v) for k, v in _state(model).items())
    opt1 = model.policy.optimizer.state_dict()["state"]
    assert opt0.keys() == opt1.keys() and all(
        np.array_equal(opt0[i]["exp_avg"].numpy(), opt1[i]["exp_avg"].numpy()) for i in opt0)


def test_rolled_back_restores_after_an_error(model):
    n0, before = model._n_updates, _state(model)
    with pytest.raises(RuntimeError), rolled_back(model):
        model.train(gradient_steps=1, batch_size=16)
        raise RuntimeError("interrupted")
    assert model._n_updates == n0 and all(np.array_equal(before[k], v) for k, v in _state(model).items())


def test_sb3_loss_on_batch_leaves_the_model_as_it_was(model):
    batch = ch02.replay_batch(model, 32, seed=4)
    n0, before = model._n_updates, _state(model)
    assert ch02.sb3_loss_on_batch(model, batch) == pytest.approx(ch02.td_loss(model, batch)[0], abs=1e-6)
    assert model._n_updates == n0 and all(np.array_equal(before[k], v) for k, v in _state(model).items())


def test_replay_batch_is_fixed_by_its_seed(model):
    a, b, c = (ch02.replay_batch(model, 16, seed=s) for s in (1, 1, 2))
    assert np.array_equal(a.observations.numpy(), b.observations.numpy())
    assert not np.array_equal(a.observations.numpy(), c.observations.numpy())


def test_probe_recorder_probes_and_keeps_weights():
    m = ch02.build_model(ch02.make_env(SMOKE), SMOKE, 1)
    seen = []

    def probe(model, t):
        seen.append(t)
        return (float(t), 1.0)
    cb = ProbeRecorder(probe, every=50, keep_at=150, restore=True)
    m.learn(200, callback=cb)
    # probed at multiples of 50 once the buffer holds more than learning_starts (100) transitions
    assert [h[0] for h in cb.history] == seen == [150, 200] and cb.history[0] == (150, 150.0, 1.0)
    kept = cb.kept
    assert kept is not None
    now = m.policy.state_dict()
    assert all(np.array_equal(kept[k].numpy(), now[k].numpy()) for k in kept)  # restored at the end
