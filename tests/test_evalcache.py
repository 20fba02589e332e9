"""navlab.evalcache: keys, locked merging writes, frame <-> columns, cached-vs-fresh differences."""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp

import numpy as np
import pandas as pd
import pytest

from navlab import evalcache as ec

COLUMNS = ("variation", "outcome", "steps", "distance", "return")


def _frame() -> pd.DataFrame:
    return pd.DataFrame({"variation": [7, 8, 9], "outcome": ["target_reached", "collision", "step_limit"],
                         "steps": [40, 12, 300], "distance": [3.25, np.nan, 10.0], "return": [1.5, -np.inf, 0.1]})


def test_hashes(tmp_path):
    p = tmp_path / "w.zip"
    p.write_bytes(b"weights")
    assert ec.file_sha256(p) == hashlib.sha256(b"weights").hexdigest()
    assert ec.json_sha256({"b": 1, "a": [1, 2]}) == ec.json_sha256({"a": [1, 2], "b": 1})  # key order is no change
    assert ec.json_sha256({"a": 1}) != ec.json_sha256({"a": 1.5})


def test_frame_round_trip_keeps_values_and_types():
    f = _frame()
    cols = ec.frame_to_columns(f, COLUMNS)
    assert cols["distance"][1] is None and cols["return"][1] is None  # JSON has no NaN / inf
    back = ec.columns_to_frame(json.loads(json.dumps(cols)), COLUMNS, text=("outcome",), integer=("variation", "steps"))
    assert back["variation"].dtype == int and back["steps"].dtype == int and back["outcome"].tolist() == f["outcome"].tolist()
    np.testing.assert_array_equal(back["distance"].to_numpy(), f["distance"].to_numpy())
    assert np.isnan(back["return"].iloc[1])  # -inf comes back as missing, not as a number
    assert back["return"].iloc[0] == 1.5


def test_writes_merge_and_drop_stale_versions(tmp_path):
    p = tmp_path / "cache" / "evaluation_3episodes.json"
    ec.write_cache_entries(p, {"A_s0|model=1|env=a": {"x": [1]}})
    ec.write_cache_entries(p, {"B_s0|model=7|env=a": {"x": [2]}})
    ec.write_cache_entries(p, {"A_s0|model=1|env=b": {"x": [3]}})  # same version, other env: kept
    assert sorted(ec.read_cache(p)) == ["A_s0|model=1|env=a", "A_s0|model=1|env=b", "B_s0|model=7|env=a"]
    ec.write_cache_entries(p, {"A_s0|model=2|env=a": {"x": [4]}})  # a new version: A's old entries go
    assert sorted(ec.read_cache(p)) == ["A_s0|model=2|env=a", "B_s0|model=7|env=a"]
    assert not list(p.parent.glob("*.tmp")) and not list(p.parent.glob(".*tmp"))


@pytest.mark.parametrize("text", ["{ not json", "[1, 2]", ""])
def test_unreadable_cache_is_empty_and_rewritten(tmp_path, text):
    p = tmp_path / "c.json"
    p.write_text(text)
    assert ec.read_cache(p) == {}
    ec.write_cache_entries(p, {"A|v=1": 1})
    assert json.loads(p.read_text()) == {"A|v=1": 1}
    assert ec.read_cache(tmp_path / "missing.json") == {}


def _writer(path: str, i: int) -> None:
    for j in range(5):
        ec.write_cache_entries(path, {f"agent{i}_{j}|model=1": [i, j]})


def test_parallel_writers_lose_nothing(tmp_path):
    """The folder lock serialises read-merge-write: every entry of every process survives."""
    p = tmp_path / "c.json"
    ctx = mp.get_context("spawn" if mp.get_start_method(allow_none=True) == "spawn" else "fork")
    procs = [ctx.Process(target=_writer, args=(str(p), i)) for i in range(3)]
    for q in procs:
        q.start()
    for q in procs:
        q.join(60)
    assert all(q.exitcode == 0 for q in procs)
    assert len(ec.read_cache(p)) == 15


def test_relative_differences_and_violations():
    a = _frame()
    assert ec.relative_differences(a, a, ["distance", "return", "steps"]) == {
        "outcome_flips": 0, "episodes": 3, "distance": 0.0, "return": 0.0, "steps": 0.0}
    b = a.copy()
    b.loc[0, "distance"] = 3.25 * 1.02
    b.loc[2, "steps"] = 330
    d = ec.relative_differences(a, b, ["distance", "steps"])
    assert d["distance"] == pytest.approx(0.02) and d["steps"] == pytest.approx(0.1)
    tol = {"distance": 0.05, "steps": 0.05}
    assert ec.tolerance_violations(d, tol) == ["steps differs by 0.1 (relative) > 0.05"]
    c = a.copy()
    c.loc[1, "distance"] = 4.0  # present where the cache has none
    c.loc[1, "outcome"] = "target_reached"
    d = ec.relative_differences(a, c, ["distance"])
    assert d["distance"] == np.inf and d["outcome_flips"] == 1
    assert ec.tolerance_violations(d, {"distance": 0.05})[0] == "1 outcome(s) differ"
    with pytest.raises(ValueError, match="length"):
        ec.relative_differences(a, a.iloc[:2], ["distance"])
