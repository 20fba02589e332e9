"""The shipped ch05 agents: records complete, env parameters current, each loads and centres the bucket."""

import numpy as np
import pytest

from navlab.experiments import ch05
from navlab.experiments import ch05_train as T
from navlab.pretrained import list_pretrained, load_record_model

SHIPPED = [r for r in list_pretrained("ch05", source="shipped")]
#: the validation-picked policies (ddpg_seed<N>) and the runs' last weights (ddpg_last_seed<N>, the paper's agent)
SELECTED = [r for r in SHIPPED if r.extra.get("weights", "selected") != "last"]
LAST = [r for r in SHIPPED if r.extra.get("weights") == "last"]


def test_three_seeds_are_shipped_at_the_papers_scale():
    assert sorted(r.seed for r in SELECTED) == [0, 1, 2], "ship the agents with `navlab train ch05 --budget full --seed 0-2 --ship`"
    # issue #10: full-budget agents (560k steps, ~1 400 episodes) for >= 3 seeds
    assert all(r.budget == "full" and r.extra["steps_reached"] == ch05.CONFIG.full.train_steps for r in SELECTED)
    assert all(r.extra["episodes"] >= 1_300 for r in SELECTED)


def test_last_weights_are_full_runs_at_the_papers_episode_count():
    """The paper's agent, "the weights obtained at episode 1400" (§5.3.1): a full run's weights at its last step,
    one per seed at most, named apart from the selected policies."""
    assert len({r.seed for r in LAST}) == len(LAST) and {r.seed for r in LAST} <= {0, 1, 2}
    for r in LAST:
        assert r.name == f"ddpg_last_seed{r.seed}" and r.budget == "full"
        assert r.extra["steps_reached"] == r.extra["selected_step"] == ch05.CONFIG.full.train_steps
        assert 1_300 <= r.extra["episodes"] <= 1_500


@pytest.mark.parametrize("rec", SHIPPED, ids=lambda r: r.name)
def test_shipped_agent_loads_runs_and_meets_its_floor(rec):
    assert rec.command.startswith("navlab train ch05") and rec.budget in ("quick", "full")
    assert rec.algorithm_path == "navlab.agents.sb3.ddpg:TwoRateDDPG"
    assert rec.extra["steps_reached"] >= ch05.CONFIG(rec.budget).train_steps
    model = load_record_model(rec, T.env_params())
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)
    val = T.validation_score(model)
    assert val["score"] == pytest.approx(rec.extra["validation_at_selection"]["score"], abs=1e-3)
    floor = rec.extra["quality_floor"]
    assert floor["metric"] == "validation_score" and val["score"] >= floor["min"]
    assert ch05.agent_quality(rec, floor["episodes"]) == pytest.approx(val["score"])
    # and it acts sensibly on the rhomboid: never loses the target
    run = ch05.rhomboid_run(ch05.rl_controller(model), [0])
    assert not run.lost.any() and np.isfinite(run.error_px).all()


def test_shipped_agent_return_under_both_first_shaping_conventions():
    """Fig. 10's "return ≈ 0" on our simulator: the selected policy centres the bucket, so its return is
    shaping_T − shaping_{−1}: about 0 with shaping_{−1} = 0, about −shaping_0 (> 0) with the reset-state one."""
    model = load_record_model(next(r for r in SELECTED if r.seed == 0), T.env_params())
    ret_reset, s0, lost_reset = ch05.episode_returns(model, "reset_state", episodes=2)
    ret_zero, s0_zero, lost_zero = ch05.episode_returns(model, "zero", episodes=2)
    np.testing.assert_array_equal(s0, s0_zero)  # the same env seeds: the same starts
    assert not lost_reset.any() and not lost_zero.any()
    np.testing.assert_allclose(ret_zero - ret_reset, s0, atol=1e-6)  # only r_0 differs, by shaping_0
    assert np.all(np.abs(ret_zero) < 2.0) and np.all(ret_reset > 10.0)
