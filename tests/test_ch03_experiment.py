"""Experiment ch03: configs against the thesis, pretrained agents, the run, the CLI."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from navlab.envs.connectivity_city import START_POINTS
from navlab.experiments import ch03, ch03_train, get
from navlab.papers import table
from navlab.pretrained import PretrainedMismatchError, list_pretrained, load_pretrained, shipped_dir, user_dir


def _table_values(name: str) -> dict:
    t = table(ch03.STUDY, name)
    return dict(zip(t["parameter"], t["value"]))


def test_full_budget_uses_tables_5_2_and_5_3():
    a2c = ch03.CONFIG("full").a2c
    for k, v in _table_values("table5_2").items():
        assert getattr(a2c, k) == pytest.approx(v), k
    dqn = ch03.CONFIG("full").dqn
    for k, v in _table_values("table5_3").items():
        assert getattr(dqn, k) == pytest.approx(v), k
    # and the SB3 models built at full really carry them
    env = ch03.make_env("DQN")
    m = ch03.build_model("DQN", env, ch03.CONFIG.full, 0)
    assert (m.learning_rate, m.gamma, m.buffer_size, m.batch_size, m.learning_starts,
            m.exploration_fraction, m.target_update_interval) == (1e-4, 0.9, 1_000_000, 32, 5000, 0.2, 10_000)
    m = ch03.build_model("A2C", ch03.make_env("A2C"), ch03.CONFIG.full, 0)
    assert (m.learning_rate, m.gamma, m.ent_coef) == (7e-4, 0.9, 1e-4)
    # what Table 5.2 leaves out is SB3's default at full: one env, n_steps 5, log_std_init 0
    import stable_baselines3 as sb3

    ref = sb3.A2C("MlpPolicy", ch03.make_env("A2C"), device="cpu")
    assert (m.n_envs, m.n_steps, m.gae_lambda) == (1, ref.n_steps, ref.gae_lambda)
    assert float(m.policy.log_std.detach()[0]) == float(ref.policy.log_std.detach()[0]) == 0.0


@pytest.mark.parametrize("budget", ["smoke", "quick", "full"])
def test_dqn_and_a2c_get_the_same_env_steps_at_every_budget(budget):
    cfg = ch03.CONFIG(budget)
    assert cfg.dqn_steps == cfg.a2c_steps == cfg.steps and cfg.budget == budget


# the values of the per-field config before it became one Ch03Config per budget (issue #20): the shipped
# agents' records carry the hyperparameters and the start jitter, so none may change
OLD_CONFIG = {
    "smoke": dict(steps=400, dqn=(5e-4, 0.9, 5_000, 32, 100, 0.2, 100), a2c=(7e-4, 0.9, 1e-4, 8, -1.0),
                  seeds=(0,), eval_every=200),
    "quick": dict(steps=100_000, dqn=(5e-4, 0.9, 50_000, 32, 1_000, 0.2, 1_000), a2c=(7e-4, 0.9, 1e-4, 8, -1.0),
                  seeds=(0, 1, 2), eval_every=2_000),
    "full": dict(steps=300_000, dqn=(1e-4, 0.9, 1_000_000, 32, 5_000, 0.2, 10_000), a2c=(7e-4, 0.9, 1e-4, 1, 0.0),
                 seeds=(0, 1, 2), eval_every=10_000),
}


@pytest.mark.parametrize("budget", ["smoke", "quick", "full"])
def test_config_values_are_those_of_the_per_field_config(budget):
    cfg, old = ch03.CONFIG(budget), OLD_CONFIG[budget]
    assert (cfg.steps, cfg.seeds, cfg.eval_every, cfg.train_start_jitter_m) == (
        old["steps"], old["seeds"], old["eval_every"], 20.0)
    assert cfg.dqn == ch03.DQNHyper(*old["dqn"], net_arch=(64, 64))
    lr, gamma, ent, n_envs, log_std = old["a2c"]
    assert cfg.a2c == ch03.A2CHyper(lr, gamma, ent, n_steps=5, gae_lambda=1.0, n_envs=n_envs, log_std_init=log_std,
                                    net_arch=(64, 64))
    # the budget label is left out of comparisons (and of agent records)
    assert dataclasses.replace(cfg, budget="custom") == cfg
    assert ch03.as_config(budget) is cfg and ch03.as_config(cfg) is cfg


def test_best_checkpoint_is_chosen_on_validation_starts_not_evaluation_starts(monkeypatch):
    assert not set(ch03.VALIDATION_STARTS) & set(START_POINTS)
    # inside the training starts' jitter
    for v in ch03.VALIDATION_STARTS:
        assert min(abs(v[0] - s[0]) for s in START_POINTS) <= ch03.CONFIG.smoke.train_start_jitter_m and v[1] == 0
    seen = []
    real_fly = ch03.fly

    def spy(model, algorithm, start, *a, **k):
        seen.append(tuple(start) if not isinstance(start, int) else start)
        return real_fly(model, algorithm, start, *a, **k)

    monkeypatch.setattr(ch03_train, "fly", spy)  # train_agent's validation flights are ch03_train's
    ch03.train_agent("DQN", ch03.CONFIG.smoke, 0, timesteps=400)
    assert seen and set(seen) == set(ch03.VALIDATION_STARTS)


def test_radio_defaults_are_table_4_2():
    from navlab.envs.radio import RadioParams

    t = _table_values("table4_2")
    r = RadioParams()
    assert (r.tx_power_w, r.beamwidth_deg, r.los_exponent, r.nlos_exponent, r.near_field_db, r.noise_w,
            r.bs_elements) == (t["tx_power_w"], t["beamwidth_deg"], t["los_exponent"], t["nlos_exponent"],
                               t["near_field_db"], t["noise_w"], t["bs_elements"])


def test_paper_tables_load_with_provenance():
    paper = ch03.paper_results()
    assert set(paper["start"]) == set(ch03.START_LABELS)
    assert set(paper["algorithm"]) == {"A2C", "DQN"}
    t = table(ch03.STUDY, "table5_4")
    assert t.attrs["paper_table"] == "Table 5.4"
    a2c = t[t.algorithm == "A2C"].iloc[0]
    assert a2c["avg_sinr_db"] == 19.02 and a2c["flight_distance_m"] == 521


SHIPPED = list_pretrained(ch03.CHAPTER, source="shipped")


def test_pretrained_agents_are_shipped_small_and_recorded():
    assert len(SHIPPED) >= 2 * (len(ch03.CONFIG("quick").seeds) + len(ch03.OMEGA_SETTINGS) - 1)
    size = sum(p.stat().st_size for p in shipped_dir(ch03.CHAPTER).iterdir())
    assert size < 3 * 2**20
    assert {r.budget for r in SHIPPED} <= {"quick", "full"}
    assert sum(r.budget == "quick" for r in SHIPPED) >= 2 * (len(ch03.CONFIG("quick").seeds) + len(ch03.OMEGA_SETTINGS) - 1)
    for rec in SHIPPED:
        assert rec.command.startswith("navlab train ch03")
        # the full agents are named apart, so shipping them keeps the quick set
        assert ("_full_" in rec.name) == (rec.budget == "full")
        assert rec.env_params["env"] == "ConnectivityCity"
        assert rec.algorithm in ch03.ALGORITHMS


@pytest.mark.parametrize("rec", SHIPPED, ids=[r.name for r in SHIPPED])
def test_each_pretrained_agent_loads_and_flies(rec):
    omega = (rec.env_params["config"]["omega1"], rec.env_params["config"]["omega2"])
    model = ch03.load_agent(rec.algorithm, rec.seed, omega, rec.budget)
    flights = [ch03.fly(model, rec.algorithm, s, omega) for s in range(len(START_POINTS))]
    for f in flights:
        assert len(f["path"]) >= 2 and np.isfinite(f["sinr"]).all()
    # a shipped agent must reach the goal from all three starts (the requirement)
    assert [f["reached_goal"] for f in flights] == [True, True, True]
    assert rec.extra["reached_goal"] == [True, True, True]


def test_mismatched_env_params_fail_with_what_differs():
    rec = next(r for r in SHIPPED if r.algorithm == "DQN")
    params = ch03.current_env_params("DQN", (rec.env_params["config"]["omega1"],
                                             rec.env_params["config"]["omega2"]))
    assert load_pretrained(ch03.CHAPTER, rec.name, params) is not None
    params["config"]["omega2"] = 0.123
    params["scene"]["base_stations"][0] = [100.0, 100.0, 20.0]
    with pytest.raises(PretrainedMismatchError) as err:
        load_pretrained(ch03.CHAPTER, rec.name, params)
    msg = str(err.value)
    assert "config.omega2" in msg and "scene.base_stations" in msg and "navlab train ch03" in msg
    # a user-trained agent recorded on other env parameters hides the shipped one and is refused
    folder = user_dir(ch03.CHAPTER)
    folder.mkdir(parents=True)
    shutil.copy(rec.path, folder / rec.path.name)
    meta = json.loads(rec.path.with_suffix(".json").read_text())
    meta["env_params"]["config"]["step_length"] = 25.0
    (folder / rec.path.with_suffix(".json").name).write_text(json.dumps(meta))
    with pytest.raises(PretrainedMismatchError, match="config.step_length: recorded 25.0, current 30.0"):
        ch03.load_agent("DQN", rec.seed, (rec.env_params["config"]["omega1"],
                                           rec.env_params["config"]["omega2"]))


def test_missing_agent_says_how_to_make_it():
    with pytest.raises(FileNotFoundError, match="navlab train ch03"):
        ch03.load_agent("A2C", 99)
    with pytest.raises(ValueError, match="unknown algorithm"):
        ch03.make_env("PPO")


def test_run_smoke_tables_figures_and_reproducible():
    r1 = ch03.run(budget="smoke", seeds=[0], progress=False)
    r2 = ch03.run(budget="smoke", seeds=[0], progress=False)
    pd.testing.assert_frame_equal(r1.tables["metrics_per_seed"], r2.tables["metrics_per_seed"])
    ours = r1.tables["metrics_per_seed"]
    assert len(ours) == 2 * 3
    side = r1.tables["tables5_4_to_5_6_side_by_side"]
    assert "avg_sinr_db (paper: thesis Tables 5.4–5.6)" in side.columns
    assert len(side) == 6 and (side["budget"] == "smoke").all()
    assert set(r1.figures) == {"heatmap", "trajectories", "sinr_along_flight"}
    # one seed decides no comparison between the algorithms
    claims = r1.claims.set_index("claim")["holds"]
    assert claims["A2C keeps a higher average SINR than DQN from every start"] == "undetermined"
    import matplotlib.pyplot as plt
    plt.close("all")


def test_claims_follow_the_numbers_and_the_noise_rule():
    rows = []
    for seed, (a_sinr, d_sinr, a_dist, d_dist) in enumerate([(60, 50, 500, 510), (61, 52, 500, 505), (60.5, 51, 501, 507)]):
        for s in ch03.START_LABELS:
            rows.append({"start": s, "algorithm": "A2C", "seed": seed, "avg_sinr_db": a_sinr, "best_sinr_db": 66,
                         "worst_sinr_db": 40, "flight_distance_m": a_dist, "reached_goal": True})
            rows.append({"start": s, "algorithm": "DQN", "seed": seed, "avg_sinr_db": d_sinr, "best_sinr_db": 66,
                         "worst_sinr_db": 40, "flight_distance_m": d_dist, "reached_goal": True})
    ours = pd.DataFrame(rows)
    v = ch03.claims(ours)["holds"]
    assert list(v) == ["yes", "yes", "yes", "yes"]
    ours.loc[(ours.start == "[0, 0]") & (ours.algorithm == "A2C"), "avg_sinr_db"] = 40
    ours.loc[(ours.start == "[70, 0]") & (ours.algorithm == "A2C"), "flight_distance_m"] = 700
    v = ch03.claims(ours)["holds"].tolist()
    # each claim holds for every start (claims.every): one start refuted is a "no" (combine said "partly")
    assert v[:2] == ["no", "no"]
    ours["avg_sinr_db"] = np.where(ours.algorithm == "A2C", 0, 50)
    assert ch03.claims(ours)["holds"].iloc[0] == "no"
    # a 1 dB edge inside a 3 dB spread over seeds is not a yes
    noisy = ours.copy()
    spread = noisy["seed"].map({0: 3.0, 1: -3.0, 2: 0.0})
    noisy["avg_sinr_db"] = np.where(noisy.algorithm == "A2C", 61 + spread, 60)
    assert ch03.claims(noisy)["holds"].iloc[0] == "undetermined"


def test_full_agents_are_a_set_of_their_own():
    assert ch03.pretrained_name("DQN", 0) == ch03.pretrained_name("DQN", 0, budget="smoke") == "dqn_w050-050_seed0"
    assert ch03.pretrained_name("A2C", 2, budget="full") == "a2c_w050-050_full_seed2"
    quick = ch03.training_jobs(ch03.CONFIG.quick, [0, 1, 2])
    full = ch03.training_jobs(ch03.CONFIG.full, [0, 1, 2])
    assert len(quick) == 2 * (3 + len(ch03.OMEGA_SETTINGS) - 1) and len(full) == 6
    assert {w for _, _, w in full} == {ch03.DEFAULT_OMEGA}
    names_q = {ch03.pretrained_name(a, s, w, "quick") for a, s, w in quick}
    names_f = {ch03.pretrained_name(a, s, w, "full") for a, s, w in full}
    assert len(names_f) == 6 and not names_q & names_f
    with pytest.raises(ValueError, match="seed"):
        ch03.training_jobs(ch03.CONFIG.quick, [])


def test_train_smoke_writes_loadable_records():
    paths = ch03.train(budget="smoke", seeds=[3], progress=False,
                       command="navlab train ch03 --budget smoke --seed 3")
    assert len(paths) == 2 * len(ch03.OMEGA_SETTINGS)
    # training writes the user's folder, never the shipped agents
    assert all(p.parent == user_dir(ch03.CHAPTER) for p in paths)
    assert not list(user_dir(ch03.CHAPTER).glob("*.tmp"))
    rec = json.loads(paths[0].with_suffix(".json").read_text())
    assert rec["seed"] == 3 and rec["budget"] == "smoke" and rec["command"].endswith("--seed 3")
    assert rec["env_params"]["scene"]["buildings"]
    model = ch03.load_agent("DQN", 3)
    assert ch03.fly(model, "DQN", 0)["steps"] > 0


def test_training_is_reproducible():
    small = dataclasses.replace(ch03.CONFIG.smoke, steps=100)
    a, _, _ = ch03.train_agent("A2C", small, 1)
    b, _, _ = ch03.train_agent("A2C", small, 1)
    fa, fb = ch03.fly(a, "A2C", 1), ch03.fly(b, "A2C", 1)
    assert np.array_equal(fa["path"], fb["path"])


def test_experiment_is_registered():
    exp = get("ch03")
    assert exp.train is ch03.train and exp.default_seeds("quick") == [0, 1, 2]


def test_reward_variant_flights_train_in_the_variant_and_report_each_start():
    small = dataclasses.replace(ch03.CONFIG.smoke, steps=200)  # a config object, as the package passes it
    flights = ch03.reward_variant_flights("A2C", small, 0, sinr_reward="literal")
    assert [f["start"] for f in flights] == list(ch03.START_LABELS)
    for f in flights:
        assert f["steps"] >= 1 and np.isfinite(f["return"]) and len(f["end"]) == 2
        if f["truncated"]:  # only the 60-step limit truncates
            assert f["steps"] == 60 and not f["reached_goal"]
    with pytest.raises(ValueError, match="sinr_reward"):
        ch03.reward_variant_flights("A2C", "smoke", 0, sinr_reward="half")  # a budget name, as notebook 03 passes it
