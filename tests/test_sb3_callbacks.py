"""The shared SB3 callbacks: LossRecorder records only updates that changed the actor (TD3's delayed policy
update), EpisodeRecorder one row per finished episode."""

import numpy as np
import pytest
from stable_baselines3 import SAC, TD3

from navlab.agents.sb3.callbacks import EpisodeRecorder, LossRecorder


class _Stale(LossRecorder):
    """The old rule: every update, whether or not it touched the actor."""

    def _actor_updated(self, n_updates: int) -> bool:
        return True


@pytest.mark.parametrize("algo", [TD3, SAC])
def test_loss_recorder_skips_the_stale_actor_loss_of_delayed_updates(algo):
    import gymnasium as gym

    model = algo("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=20, batch_size=16, buffer_size=500,
                 policy_kwargs=dict(net_arch=[8]), seed=0, device="cpu")
    rec, old, eps = LossRecorder(), _Stale(), EpisodeRecorder()
    model.learn(220, callback=[rec, old, eps])
    updates = model._n_updates
    loss = np.array([a for _, a, _ in rec.history])
    if algo is TD3:  # policy_delay = 2: the actor is updated on every second update
        assert len(rec.history) == updates // 2
        assert np.all(np.diff(loss) != 0)
        # the old recorder copied the previous actor loss on the other half: exact zeros in its changes
        stale = np.diff([a for _, a, _ in old.history])
        assert len(old.history) >= updates - 1 and np.mean(stale == 0) >= 0.45  # (the first update has no actor loss)
    else:
        assert len(rec.history) == len(old.history) == updates
    assert len(eps.episodes) == 1 and eps.episodes[0][0] == 200  # Pendulum truncates at 200 steps
