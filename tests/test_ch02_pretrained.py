"""The shipped chapter-02 agents load, fly, and refuse a changed env."""

import pytest

from navlab.experiments import ch02
from navlab.pretrained import PretrainedMismatchError, list_pretrained, load_record_model

SHIPPED = list_pretrained("ch02", source="shipped")


def test_agents_are_shipped_with_records():
    assert len(SHIPPED) >= 1
    for rec in SHIPPED:
        assert rec.command.startswith("navlab train ch02") and rec.budget in ("quick", "full")
        assert rec.extra["quality_floor"]["metric"] == "mean_distance_m"
        assert rec.path.stat().st_size < 1_500_000  # small enough to commit


@pytest.mark.parametrize("rec", SHIPPED, ids=[r.name for r in SHIPPED])
def test_shipped_agent_loads_and_flies(rec):
    model = load_record_model(rec, ch02.env_params_for(rec.budget).to_dict())
    flight = ch02.fly(ch02.model_policy(model), ch02.make_env(rec.budget), start=0)
    assert flight.steps >= 1 and flight.distance > 0


def test_a_changed_env_is_refused():
    rec = SHIPPED[0]
    params = ch02.env_params_for(rec.budget).to_dict()
    params["far_m"] = 3.0
    with pytest.raises(PretrainedMismatchError, match="far_m"):
        load_record_model(rec, params)
