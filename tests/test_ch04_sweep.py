"""The ch04 sweep through the kit's engine: one result file per run, rerun skips, joblib and Ray backends."""

import json
import os

import pytest

from navlab.cli import main
from navlab.envs.usv import grid_names
from navlab.experiments import ch04, ch04_eval, ch04_train
from navlab.sweep import SweepRun, load_results, run_sweep


def test_sweep_runs_are_exactly_the_issues_full_set():
    """`navlab sweep ch04 --budget full` = the whole grid + D2 for seed 0, the CA1 grid for seeds 1-2,
    the CA1 grid for seed 0 with the tuned PPO settings; one run per job, ids unique."""
    runs = ch04.sweep_runs("smoke", [0], {})
    assert len(runs) == 54 and len({r.run_id for r in runs}) == 54
    key = {(r.params["scenario"], r.params["agent"], r.params["seed"], r.params["ppo"]) for r in runs}
    grid = grid_names()
    want = {(s, a, 0, "sb3_defaults") for s in ch04.SCENARIOS for a in grid}
    want |= {("CA1", a, s, "sb3_defaults") for s in (1, 2) for a in grid}
    want |= {("CA1", a, 0, "tuned") for a in grid}
    assert key == want
    d2 = {(r.params["scenario"], r.params["agent"]) for r in runs if r.params["d2"]}
    assert d2 == set(ch04.DISTURBED_AGENT.items())
    assert all(r.params["seed"] == 0 for r in runs if r.params["d2"])
    assert not any(r.params["ship"] for r in runs)
    assert all(r.params["budget"] == "smoke" for r in runs)
    # the same set from --seeds 0-2; the plan puts CA1 of every seed first
    assert [r.run_id for r in ch04.sweep_runs("smoke", [0, 1, 2], {})] == [r.run_id for r in runs]
    assert [r.params["scenario"] for r in runs[:27]] == ["CA1"] * 27
    # what the full sweep trains: the paper's budget with SB3's own PPO defaults
    full = ch04.sweep_runs("full", [0], {"ship": "1"})
    assert all(r.params["ship"] and r.params["budget"] == "full" for r in full) and len(full) == 54
    assert full[0].params["command"].startswith("navlab train ch04 --budget full --seed 0,1,2 --ship")
    n_agents = sum(1 + r.params["d2"] for r in full)
    assert n_agents == 57


def test_full_agents_are_a_set_of_their_own():
    """Shipping the full set must not replace the quick agents (issue #12 ships both): every full
    name carries the tag, no full name is a quick name, smoke reads the quick set."""
    assert ch04.agent_set("smoke") == ch04.agent_set("quick") == "quick" and ch04.agent_set("full") == "full"
    assert ch04.agent_file_name("CA1", "C_2_3", 0, budget="full") == "CA1_C_2_3_full_s0"
    assert ch04.agent_file_name("CA1", "C_2_3", 0, "tuned", "full") == "CA1_C_2_3_tuned_full_s0"
    assert ch04.agent_file_name("CA1", "C_2_3", 0, budget="smoke") == "CA1_C_2_3_s0"
    quick = {n for j in ch04.training_plan([0], replicates=[1, 2]) for n in j.names()}
    full = {n for j in ch04.training_plan([0], replicates=[1, 2], budget="full") for n in j.names()}
    assert len(full) == len(quick) == 57 and not quick & full
    assert all("_full_s" in n for n in full) and not any("_full" in n for n in quick)
    assert {r.run_id for r in ch04.sweep_runs("full", [0], {})} == {f"{n}_full" for n in
                                                                   (j.name for j in ch04.training_plan([0], replicates=[1, 2], budget="full"))}
    # the full set's D2 agent and its D1 row keep the table names
    d2 = next(j for j in ch04.training_plan([0], budget="full") if j.d2)
    assert d2.d2_name == "CA1_C_2_1_D2_full_s0"
    # a seed with only quick agents has no full agents: the full run does not borrow them
    assert ch04.scenario_seeds("CA1", budget="quick") and ch04.scenario_seeds("CA1", [1], budget="full") in ([], [1])
    if not ch04.scenario_seeds("CA1", [1], budget="full"):
        with pytest.raises(FileNotFoundError, match="full"):
            ch04.load_agent("CA1", "C_1_1", 1, budget="full")


