import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from navlab.agents.classical import bfs_shortest_path
from navlab.envs import GridRewards, GridWorld, MapError
from navlab.paths import data_path

UP, DOWN, LEFT, RIGHT = range(4)
SMALL = "S.#\n.C.\n..G\n"


@pytest.mark.parametrize("name", ["cliff_world", "environment_1", "environment_2"])
def test_check_env_passes_on_every_map(name):
    env = gym.make("navlab/GridWorld-v0", map_name=name, render_mode="rgb_array")
    assert env.unwrapped.rows == GridWorld.from_file(data_path("maps", f"{name}.txt")).rows
    check_env(env.unwrapped, skip_render_check=False)


def test_registered_default_is_the_cliff_world_and_unknown_maps_are_named():
    env = gym.make("navlab/GridWorld-v0").unwrapped
    assert env.name == "cliff_world" and (env.n_rows, env.n_cols) == (4, 9)
    with pytest.raises(ValueError, match=r"unknown map_name 'nowhere'.*cliff_world"):
        GridWorld(map_name="nowhere")
    with pytest.raises(TypeError, match="rows or map_name"):
        GridWorld(["S.G"], map_name="cliff_world")


def test_shipped_maps_have_the_documented_shortest_paths():
    lengths = {n: len(bfs_shortest_path(GridWorld.from_file(data_path("maps", f"{n}.txt")))) - 1
               for n in ("cliff_world", "environment_1", "environment_2")}
    assert lengths == {"cliff_world": 10, "environment_1": 42, "environment_2": 45}
    cliff = GridWorld.from_file(data_path("maps", "cliff_world.txt"))
    assert (cliff.n_rows, cliff.n_cols) == (4, 9)


def test_rewards_and_transitions():
    env = GridWorld.from_text(SMALL)
    obs, info = env.reset(seed=0)
    assert obs == 0 and info["cell"] == (0, 0)
    obs, r, term, trunc, info = env.step(UP)  # border: stay, pay a step
    assert (obs, r, term, info["event"]) == (0, -1.0, False, "border")
    obs, r, term, trunc, info = env.step(RIGHT)
    assert env.cell_of(obs) == (0, 1) and r == -1.0
    obs, r, term, trunc, info = env.step(RIGHT)  # obstacle ends the episode
    assert r == -200.0 and term and info["event"] == "obstacle"

    env.reset()
    env.step(DOWN)
    obs, r, term, trunc, info = env.step(RIGHT)  # cliff: penalty, back to start, episode goes on
    assert r == -100.0 and not term and env.cell_of(obs) == env.start and info["event"] == "cliff"

    env.reset()
    for a in (DOWN, DOWN, RIGHT):
        env.step(a)
    obs, r, term, trunc, info = env.step(RIGHT)
    assert r == 100.0 and term and info["event"] == "goal"


def test_custom_rewards_and_truncation():
    env = GridWorld.from_text(SMALL, rewards=GridRewards(step=-0.5, goal=10), max_steps=3)
    env.reset()
    results = [env.step(UP) for _ in range(3)]
    assert results[0][1] == -0.5
    assert [r[3] for r in results] == [False, False, True]


def test_bad_rewards_and_actions_are_rejected():
    with pytest.raises(ValueError, match="step"):
        GridRewards(step=float("nan"))
    with pytest.raises(ValueError, match="goal"):
        GridRewards(goal="100")
    env = GridWorld.from_text(SMALL)
    env.reset()
    for bad in (7, -1, 1.0, 2.7, float("nan"), np.array([1, 2]), True, "1"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    assert env.agent_cell == env.start and env.path == [env.start]  # a refused action changes nothing
    for good in (3, np.int64(3), np.array(3)):  # int, numpy int, SB3's 0-d predict() output
        env.reset()
        assert env.cell_of(env.step(good)[0]) == (0, 1)


@pytest.mark.parametrize("bad", [0, -3, 2.5, 10.0, float("nan"), "60", True])
def test_max_steps_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match="max_steps"):
        GridWorld.from_text(SMALL, max_steps=bad)


@pytest.mark.parametrize("text, line, column, words", [
    ("S..\n...\n..G\n..G\n", 4, 3, "second goal"),
    ("S.S\n..G\n", 1, 3, "second start"),
    ("S..\n..\n..G\n", 2, 3, "ragged"),
    ("S..\n.x.\n..G\n", 2, 2, "unknown symbol 'x'"),
])
def test_malformed_maps_name_line_and_column(text, line, column, words):
    with pytest.raises(MapError) as err:
        GridWorld.from_text(text)
    msg = str(err.value)
    assert words in msg and f"line {line}, column {column}" in msg
    assert (err.value.line, err.value.column) == (line, column)


@pytest.mark.parametrize("text, words", [("...\n..G\n", "no start"), ("S..\n...\n", "no goal"), ("\n\n", "empty")])
def test_maps_missing_start_goal_or_everything(text, words):
    with pytest.raises(MapError, match=words):
        GridWorld.from_text(text)


def test_from_file_names_the_file(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("S..\n.?G\n")
    with pytest.raises(MapError, match=r"bad\.txt.*line 2, column 2"):
        GridWorld.from_file(bad)


def test_render_draws_the_agent_the_path_and_the_q_overlay():
    env = GridWorld.from_file(data_path("maps", "cliff_world.txt"), render_mode="rgb_array")
    before_reset = env.render()  # works before reset(): the agent stands on the start cell
    env.reset()
    at_start = env.render()
    assert before_reset.ndim == 3 and before_reset.shape[2] == 3 and before_reset.dtype == np.uint8
    np.testing.assert_array_equal(before_reset, at_start)
    env.step(UP)
    moved = env.render()
    assert moved.shape == at_start.shape and (moved != at_start).any()  # agent and path moved
    env.render_path = False
    no_path = env.render()
    assert (no_path != moved).any()
    env.render_q = np.random.default_rng(1).normal(size=(env.n_states, 4))
    with_q = env.render()
    assert with_q.shape == no_path.shape and (with_q != no_path).any()  # the overlay shows
    env.render_q = np.zeros((3, 4))
    with pytest.raises(ValueError, match=r"\(n_states, 4\)"):
        env.render()
    assert GridWorld.from_text(SMALL).render() is None  # render_mode None draws nothing


def test_plot_grid_labels_each_path_with_its_length():
    from navlab.plotting.ch01 import plot_grid

    env = GridWorld.from_file(data_path("maps", "cliff_world.txt"))
    q = np.random.default_rng(0).normal(size=(env.n_states, 4))
    fig = plot_grid(env, q=q, paths={"bfs": bfs_shortest_path(env), "sarsa": [env.start, (2, 0)]})
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["bfs: 10 steps", "sarsa: misses the goal"]
    assert len(fig.axes) == 2  # the map and the Q colour bar


def test_bfs_returns_none_when_goal_is_walled_off():
    env = GridWorld.from_text("S#G\n.#.\n")
    assert bfs_shortest_path(env) is None
