"""Chapter 02 experiment: claims schema, reproducibility, references, scenes, Table 1, the loss helpers."""

import numpy as np
import pandas as pd
import pytest

from navlab.claims import CLAIM_COLUMNS, HOLDS
from navlab.experiments import ch02

SMOKE = ch02.CONFIG.smoke


@pytest.fixture(scope="module")
def smoke_result(tmp_path_factory):
    import os

    old = os.environ.get("NAVLAB_USER_PRETRAINED")
    os.environ["NAVLAB_USER_PRETRAINED"] = str(tmp_path_factory.mktemp("user_pretrained"))
    try:
        yield ch02.run("smoke", [0], progress=False)
    finally:
        if old is None:
            os.environ.pop("NAVLAB_USER_PRETRAINED")
        else:
            os.environ["NAVLAB_USER_PRETRAINED"] = old


def test_run_returns_a_claims_table_and_figures(smoke_result, tmp_path):
    c = smoke_result.claims
    assert tuple(c.columns) == CLAIM_COLUMNS
    assert set(c["holds"]) <= set(HOLDS)
    assert all(e.startswith("rule") for e in c["evidence"])  # each verdict names the rule that decided it
    # one seed decides nothing about seed spreads; the divergence claim needs the full budget
    div = c[c["claim"].str.contains("diverges")].iloc[0]
    assert div["holds"] == "undetermined"
    assert {"training_curves", "depth_grid", "trajectories", "table1"} <= set(smoke_result.figures)
    written = smoke_result.save(tmp_path / "out")
    assert {"claims.csv", "summary.csv", "table1.png"} <= {p.name for p in written}


def test_references_behave_as_described():
    env = ch02.make_env(SMOKE)
    starts = range(3)
    straight = ch02.evaluate(ch02.straight_policy, env, starts)
    reactive = ch02.evaluate(ch02.reactive_policy, env, starts)
    assert reactive["distance_m"].mean() > straight["distance_m"].mean()
    assert ch02.scene_success(ch02.fly_scene(ch02.reactive_policy, "one_tree", 0.0, SMOKE))
    assert not ch02.scene_success(ch02.fly_scene(ch02.straight_policy, "one_tree", 0.0, SMOKE))


def test_evaluation_is_reproducible():
    env = ch02.make_env(SMOKE)
    a = ch02.evaluate(ch02.random_policy(3), env, range(3))
    b = ch02.evaluate(ch02.random_policy(3), env, range(3))
    pd.testing.assert_frame_equal(a, b)
    u1 = ch02.ultrasonic_table(2, 20, 5, seed=1).drop(columns="cpu_time_s")
    u2 = ch02.ultrasonic_table(2, 20, 5, seed=1).drop(columns="cpu_time_s")
    pd.testing.assert_frame_equal(u1, u2)


def test_table1_side_by_side_has_the_papers_rows():
    us = ch02.ultrasonic_summary(ch02.ultrasonic_table(2, 20, 5))
    assert sorted(us["dist_real_cm"].unique()) == list(ch02.PAPER_DISTANCES_CM)
    assert us["paper_error_pct"].notna().all()
    assert us.loc[us["dist_real_cm"] == 450, "beyond_spec"].all()


def test_td_loss_equals_sb3_on_the_same_batch():
    env = ch02.make_env(SMOKE)
    model = ch02.build_model(env, SMOKE, 0)
    model.learn(250)
    batch = ch02.replay_batch(model, 32, seed=2)
    ours, _ = ch02.td_loss(model, batch)
    before = [p.detach().clone() for p in model.policy.parameters()]
    assert ours == pytest.approx(ch02.sb3_loss_on_batch(model, batch), abs=1e-6)
    for p, q in zip(before, model.policy.parameters()):  # SB3's gradient step was undone
        assert np.array_equal(p.numpy(), q.detach().numpy())