def test_sweep_options_filter_and_reject():
    only = ch04.sweep_runs("smoke", [0], {"scenarios": "CA2", "replicates": "", "tuned": "0"})
    assert len(only) == 9 and {r.params["scenario"] for r in only} == {"CA2"}
    assert ch04.sweep_runs("smoke", [3], {"agents": "C_1_1", "replicates": "", "tuned": "0"})[0].run_id == "CA1_C_1_1_s3_smoke"
    with pytest.raises(ValueError, match="CA7"):
        ch04.sweep_runs("smoke", [0], {"scenarios": "CA7"})
    with pytest.raises(ValueError):
        ch04.sweep_runs("smoke", [0], {"agents": "C_9_9"})
    with pytest.raises(ValueError, match="ship"):
        ch04.sweep_runs("smoke", [0], {"ship": "yes"})
    with pytest.raises(ValueError, match="replicates"):
        ch04.sweep_runs("smoke", [0], {"replicates": "one"})


def test_ppo_defaults_come_from_sb3_and_the_old_tuning_is_an_option():
    import inspect

    from stable_baselines3 import PPO

    sig = inspect.signature(PPO.__init__).parameters
    cfg = ch04.PPO_SETTINGS["sb3_defaults"]
    for k in ch04.PPO_FIELDS:
        assert getattr(cfg, k) == sig[k].default, k
    assert ch04.ppo_setting(None) is cfg and all(ch04.CONFIG(b).ppo == cfg for b in ("smoke", "quick", "full"))
    assert (cfg.n_steps, cfg.batch_size, cfg.n_epochs) == (2048, 64, 10)  # SB3 2.x, as installed
    tuned = ch04.ppo_setting("tuned")
    assert (tuned.n_steps, tuned.batch_size, tuned.n_epochs) == (1024, 128, 5)
    assert ch04.agent_file_name("CA1", "C_2_3", 0, "tuned") == "CA1_C_2_3_tuned_s0"
    assert ch04.agent_file_name("CA1", "C_2_3", 0) == "CA1_C_2_3_s0"
    with pytest.raises(ValueError, match="tuned"):
        ch04.ppo_setting("fast")
    model = ch04.build_ppo(ch04.USVEnv(ch04.env_params("CA1", "C_1_1")), 0)
    assert (model.n_steps, model.batch_size, model.n_epochs) == (2048, 64, 10)
    assert ch04.chapter_allocation() == "qp"  # the paper's force/moment action (Eq. 2)


def _run(agent: str, scenario: str = "CA2", seed: int = 0) -> SweepRun:
    return ch04.sweep_runs("smoke", [seed], {"agents": agent, "scenarios": scenario, "replicates": "", "tuned": "0"})[0]


def test_run_writes_one_file_and_rerun_skips(tmp_path):
    run = _run("C_2_1")
    [path] = run_sweep([run], ch04.sweep_run_one, tmp_path, progress=False)
    data = json.loads(path.read_text())
    assert data["params"]["agent"] == "C_2_1" and len(data["result"]["episodes"]["outcome"]) == 3
    mtime = os.stat(path).st_mtime_ns
    run_sweep([run], ch04.sweep_run_one, tmp_path, progress=False)  # finished -> skipped, file untouched
    assert os.stat(path).st_mtime_ns == mtime
    assert not list(tmp_path.glob("*.tmp"))
    frame = ch04.sweep_episodes(load_results(tmp_path))
    assert set(frame["agent"]) == {"C_2_1"} and len(frame) == 3
    assert set(ch04.claims({"CA2": frame.assign(name="C_1_1")})["holds"]) <= {"yes", "partly", "no", "undetermined"}


