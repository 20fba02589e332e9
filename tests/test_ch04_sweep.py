"""The ch04 sweep through the kit's engine: one result file per run, rerun skips, joblib and Ray backends."""

import json
import os

import pytest

from navlab.cli import main
from navlab.experiments import ch04
from navlab.sweep import SweepRun, load_results, run_sweep


def test_sweep_runs_cover_table1_scenarios_and_seeds():
    runs = ch04.sweep_runs("smoke", [0, 1], {})
    assert len(runs) == 9 * 3 * 2
    assert len({r.run_id for r in runs}) == len(runs)
    with pytest.raises(ValueError, match="CA7"):
        ch04.sweep_runs("smoke", [0], {"scenarios": "CA7"})
    with pytest.raises(ValueError):
        ch04.sweep_runs("smoke", [0], {"agents": "C_9_9"})


def _run(agent: str, scenario: str = "CA2", seed: int = 0) -> SweepRun:
    return ch04.sweep_runs("smoke", [seed], {"agents": agent, "scenarios": scenario})[0]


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
    real = ch04.train_agent

    def flaky(scenario, agent, seed, budget=None, progress=False):
        if agent == "C_3_3":
            raise KeyboardInterrupt("simulated interrupt")
        return real(scenario, agent, seed, budget)

    monkeypatch.setattr(ch04, "train_agent", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(runs, ch04.sweep_run_one, tmp_path, progress=False)
    assert [p.name for p in tmp_path.glob("*.json")] == [f"{runs[0].run_id}.json"]
    assert not list(tmp_path.glob(".*tmp"))
    calls = []
    monkeypatch.setattr(ch04, "train_agent", lambda *a, **k: calls.append(a[1]) or real(*a[:3], a[3]))
    run_sweep(runs, ch04.sweep_run_one, tmp_path, progress=False)
    assert calls == ["C_3_3"]  # only the unfinished run is redone


def test_bad_backend_and_duplicate_ids(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        run_sweep([], ch04.sweep_run_one, tmp_path, backend="dask")
    with pytest.raises(ValueError, match="unique"):
        run_sweep([_run("C_1_1"), _run("C_1_1")], ch04.sweep_run_one, tmp_path)


def test_cli_sweep(tmp_path, capsys):
    rc = main(["sweep", "ch04", "--budget", "smoke", "--seeds", "0", "--set", "scenarios=CA2", "--set", "agents=C_1_3",
               "--out", str(tmp_path), "--no-progress"])
    assert rc == 0 and len(list(tmp_path.glob("*.json"))) == 1
    assert main(["sweep", "ch04", "--budget", "huge", "--out", str(tmp_path)]) == 2
    assert "unknown budget" in capsys.readouterr().err
    assert main(["sweep", "ch04", "--set", "colour=red", "--out", str(tmp_path)]) == 2
    assert "colour" in capsys.readouterr().err


def test_ray_backend_on_a_local_instance(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        paths = run_sweep([_run("C_1_2")], ch04.sweep_run_one, tmp_path, backend="ray", progress=False)
        data = json.loads(paths[0].read_text())
        assert data["params"]["agent"] == "C_1_2" and len(data["result"]["episodes"]["outcome"]) == 3
    finally:
        ray.shutdown()


def test_same_seed_same_result(tmp_path):
    run = _run("C_3_3", "CA1", 3)
    a = json.loads(run_sweep([run], ch04.sweep_run_one, tmp_path / "a", progress=False)[0].read_text())
    b = json.loads(run_sweep([run], ch04.sweep_run_one, tmp_path / "b", progress=False)[0].read_text())
    assert a["result"]["episodes"] == b["result"]["episodes"]


def test_training_records_a_validation_curve():
    """PPO agents keep a training curve on validation variations that are not the evaluation ones."""
    model = ch04.train_agent("CA2", "C_1_3", 0, "smoke")
    hist = model.navlab_eval_history
    steps = [h[0] for h in hist]
    assert steps == sorted(set(steps)) and steps[-1] == model.num_timesteps and len(hist) >= 2
    assert all(0.0 <= h[1] <= 1.0 for h in hist)
    val = set(range(ch04.VALIDATION_SEED, ch04.VALIDATION_SEED + 3000))
    assert not val & set(ch04.eval_seeds("CA2", 200))
