"""Every shipped ch06 agent loads against the current env parameters and flies one task."""

import pytest

from navlab import pretrained
from navlab.experiments import ch06
from navlab.metrics import OUTCOMES

SHIPPED = pretrained.list_pretrained("ch06", source="shipped")


def test_every_shipped_agent_has_a_known_name_and_a_floor():
    for rec in SHIPPED:
        name = ch06.agent_key(rec.name)
        assert name in ch06.AGENTS, rec.name
        assert rec.command.startswith("navlab train ch06"), rec.command
        assert "quality_floor" in rec.extra and rec.extra["quality_floor"]["metric"] == "success_rate"


@pytest.mark.parametrize("rec", SHIPPED, ids=lambda r: r.name)
def test_shipped_agent_loads_and_flies_one_task(rec):
    name = ch06.agent_key(rec.name)
    spec, cfg = ch06.AGENTS[name], ch06.CONFIG(rec.budget)
    model = pretrained.load_record_model(rec, ch06.recorded_env_params(spec, cfg))
    ep = ch06.evaluate(model, name, "map2", 1, cfg)
    assert ep["outcome"].iloc[0] in OUTCOMES and ep["path"].iloc[0] > 0


def test_a_changed_env_is_refused():
    if not SHIPPED:
        pytest.skip("no shipped ch06 agents yet (navlab train ch06 --ship)")
    rec = SHIPPED[0]
    name = ch06.agent_key(rec.name)
    params = ch06.recorded_env_params(ch06.AGENTS[name], ch06.CONFIG(rec.budget))
    params["task"]["alphas"] = [1.0, 1.0, 1.0, 1.0, 1.0]
    with pytest.raises(pretrained.PretrainedMismatchError, match="alphas"):
        pretrained.load_record_model(rec, params)
