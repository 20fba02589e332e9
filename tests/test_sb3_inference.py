"""navlab.agents.sb3.inference: a DQN's greedy action without predict's per-call bookkeeping, bit for bit."""

import numpy as np
import pytest
import torch

from navlab.agents.sb3.inference import greedy_q_policy, q_values
from navlab.experiments import ch02
from navlab.pretrained import list_pretrained, load_record_model


@pytest.fixture(scope="module")
def agent_and_frames():
    """A shipped quick depth agent (the chapter's) and 120 observations it meets on three flights."""
    rec = next(r for r in list_pretrained("ch02", source="shipped")
               if r.budget == "quick" and r.env_params["observation"] == "depth" and r.seed == 0)
    model = load_record_model(rec, ch02.env_params_for(rec.budget, "depth").to_dict())
    env = ch02.make_env(rec.budget, "depth")
    frames = []
    for start in range(3):
        obs, _ = env.reset(options={"start": start})
        for _ in range(40):
            frames.append(obs.copy())
            obs, _, term, trunc, _ = env.step(int(model.predict(obs, deterministic=True)[0]))
            if term or trunc:
                break
    return model, env, frames


def test_q_values_and_actions_are_predicts_bit_for_bit(agent_and_frames):
    model, _, frames = agent_and_frames
    act = greedy_q_policy(model)
    for obs in frames:
        ref_tensor, _ = model.policy.obs_to_tensor(obs)
        with torch.no_grad():
            ref_q = model.q_net(ref_tensor)  # QNetwork.forward: preprocess_obs, features, head
        assert torch.equal(q_values(model, obs), ref_q)
        assert act(obs) == int(model.predict(obs, deterministic=True)[0])


def test_the_q_check_catches_a_missing_normalisation(agent_and_frames):
    """A plausible wrong fast path: the uint8 image fed to the network unscaled (no / 255)."""
    model, _, frames = agent_and_frames
    ref_tensor, _ = model.policy.obs_to_tensor(frames[0])
    with torch.no_grad():
        unscaled = model.q_net.q_net(model.q_net.features_extractor(ref_tensor.float()))
        assert not torch.equal(unscaled, model.q_net(ref_tensor))


def test_evaluation_flights_are_unchanged(agent_and_frames):
    """ch02's evaluation with the fast policy flies the same flights as with predict."""
    model, env, _ = agent_and_frames
    fast = ch02.evaluate(ch02.model_policy(model), env, range(4))
    slow = ch02.evaluate(lambda obs, e: int(model.predict(obs, deterministic=True)[0]), env, range(4))
    assert fast.equals(slow)


def test_refuses_what_it_cannot_copy():
    from types import SimpleNamespace

    from gymnasium import spaces

    bad = SimpleNamespace(policy=SimpleNamespace(q_net=SimpleNamespace(observation_space=spaces.Discrete(3))))
    with pytest.raises(TypeError, match="Box"):
        greedy_q_policy(bad)
    channels_last = spaces.Box(0, 255, (36, 64, 1), np.uint8)
    bad = SimpleNamespace(policy=SimpleNamespace(q_net=SimpleNamespace(observation_space=channels_last)))
    with pytest.raises(ValueError, match="channel-first"):
        greedy_q_policy(bad)


def test_q_function_is_q_values(agent_and_frames):
    from navlab.agents.sb3.inference import q_function

    model, _, frames = agent_and_frames
    q = q_function(model)
    for obs in frames[:10]:
        assert np.array_equal(q(obs), q_values(model, obs)[0].numpy())
