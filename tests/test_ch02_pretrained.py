"""The shipped chapter-02 agents load, fly, and refuse a changed env."""

import pytest

from navlab.experiments import ch02
from navlab.pretrained import PretrainedMismatchError, list_pretrained, load_record_model

SHIPPED = list_pretrained("ch02", source="shipped")


def test_agents_are_shipped_with_records():
    assert len(SHIPPED) >= 1
    for rec in SHIPPED:
        assert rec.command.startswith("navlab train ch02")
        assert rec.budget in ("quick", "full")
        assert rec.extra["quality_floor"]["metric"] == "mean_distance_m"
        assert rec.path.stat().st_size < 1_500_000  # small enough to commit


@pytest.mark.parametrize("rec", SHIPPED, ids=[r.name for r in SHIPPED])
def test_shipped_agent_loads_and_flies(rec):
    observation = rec.env_params["observation"]
    assert rec.name == ch02.dqn_name(rec.seed, rec.budget, observation)
    model = load_record_model(rec, ch02.env_params_for(rec.budget, observation).to_dict())
    flight = ch02.fly(ch02.model_policy(model), ch02.make_env(rec.budget, observation), start=0)
    assert flight.steps >= 1 and flight.distance > 0


def test_a_changed_env_is_refused():
    rec = SHIPPED[0]
    params = ch02.env_params_for(rec.budget).to_dict()
    params["far_m"] = 3.0
    with pytest.raises(PretrainedMismatchError, match="far_m"):
        load_record_model(rec, params)


def test_rgb_state_agents_ship_beside_the_depth_ones():
    """The state sensitivity's agents: one per seed 0-2, recorded on the RGB state by `navlab train ch02 --set`."""
    rgb = {r.seed: r for r in SHIPPED if r.env_params["observation"] == "rgb"}
    assert sorted(rgb) == [0, 1, 2]
    for seed, rec in rgb.items():
        assert rec.command == f"navlab train ch02 --budget quick --seed {seed} --set observation=rgb --ship"
        assert rec.name == f"dqn_rgb_seed{seed}" and rec.extra["quality_floor"]["min"] == 15.0


def test_train_options_are_checked(capsys):
    from navlab import cli

    assert cli.main(["train", "ch02", "--budget", "smoke", "--seed", "0", "--set", "colour=1"]) == 2
    assert "unknown ch02 training option" in capsys.readouterr().err
    assert cli.main(["train", "ch02", "--budget", "smoke", "--seed", "0", "--set", "observation=infrared"]) == 2
    assert cli.main(["train", "ch01", "--budget", "smoke", "--seed", "0", "--set", "observation=rgb"]) == 2
