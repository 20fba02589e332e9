"""Every shipped agent of every chapter: recorded by a project command, and above its quality floor.

The floor is read from the agent's own record (``extra["quality_floor"]``: metric, min, episodes) and
measured by the chapter's ``agent_quality`` on the agent's own task. A record whose ``min`` is None
must say why (``reason``): the paper's grid ships agents that learned nothing, as findings.
"""

import pytest

from navlab.experiments import available
from navlab.pretrained import list_pretrained

CASES = [(exp, rec) for exp in available().values() for rec in list_pretrained(exp.name, source="shipped")]


def test_some_agents_are_shipped():
    assert len(CASES) >= 40


@pytest.mark.parametrize("exp,rec", CASES, ids=[f"{e.name}/{r.name}" for e, r in CASES])
def test_shipped_agent_meets_its_recorded_floor(exp, rec):
    assert rec.command.startswith(f"navlab train {exp.name}"), rec.command
    floor = rec.extra.get("quality_floor")
    assert floor is not None, f"{rec.name}: the record states no quality floor"
    assert {"metric", "min", "episodes"} <= set(floor)
    if floor["min"] is None:
        assert floor.get("reason"), f"{rec.name}: a floor of None must say why"
        return
    assert exp.agent_quality is not None, f"{exp.name} ships agents but has no agent_quality"
    value = exp.agent_quality(rec, int(floor["episodes"]))
    assert value >= floor["min"], f"{rec.name}: {floor['metric']} {value} below its floor {floor['min']}"
