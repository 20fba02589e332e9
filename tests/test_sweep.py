"""The chapter-agnostic sweep engine on a toy run function."""

import json

import pytest

from navlab.sweep import SweepRun, load_results, parse_options, run_sweep


def square(params):
    return {"y": params["x"] ** 2}


def test_one_file_per_run_resumable_and_parallel(tmp_path):
    runs = [SweepRun(f"x{i}", {"x": i}) for i in range(4)]
    paths = run_sweep(runs, square, tmp_path, n_jobs=2, progress=False)
    assert [p.name for p in paths] == ["x0.json", "x1.json", "x2.json", "x3.json"]
    assert [r["result"]["y"] for r in load_results(tmp_path)] == [0, 1, 4, 9]
    paths[2].write_text(json.dumps({"run_id": "x2", "params": {"x": 2}, "result": {"y": -1}, "seconds": 0}))
    run_sweep(runs, square, tmp_path, progress=False)  # finished runs are skipped, not redone
    assert json.loads(paths[2].read_text())["result"]["y"] == -1


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="run id"):
        SweepRun("a b", {})
    with pytest.raises(ValueError, match="n_jobs"):
        run_sweep([SweepRun("a", {})], square, tmp_path, n_jobs=0)
    with pytest.raises(ValueError, match="unknown sweep option 'z'"):
        parse_options(["z=1"], {"agents": "..."})
    with pytest.raises(ValueError, match="key=value"):
        parse_options(["agents"], {"agents": "..."})
    assert parse_options(["agents=a,b"], {"agents": "..."}) == {"agents": "a,b"}
    assert load_results(tmp_path / "none") == []


def test_atomic_writes_leave_ordinary_permissions(tmp_path):
    import os
    import stat

    from navlab.fileio import atomic_write_json

    path = atomic_write_json(tmp_path / "x.json", {"a": 1})
    mode = stat.S_IMODE(os.stat(path).st_mode)
    assert mode & stat.S_IRGRP and mode & stat.S_IROTH  # not mkstemp's private 0600
