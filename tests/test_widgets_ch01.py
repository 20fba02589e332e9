import math

import pytest

from navlab.widgets.ch01 import panel, train_both


def test_train_both_returns_both_paths_and_a_figure():
    run = train_both("cliff_world", episodes=200, seed=0)
    assert set(run.results) == {"q_learning", "sarsa"}
    assert len(run.figure.axes) >= 3
    lengths = run.path_lengths()
    assert all(math.isnan(v) or v >= 10 for v in lengths.values())


def test_reward_sliders_change_the_outcome():
    """A cliff that costs nothing leaves no reason for a detour: SARSA's path gets no longer than with -100."""
    harsh = train_both("cliff_world", cliff=-100, episodes=400, seed=1).path_lengths()["sarsa"]
    mild = train_both("cliff_world", cliff=-1, episodes=400, seed=1).path_lengths()["sarsa"]
    assert mild <= harsh


def test_unknown_map_is_rejected():
    with pytest.raises(ValueError, match="unknown map"):
        train_both("atlantis")


def test_panel_button_runs_the_callback():
    ui = panel(budget="smoke")
    run = ui.train()
    assert run.env.name == "cliff_world"
