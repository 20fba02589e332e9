"""The sweep engine: one result file per run, rerun skips, joblib and Ray backends."""

import json
import os

import pytest

from navlab.experiments import ch04_sweep
from navlab.experiments.ch04_sweep import RunSpec, grid_specs, load_results, run_one, run_sweep


def test_grid_specs_cover_table1_scenarios_and_seeds():
    specs = grid_specs("smoke", [0, 1])
    assert len(specs) == 9 * 3 * 2
    assert len({s.run_id for s in specs}) == len(specs)
    with pytest.raises(ValueError, match="scenario"):
        grid_specs("smoke", [0], scenarios=["CA7"])


def test_run_writes_one_file_and_rerun_skips(tmp_path):
    spec = RunSpec("C_2_1", "CA2", 0, "smoke")
    path = run_one(spec, tmp_path)
    data = json.loads(path.read_text())
    assert data["spec"]["agent"] == "C_2_1" and len(data["episodes"]["outcome"]) == 3
    mtime = os.stat(path).st_mtime_ns
    run_sweep([spec], tmp_path, progress=False)  # finished -> skipped, file untouched
    assert os.stat(path).st_mtime_ns == mtime
    assert not list(tmp_path.glob("*.tmp"))
    frame = load_results(tmp_path)
    assert set(frame["agent"]) == {"C_2_1"} and len(frame) == 3


def test_interrupted_sweep_keeps_finished_runs(tmp_path, monkeypatch):
    specs = [RunSpec("C_1_1", "CA2", 0, "smoke"), RunSpec("C_3_3", "CA2", 0, "smoke")]
    from navlab.experiments import ch04

    real = ch04.train_agent

    def flaky(scenario, agent, seed, budget=None, progress=False):
        if agent == "C_3_3":
            raise KeyboardInterrupt("simulated interrupt")
        return real(scenario, agent, seed, budget)

    monkeypatch.setattr(ch04, "train_agent", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(specs, tmp_path, progress=False)
    assert [p.name for p in tmp_path.glob("*.json")] == [f"{specs[0].run_id}.json"]
    assert not list(tmp_path.glob(".*tmp"))
    calls = []
    monkeypatch.setattr(ch04, "train_agent", lambda *a, **k: calls.append(a[1]) or real(*a[:3], a[3]))
    run_sweep(specs, tmp_path, progress=False)
    assert calls == ["C_3_3"]  # only the unfinished run is redone


def test_bad_backend():
    with pytest.raises(ValueError, match="backend"):
        run_sweep([], "unused", backend="dask")


def test_main_cli(tmp_path, capsys):
    rc = ch04_sweep.main(["--budget", "smoke", "--seeds", "0", "--scenarios", "CA2", "--agents", "C_1_3",
                          "--out", str(tmp_path), "--no-progress"])
    assert rc == 0 and len(list(tmp_path.glob("*.json"))) == 1
    assert ch04_sweep.main(["--budget", "huge", "--out", str(tmp_path)]) == 2
    assert "unknown budget" in capsys.readouterr().err


def test_ray_backend_on_a_local_instance(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        spec = RunSpec("C_1_2", "CA2", 0, "smoke")
        paths = run_sweep([spec], tmp_path, backend="ray", progress=False)
        data = json.loads(paths[0].read_text())
        assert data["spec"]["agent"] == "C_1_2" and len(data["episodes"]["outcome"]) == 3
    finally:
        ray.shutdown()


def test_same_seed_same_result(tmp_path):
    spec = RunSpec("C_3_3", "CA1", 3, "smoke")
    a = json.loads(run_one(spec, tmp_path / "a").read_text())["episodes"]
    b = json.loads(run_one(spec, tmp_path / "b").read_text())["episodes"]
    assert a == b
