"""Pretrained ch04 agents: complete grid, records, load + brief evaluation, mismatch error."""

import numpy as np
import pytest

from navlab.envs.usv import grid_names
from navlab.experiments import ch04
from navlab.pretrained import PretrainedMismatchError, list_pretrained, load_pretrained

RECORDS = list_pretrained("ch04", source="shipped")


def test_grid_is_complete_and_small():
    names = {r.name for r in RECORDS}
    expected = {f"{s}_{a}_s0" for s in ch04.SCENARIOS for a in grid_names()}
    expected |= {f"{s}_{a}_D2_s0" for s, a in ch04.DISTURBED_AGENT.items()}
    assert expected <= names, f"missing: {sorted(expected - names)}"
    total = sum(r.path.stat().st_size + r.path.with_suffix('.json').stat().st_size for r in RECORDS)
    assert total < 8e6
    assert ch04.pretrained_seeds() == [0]


@pytest.mark.parametrize("record", RECORDS, ids=[r.name for r in RECORDS])
def test_load_and_briefly_evaluate(record):
    assert record.command.startswith("navlab train ch04") and record.budget == "quick"
    scenario, rest = record.name.split("_", 1)
    agent = rest.rsplit("_s", 1)[0]
    model = ch04.load_agent(scenario, agent, record.seed)
    disturbed = agent.endswith("_D2")
    ep = ch04.evaluate(model, scenario, ch04.reward_for(agent), n_episodes=1, disturbance=disturbed)
    assert ep["outcome"].iloc[0] in ("target_reached", "collision", "step_limit", "exited_workspace")
    assert np.isfinite(ep["return"].iloc[0])


def test_mismatched_env_parameters_fail_with_the_difference():
    record = next(r for r in RECORDS if r.name == "CA1_C_1_1_s0")
    params = ch04.env_params("CA1", "C_3_1").as_dict()  # other reward weights
    with pytest.raises(PretrainedMismatchError) as err:
        load_pretrained("ch04", record.name, params)
    msg = str(err.value)
    assert "reward.gamma_oa: recorded 0.1, current 5.0" in msg and "navlab train ch04" in msg


def test_missing_agent_names_the_command():
    with pytest.raises(FileNotFoundError, match="navlab train ch04"):
        ch04.load_agent("CA1", "C_1_1", 77)


def test_parallel_evaluation_equals_sequential_and_repeats():
    import pandas as pd

    a = ch04.evaluate_grid("CA2", [0], "smoke", progress=False, agents=["C_1_1"])
    b = ch04.evaluate_grid("CA2", [0], "smoke", progress=False, agents=["C_1_1"], n_jobs=2)
    pd.testing.assert_frame_equal(a, b)
    assert list(a["name"].unique()) == ["C_1_1", "C_1_3_D1", "C_1_3_D2"]
    assert a["variation"].tolist()[:3] == ch04.eval_seeds("CA2", 3)  # the same variations for every agent


def test_train_records_and_resumes():
    from navlab.pretrained import read_record, user_dir

    paths = ch04.train("smoke", [5], progress=False, command="navlab train ch04 --budget smoke --seed 5",
                       scenarios=["CA2"], agents=["C_1_3"])
    assert [p.name for p in paths] == ["CA2_C_1_3_s5.zip", "CA2_C_1_3_D2_s5.zip"]
    assert all(p.parent == user_dir("ch04") for p in paths)  # never into the shipped agents
    rec = read_record(paths[0])
    assert (rec.seed, rec.budget, rec.command) == (5, "smoke", "navlab train ch04 --budget smoke --seed 5")
    assert rec.env_params["reward"]["gamma_oa"] == 0.1 and rec.env_params["scenario"] == "CA2"
    assert read_record(paths[1]).env_params["disturbance"] is True
    mtime = paths[0].stat().st_mtime_ns
    ch04.train("smoke", [5], progress=False, scenarios=["CA2"], agents=["C_1_3"])
    assert paths[0].stat().st_mtime_ns == mtime  # finished agents are skipped
