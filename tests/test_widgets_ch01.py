import math

import pytest

from navlab.agents.classical import bfs_shortest_path
from navlab.experiments.ch01 import CONFIG, cliff_side_cells
from navlab.widgets.ch01 import panel, train_both


def test_train_both_returns_both_paths_and_a_figure():
    run = train_both("cliff_world", episodes=200, seed=0)
    assert set(run.results) == {"q_learning", "sarsa"}
    assert len(run.figure.axes) >= 3
    lengths = run.path_lengths()
    shortest = len(bfs_shortest_path(run.env)) - 1
    # both greedy paths reach the goal (a NaN length would mean they do not) and none beats BFS
    assert all(math.isfinite(v) for v in lengths.values()), lengths
    assert all(v >= shortest for v in lengths.values())
    assert lengths["q_learning"] == shortest  # Q-learning learns the optimal path along the cliff
    for algo, res in run.results.items():
        path = res.greedy_path(run.env)
        assert path[-1] == run.env.goal and lengths[algo] == len(path) - 1


def test_reward_sliders_change_the_outcome():
    """The cliff slider matters: at -100 SARSA keeps away from the cliff (a longer path); a cliff that
    costs next to nothing (-1) leaves no reason for the detour, so its path gets strictly shorter."""
    harsh = train_both("cliff_world", cliff=-100, episodes=400, seed=1)
    mild = train_both("cliff_world", cliff=-1, episodes=400, seed=1)
    h, m = harsh.path_lengths()["sarsa"], mild.path_lengths()["sarsa"]
    assert math.isfinite(h) and math.isfinite(m)
    assert m < h
    side = {name: cliff_side_cells(run.env, run.results["sarsa"].greedy_path(run.env))
            for name, run in (("harsh", harsh), ("mild", mild))}
    assert side["mild"] > side["harsh"]  # the shorter path is the one along the cliff


def test_unknown_map_is_rejected():
    with pytest.raises(ValueError, match="unknown map"):
        train_both("atlantis")


def test_panel_button_runs_the_callback():
    ui = panel(budget="smoke")
    run = ui.train()
    assert run.env.name == "cliff_world"
    assert set(run.results) == {"q_learning", "sarsa"}
    assert len(run.results["sarsa"].history) == CONFIG.smoke.panel_episodes  # the panel's episodes slider


def test_epsilon_values_feel_it_first():
    """ε moves SARSA's values and path, not Q-learning's (q_* does not depend on ε)."""
    import numpy as np

    from navlab.widgets.ch01 import epsilon_panel, epsilon_values

    fig0, v0 = epsilon_values(0.02)
    fig1, v1 = epsilon_values(0.3)
    np.testing.assert_allclose(v0["q_learning"], v1["q_learning"])
    beside = v0["row"] == v0["row"].max()
    # exploring costs more beside the cliff (the cell above the goal keeps its 100 either way)
    assert (v1["sarsa"][beside] <= v0["sarsa"][beside] + 1e-9).all()
    assert v1["sarsa"][beside].mean() < v0["sarsa"][beside].mean() - 5
    assert len(v1.attrs["paths"]["sarsa"]) > len(v0.attrs["paths"]["sarsa"])
    assert len(fig1.axes) == 2
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_values(1.5)
    ui = epsilon_panel()
    assert "navlab-panel" in ui._dom_classes
    ui.children[0].value = 0.2  # the slider redraws