def test_interrupted_sweep_keeps_finished_runs(tmp_path, monkeypatch):
    runs = [_run("C_1_1"), _run("C_3_3")]
    real = ch04_train.train_agent

    def flaky(scenario, agent, seed, cfg, progress=False, ppo=None):
        if agent == "C_3_3":
            raise KeyboardInterrupt("simulated interrupt")
        return real(scenario, agent, seed, cfg, ppo=ppo)

    monkeypatch.setattr(ch04_train, "train_agent", flaky)  # train_job's module: the facade's name would not reach it
    with pytest.raises(KeyboardInterrupt):
        run_sweep(runs, ch04.sweep_run_one, tmp_path, progress=False)
    assert [p.name for p in tmp_path.glob("*.json")] == [f"{runs[0].run_id}.json"]
    assert not list(tmp_path.glob(".*tmp"))
    calls = []
    monkeypatch.setattr(ch04_train, "train_agent", lambda *a, **k: calls.append(a[1]) or real(*a[:4], **k))
    run_sweep(runs, ch04.sweep_run_one, tmp_path, progress=False)
    assert calls == ["C_3_3"]  # only the unfinished run is redone


def test_bad_backend_and_duplicate_ids(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        run_sweep([], ch04.sweep_run_one, tmp_path, backend="dask")
    with pytest.raises(ValueError, match="unique"):
        run_sweep([_run("C_1_1"), _run("C_1_1")], ch04.sweep_run_one, tmp_path)


@pytest.fixture(scope="module")
def c12_cli_result(tmp_path_factory) -> dict:
    """`navlab sweep ch04` for one smoke run (CA2, C_1_2, seed 0), once for this module: the CLI test checks it,
    and the same-seed and Ray tests compare their own runs of it with it (one training fewer each)."""
    out = tmp_path_factory.mktemp("cli_sweep")
    rc = main(["sweep", "ch04", "--budget", "smoke", "--seeds", "0", "--set", "scenarios=CA2", "--set", "agents=C_1_2",
               "--set", "replicates=", "--set", "tuned=0", "--out", str(out), "--no-progress"])
    files = list(out.glob("*.json"))
    return {"rc": rc, "files": files, "data": json.loads(files[0].read_text()) if len(files) == 1 else None}


def test_cli_sweep(tmp_path, capsys, c12_cli_result):
    assert c12_cli_result["rc"] == 0 and len(c12_cli_result["files"]) == 1
    assert c12_cli_result["data"]["run_id"] == _run("C_1_2").run_id
    assert main(["sweep", "ch04", "--budget", "huge", "--out", str(tmp_path)]) == 2
    assert "unknown budget" in capsys.readouterr().err
    assert main(["sweep", "ch04", "--set", "colour=red", "--out", str(tmp_path)]) == 2
    assert "colour" in capsys.readouterr().err


def test_ray_backend_on_a_local_instance(tmp_path, c12_cli_result):
    """The same run on a local Ray instance (another process) gives the CLI's episodes."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        paths = run_sweep([_run("C_1_2")], ch04.sweep_run_one, tmp_path, backend="ray", progress=False)
        data = json.loads(paths[0].read_text())
        assert data["params"]["agent"] == "C_1_2" and len(data["result"]["episodes"]["outcome"]) == 3
        assert data["result"]["episodes"] == c12_cli_result["data"]["result"]["episodes"]
    finally:
        ray.shutdown()


def test_same_seed_same_result(tmp_path, c12_cli_result):
    """One seed, one result: the run again (the joblib backend, in this process) gives the CLI run's episodes."""
    a = json.loads(run_sweep([_run("C_1_2")], ch04.sweep_run_one, tmp_path / "a", progress=False)[0].read_text())
    assert a["result"]["episodes"] == c12_cli_result["data"]["result"]["episodes"]
    assert len(a["result"]["episodes"]["outcome"]) == 3


def test_training_records_a_validation_curve():
    """PPO agents keep a training curve on validation variations that are not the evaluation ones."""
    model = ch04.train_agent("CA2", "C_1_3", 0, ch04.CONFIG.smoke)
    hist = model.navlab_eval_history
    steps = [h[0] for h in hist]
    assert steps == sorted(set(steps)) and steps[-1] == model.num_timesteps and len(hist) >= 2
    assert all(0.0 <= h[1] <= 1.0 for h in hist)
    val = set(range(ch04.VALIDATION_SEED, ch04.VALIDATION_SEED + 3000))
    assert not val & set(ch04.eval_seeds("CA2", 200))
    with pytest.raises(TypeError, match="Ch04Config"):  # leaf functions take the config object, not a budget name
        ch04.train_agent("CA2", "C_1_3", 0, "smoke")


def test_shipping_sweep_saves_agents_curves_and_the_evaluation_cache(tmp_path, monkeypatch):
    """--set ship=1: the run's agents land in the shipped folder with their records (PPO setting,
    training curve, floor) and their evaluation is cached; here the shipped folder is a temporary one."""
    import navlab.pretrained as store

    monkeypatch.setattr(store, "shipped_dir", lambda chapter: tmp_path / "shipped" / chapter)
    monkeypatch.setattr(ch04_eval, "shipped_dir", lambda chapter: tmp_path / "shipped" / chapter)  # cache_path's
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path / "user"))
    run = ch04.sweep_runs("smoke", [4], {"agents": "C_1_3", "scenarios": "CA2", "replicates": "", "tuned": "0",
                                         "ship": "1"})[0]
    assert run.params["d2"]  # C_1_3 is CA2's D agent
    [path] = run_sweep([run], ch04.sweep_run_one, tmp_path / "out", progress=False)
    result = json.loads(path.read_text())["result"]
    assert set(result["agents"]) == {"CA2_C_1_3_s4", "CA2_C_1_3_D1_s4", "CA2_C_1_3_D2_s4"}  # D1: evaluated only
    recs = {r.name: r for r in store.list_pretrained("ch04", source="shipped")}
    assert set(recs) == {"CA2_C_1_3_s4", "CA2_C_1_3_D2_s4"}
    rec = recs["CA2_C_1_3_s4"]
    assert rec.command.startswith("navlab train ch04 --budget smoke") and "navlab sweep ch04" in rec.extra["run_by"]
    assert rec.extra["ppo"]["n_steps"] == 2048 and len(rec.extra["eval_history"]) >= 2
    assert rec.extra["quality_floor"]["episodes"] == ch04.QUALITY_EPISODES
    cached = json.loads(ch04.cache_path("shipped", 3).read_text())
    assert {k.split("|")[0] for k in cached} == {"CA2_C_1_3_s4", "CA2_C_1_3_D2_s4"}
    assert len(cached) == 3  # the agent undisturbed and disturbed (the D1 row), and its D2 continuation
    # the smoke entries are evaluated on their own (what evaluate() gives for 3 episodes), here equal to ep
    fresh = ch04.evaluate(ch04.load_agent("CA2", "C_1_3", 4), "CA2", ch04.reward_for("C_1_3"), 3)
    key = next(k for k in cached if k.startswith("CA2_C_1_3_s4|") and k.split("|")[2] ==
               ch04.evaluation_key(recs["CA2_C_1_3_s4"], ch04.env_params("CA2", "C_1_3"), 3).split("|")[2])
    assert cached[key]["outcome"] == fresh["outcome"].tolist()
    assert cached[key]["return"] == fresh["return"].tolist()
    frame = ch04.sweep_episodes(load_results(tmp_path / "out"))
    assert set(frame["name"]) == {"C_1_3", "C_1_3_D1", "C_1_3_D2"} and len(frame) == 9
