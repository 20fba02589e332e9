"""Fast checks of the course helpers added for issue 13 (the slow build-and-grade test is tests/test_course.py)."""

from __future__ import annotations

from functools import partial

import pytest

from navlab import course
from navlab.agents.tabular import q_learning, sarsa
from navlab.envs import GridWorld

SOLUTION_MAP = "..........\n..........\n...####...\nS.CCCCCC.G\n.........."


def _runs(text, seeds=(0, 1), episodes=100):
    env = GridWorld.from_text(text)
    algos = {"q_learning": partial(q_learning, env, episodes, 0.5, 0.95, 0.1),
             "sarsa": partial(sarsa, env, episodes, 0.5, 0.95, 0.1)}
    return env, course.compare_on_map(env, algos, list(seeds))[1]


def test_safe_path_effect_accepts_the_model_map_and_rejects_maps_without_the_effect():
    env, runs = _runs(SOLUTION_MAP)  # A1's smoke settings
    assert course.safe_path_effect(env, runs).holds == "yes"
    # a cliff far from every short route: no choice between a risky and a safe path
    env, runs = _runs("S........G\n..........\n..........\nCCCCCCCCCC")
    assert course.safe_path_effect(env, runs).holds != "yes"
    # one seed decides nothing, however large the difference
    env, runs = _runs(SOLUTION_MAP, seeds=(0,))
    assert course.safe_path_effect(env, runs).holds == "undetermined"
    with pytest.raises(ValueError, match="runs has no"):
        course.safe_path_effect(env, {"sarsa": runs["sarsa"]})


def test_grid_table_hides_the_q2_answer_unless_asked():
    table = course.pretrained_grid_table(episodes=1, progress=False)
    assert not [c for c in table.columns if c.startswith("meets")]
    assert "meets_thresholds_on_1" in course.pretrained_grid_table(episodes=1, progress=False, verdict=True).columns


def test_finetune_control_is_the_same_run_without_a_term():
    from navlab.envs.usv import RewardConfig
    from navlab.experiments import ch04

    cfg = RewardConfig(gamma_oa=0.1, gamma_tc=0.025)
    a = course.kit_metrics(ch04.evaluate(course.finetune_control(cfg, 1024, seed=0), "CA1", cfg, 3))
    b = course.kit_metrics(ch04.evaluate(course.finetune_control(cfg, 1024, seed=0), "CA1", cfg, 3))
    assert a == pytest.approx(b, nan_ok=True)  # seeded: the control is repeatable
