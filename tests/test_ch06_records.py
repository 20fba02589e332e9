"""Chapter 06 records: bounded training histories, the stored smoothness statistic, shipping a user agent."""

import dataclasses
import json

import numpy as np
import pytest

from navlab import pretrained
from navlab.experiments import ch06, ch06_train


def _extra(n_updates=5000, n_episodes=150, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(500, 500 + n_updates)
    loss = -2.0 + 0.3 * rng.standard_normal(n_updates) + np.linspace(0, 1, n_updates)
    return {"actor_loss": [[int(a), float(b)] for a, b in zip(t, loss)], "stage_start": [0, 3500, 4500],
            "curriculum": ["elementary", "intermediate", "advanced"],
            "train_episodes": [[int(i * 30), float(rng.normal()), "target_reached" if i % 3 else "collision"]
                               for i in range(n_episodes)],
            "label": "SAC", "quality_floor": {"metric": "success_rate", "min": 0.2, "episodes": 5}}


def test_compact_history_bounds_rows_and_keeps_the_full_history_statistic():
    extra = _extra()
    full = ch06.roughness(extra["actor_loss"], 4500)
    out = ch06.compact_history(extra)
    assert len(out["actor_loss"]) <= ch06.HISTORY_POINTS and len(out["actor_loss"][0]) == 3
    assert out["actor_loss_updates"] == 5000
    assert out["actor_loss_roughness"]["advanced"] == pytest.approx(full, rel=1e-12)
    assert ch06.record_roughness(out) == pytest.approx(ch06.record_roughness(extra), rel=1e-12)
    # the statistic must come from the full history: recomputed on the binned curve it is far smaller
    binned = [[t, m] for t, m, _ in out["actor_loss"]]
    assert ch06.roughness(binned, 4500) < 0.5 * full
    # everything else is kept; short episode lists stay as they are; idempotent
    assert out["train_episodes"] == extra["train_episodes"] and out["quality_floor"] == extra["quality_floor"]
    assert ch06.compact_history(out) == out
    # bins stay within their stage: no bin's timestep crosses a stage start
    ts = [r[0] for r in out["actor_loss"]]
    assert ts == sorted(ts) and sum(1 for x in ts if x >= 4500) == pytest.approx(400 * 1000 / 5000, abs=2)


def test_compact_history_bins_long_episode_lists():
    out = ch06.compact_history(_extra(n_updates=100, n_episodes=2000), max_points=200)
    eps = out["train_episodes"]
    assert len(eps) == 200 and "fraction" in out["history_format"]["train_episodes"]
    assert all(0.0 <= e[2] <= 1.0 for e in eps)
    assert np.mean([e[2] for e in eps]) == pytest.approx(2 / 3, abs=0.01)


def test_every_shipped_record_is_compact():
    recs = pretrained.list_pretrained("ch06", source="shipped")
    if not recs:
        pytest.skip("no shipped ch06 agents")
    for rec in recs:
        assert len(rec.extra["actor_loss"]) <= ch06.HISTORY_POINTS, rec.name
        assert np.isfinite(ch06.record_roughness(rec.extra)), rec.name
        assert len(rec.extra.get("train_episodes", [])) <= ch06.HISTORY_POINTS, rec.name
        assert rec.path.with_suffix(".json").stat().st_size < 60_000, rec.name


def test_shipped_table1_methods_have_three_seeds():
    names = {r.name for r in pretrained.list_pretrained("ch06", source="shipped")}
    if not names:
        pytest.skip("no shipped ch06 agents")
    assert {ch06.file_name(n, s, "quick") for n in ch06.TABLE1_AGENTS for s in (0, 1, 2)} <= names


TINY = dataclasses.replace(ch06.CONFIG.smoke, stage_steps=(40, 20, 20), random_steps=20, max_steps=30,
                           net_arch=(16,), batch_size=16, buffer_size=800, eval_episodes=1)


@pytest.fixture
def tiny(monkeypatch, tmp_path):
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path / "user"))
    monkeypatch.setattr(pretrained, "shipped_dir", lambda chapter: tmp_path / "shipped" / chapter)
    return tmp_path


def test_ship_reuses_the_user_agent_instead_of_training(tiny, monkeypatch):
    [user] = ch06.train("smoke", [0], progress=False, agents=["td3"], cfg=TINY)
    rec_user = pretrained.read_record(user, "user")

    def no_training(*a, **k):
        raise AssertionError("ship=True retrained an agent the user folder already holds")
    monkeypatch.setattr(ch06_train, "train_agent", no_training)
    [shipped] = ch06.train("smoke", [0], progress=False, agents=["td3"], ship=True,
                           command="navlab train ch06 --budget smoke --seed 0 --ship", cfg=TINY)
    assert shipped.parent == tiny / "shipped" / "ch06"
    rec = pretrained.read_record(shipped, "shipped")
    assert rec.command == rec_user.command and rec.env_params == rec_user.env_params and rec.budget == "smoke"
    assert rec.extra["shipped"]["command"].endswith("--ship")
    assert rec.extra["actor_loss_roughness"] == rec_user.extra["actor_loss_roughness"]
    params = ch06.recorded_env_params(ch06.AGENTS["td3"], TINY)
    a = pretrained.load_record_model(rec_user, params).policy.state_dict()
    b = pretrained.load_record_model(rec, params).policy.state_dict()
    assert all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)
    # a user agent trained on other env parameters is not shipped: it is trained afresh (here: refused)
    meta = json.loads(user.with_suffix(".json").read_text())
    meta["env_params"]["task"]["alphas"] = [1.0] * 5
    user.with_suffix(".json").write_text(json.dumps(meta))
    for f in (shipped, shipped.with_suffix(".json")):
        f.unlink()
    with pytest.raises(AssertionError, match="retrained"):
        ch06.train("smoke", [0], progress=False, agents=["td3"], ship=True, cfg=TINY)


def test_compact_records_rewrites_json_only(tiny):
    [zip_path] = ch06.train("smoke", [0], progress=False, agents=["sac"], cfg=TINY)
    js = zip_path.with_suffix(".json")
    meta = json.loads(js.read_text())
    full = [[500 + i, float(np.sin(i))] for i in range(3000)]
    meta["extra"].pop("actor_loss_roughness")
    meta["extra"]["actor_loss"] = full  # a record written before histories were compacted
    js.write_text(json.dumps(meta))
    before = zip_path.read_bytes()
    assert ch06.compact_records("user") == [js]
    new = json.loads(js.read_text())
    assert zip_path.read_bytes() == before
    assert len(new["extra"]["actor_loss"]) <= ch06.HISTORY_POINTS
    assert ch06.record_roughness(new["extra"]) == pytest.approx(ch06.record_roughness(meta["extra"]))
    assert {k: v for k, v in new.items() if k != "extra"} == {k: v for k, v in meta.items() if k != "extra"}
    assert ch06.compact_records("user") == []  # idempotent