def test_claim_rules_reject_a_one_sided_reading():
    # a DQN no better than straight flight must not come out as "yes"
    ev = pd.DataFrame({"policy": ["dqn"] * 6 + ["straight"] * 6, "seed": [0, 0, 1, 1, 2, 2] * 2,
                       "distance_m": [20, 22, 21, 19, 25, 18] + [21, 21, 21, 21, 21, 21],
                       "collision_free": [False] * 12})
    for ref in ("random", "reactive"):
        ev = pd.concat([ev, ev[ev["policy"] == "straight"].assign(policy=ref)])
    hist = pd.DataFrame({"seed": [0, 0, 1, 1], "timestep": [1, 10, 1, 10], "loss": [1, 1, 1, 1],
                         "max_q": [1.0, 0.9, 1.0, 1.1]})
    scenes = pd.DataFrame({"scene": ["one_tree", "two_trees"] * 2, "policy": ["dqn"] * 2 + ["straight"] * 2,
                           "success": [False, True, False, True], "seed": 0, "offset_m": 0.0, "collided": False})
    us = ch02.ultrasonic_table(2, 20, 5)
    c = ch02.make_claims("quick", ev, hist, scenes, us)
    row = c[c["claim"].str.contains("straight flight")].iloc[0]
    assert row["holds"] != "yes"
    # max Q rising is not evidence (any learner's Q rises towards r/(1-γ) with these rewards): it is marked as
    # holding by construction, and the measured comparison (inside the spread here) is shown for information only
    q = c[c["claim"].str.contains("maximum Q")].iloc[0]
    assert q["holds"] == "yes" and q["evidence"].endswith("[by construction]")
    assert "not a reproduced claim" in q["evidence"] and "measured, for information: undetermined" in q["evidence"]


def test_training_is_reproducible_for_a_seed():
    _, a = ch02.train_agent(SMOKE, 5)
    _, b = ch02.train_agent(SMOKE, 5)
    assert a["history"] == b["history"] and len(a["history"]) >= 1
    assert a["validation_mean_distance_m"] == b["validation_mean_distance_m"]


# ---------------------------------------------------------------- the Q-ranking claim (#21: replaces "max Q rises")
def _ranking(make_q, seeds=(0, 1, 2), starts=range(3)):
    """q_reward_ranking on smoke's env for each seed, the Q function made by ``make_q(seed, env)``."""
    env = ch02.make_env("smoke")
    return pd.concat([ch02.q_reward_ranking(make_q(s, env), env, starts, seed=s, max_steps=30).assign(seed=s)
                      for s in seeds], ignore_index=True)


def _oracle(seed, env):
    """A Q that knows the reward: the current image's cell rewards (plus a little noise against ties)."""
    rng = np.random.default_rng(seed)
    return lambda obs: env.cell_rewards().ravel() + 1e-3 * rng.random(25)


def test_q_ranking_claim_says_yes_to_a_q_that_knows_the_reward_and_not_to_one_that_does_not():
    from navlab.experiments.ch02_claims import q_ranks_the_reward

    knows = _ranking(_oracle)
    assert knows["rho"].mean() > 0.5 and abs(knows["rho_shuffled"].mean()) < 0.2  # ties in the rewards keep ρ < 1 (0.76)
    assert q_ranks_the_reward(knows).holds == "yes"
    # image-blind: a fixed random Q per seed, whatever the image (what "max Q rises" would still accept)
    blind = _ranking(lambda s, env: (lambda obs, q=np.random.default_rng(100 + s).random(25): q))
    assert q_ranks_the_reward(blind).holds != "yes"
    assert q_ranks_the_reward(pd.DataFrame(columns=["seed", "rho", "rho_shuffled"])).holds == "undetermined"


def test_q_ranking_rejects_an_untrained_network():
    """The plausible learner without the skill: a DQN at its random initial weights, three seeds."""
    from navlab.agents.sb3.inference import q_function
    from navlab.experiments.ch02_claims import q_ranks_the_reward
    from navlab.experiments.ch02_dqn import build_model

    untrained = _ranking(lambda s, env: q_function(build_model(env, "smoke", seed=s)))
    assert q_ranks_the_reward(untrained).holds != "yes", untrained.groupby("seed")[["rho", "rho_shuffled"]].mean()


def test_run_reports_the_q_ranking(smoke_result):
    c = smoke_result.claims
    row = c[c["claim"].str.contains("ranks the 25 actions")].iloc[0]
    assert row["holds"] in HOLDS and "Spearman" in row["ours"]
    assert {"seed", "rho", "rho_shuffled"} <= set(smoke_result.tables["q_ranking"].columns)
