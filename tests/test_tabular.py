import numpy as np
import pytest

from navlab.agents.classical import bfs_shortest_path
from navlab.agents.tabular import TabularConfig, episodes_to_convergence, greedy_path, q_learning, sarsa
from navlab.envs import GridWorld
from navlab.experiments.ch01 import CONFIG, SETUPS, cliff_rows_used, train_one

OPEN = "S.......\n........\n........\n.......G\n"


def test_q_learning_on_open_map_is_as_short_as_bfs():
    env = GridWorld.from_text(OPEN)
    res = q_learning(env, episodes=300, alpha=0.5, gamma=0.95, epsilon=0.1, seed=0)
    path = res.greedy_path(env)
    assert path[-1] == env.goal
    assert len(path) == len(bfs_shortest_path(env))


def test_result_shapes_and_history():
    env = GridWorld.from_text(OPEN)
    res = sarsa(env, episodes=20, seed=1)
    assert res.q.shape == (env.n_states, 4)
    assert list(res.history.columns[:5]) == ["episode", "return", "steps", "wall_time", "epsilon"]
    assert len(res.history) == 20 and (res.history["steps"] > 0).all()
    assert res.wall_time > 0


@pytest.mark.parametrize("algo", [q_learning, sarsa])
def test_same_seed_same_q_table(algo):
    env = GridWorld.from_text(OPEN)
    a = algo(env, episodes=50, seed=7)
    b = algo(env, episodes=50, seed=7)
    c = algo(env, episodes=50, seed=8)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)


def test_cliff_world_sarsa_takes_the_safe_path_q_learning_the_edge():
    """The chapter's own parameters (SETUPS['cliff_world']) at the quick budget, three seeds."""
    for seed in range(3):
        env, ql = train_one(SETUPS["cliff_world"], "q_learning", seed, CONFIG.quick)
        _, sa = train_one(SETUPS["cliff_world"], "sarsa", seed, CONFIG.quick)
        q_path, s_path = ql.greedy_path(env), sa.greedy_path(env)
        assert q_path[-1] == env.goal and s_path[-1] == env.goal
        edge_row = env.start[0] - 1  # the row beside the cliff
        assert cliff_rows_used(q_path, env) == {edge_row}, f"seed {seed}: Q-learning left the edge"
        assert edge_row not in cliff_rows_used(s_path, env), f"seed {seed}: SARSA walked the edge"


def test_epsilon_decay_schedule():
    env = GridWorld.from_text(OPEN)
    res = q_learning(env, episodes=10, epsilon=0.5, epsilon_decay=0.5, epsilon_min=0.1, seed=0)
    np.testing.assert_allclose(res.history["epsilon"].to_numpy()[:4], [0.5, 0.25, 0.125, 0.1])


@pytest.mark.parametrize("kwargs, words", [
    ({"alpha": 0}, "alpha"), ({"alpha": 1.5}, "alpha"), ({"gamma": -0.1}, "gamma"),
    ({"epsilon": 2}, "epsilon"), ({"episodes": 0}, "episodes"), ({"epsilon_decay": 0}, "epsilon_decay"),
])
def test_bad_hyperparameters_are_rejected(kwargs, words):
    with pytest.raises(ValueError, match=words):
        TabularConfig(**kwargs)


def test_episodes_to_convergence_definition():
    nan = float("nan")
    assert episodes_to_convergence(np.array([nan, 50, 44, 42, 42, 42])) == 4
    assert episodes_to_convergence(np.array([42, 42])) == 1
    assert np.isnan(episodes_to_convergence(np.array([42, nan])))


def test_greedy_path_stops_at_step_limit_on_loops():
    env = GridWorld.from_text(OPEN)
    q = np.zeros((env.n_states, 4))  # always "up": bumps the border forever
    path = greedy_path(q, env, max_steps=5)
    assert len(path) == 6 and path[-1] == env.start


# ------------------------------------------------------------------ the compiled episode (agents/_tabular_fast.py)
def _reference(rule):
    """The same rule behind another function object: train() then runs its step-by-step reference loop."""
    return lambda *args: rule(*args)


@pytest.mark.parametrize("map_name", ["cliff_world", "environment_1", "environment_2"])
@pytest.mark.parametrize("rule,next_action", [("q_learning_update", False), ("sarsa_update", True)])
def test_compiled_episode_is_the_step_by_step_loop_bit_for_bit(map_name, rule, next_action):
    """Q-table, returns, steps, greedy lengths and the env left behind: equal to the last bit, on every shipped map,
    for both rules, with ε decaying, over seeds and hundreds of episodes (random tie-breaks and cliff falls
    included). A rule the kit does not know (here the same maths behind another function) takes the reference
    loop, which is what the comparison runs."""
    from navlab.agents import tabular as T

    setup = SETUPS[map_name]
    update = getattr(T, rule)
    hyper = {**setup.hyperparameters(), "epsilon_decay": 0.995, "epsilon_min": 0.02}
    for seed in (0, 3):
        env_fast, env_ref = setup.env(), setup.env()
        assert T._fast_rule(env_fast, update, next_action) is not None
        assert T._fast_rule(env_ref, _reference(update), next_action) is None
        fast = T.train(env_fast, update, 250, seed=seed, uses_next_action=next_action, **hyper)
        ref = T.train(env_ref, _reference(update), 250, seed=seed, uses_next_action=next_action, **hyper)
        assert np.array_equal(fast.q, ref.q)
        cols = ["episode", "return", "steps", "epsilon", "greedy_length"]
        assert fast.history[cols].equals(ref.history[cols])
        assert env_fast.path == env_ref.path and env_fast.agent_cell == env_ref.agent_cell
        assert env_fast._steps == env_ref._steps


def test_compiled_episode_is_not_used_for_other_rules_or_wrapped_envs():
    from gymnasium.wrappers import TimeLimit

    from navlab.agents import tabular as T

    env = GridWorld.from_text(OPEN)
    assert T._fast_rule(env, T.expected_sarsa_update, False) is None  # Expected SARSA: the reference loop
    assert T._fast_rule(env, T.sarsa_update, False) is None  # SARSA's rule without its next action: as given
    assert T._fast_rule(TimeLimit(env, 10), T.q_learning_update, False) is None


def test_transition_arrays_are_move_for_every_state_and_action():
    env = SETUPS["cliff_world"].env()
    nxt, rew, term, shown = env.transition_arrays()
    for s in range(env.n_states):
        for a in range(4):
            to, r, t, event = env.move(env.cell_of(s), a)
            assert (nxt[s, a], rew[s, a], term[s, a]) == (env.state_of(to), r, t)
            assert (shown[s, a] != nxt[s, a]) == (event == "cliff")
