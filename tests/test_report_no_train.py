"""`navlab report --no-train`: shipped agents only, a chapter that lacks one is marked "not run", nothing is
trained; `report.json` records the agent-record hashes that keep the committed report current."""

from __future__ import annotations

import json
import os

import pandas as pd
import pytest

from navlab import claims as C
from navlab.experiments.base import Experiment, ExperimentResult, available
from navlab.pretrained import (NO_TRAIN_ENV, NotShippedError, get_or_train, no_training, save_pretrained,
                               shipped_records_hash, training_allowed)
from navlab.report import build_report, chapter_section, stale_chapters

STUDY = available()["ch01"].study  # any study with a citation


def _needs_agent(budget, seeds, progress):
    """A chapter whose run needs an agent that nobody ships: get_or_train would train it."""
    calls = []

    def fit():
        calls.append(1)
        raise AssertionError("trained although training is off")

    get_or_train("ch99", "missing_agent", env_params={"a": 1}, train_fn=fit, budget=budget, seed=0,
                 command="navlab train ch99")
    return ExperimentResult("ch99", budget, list(seeds), claims=C.claims_table([]))


def _no_agents(budget, seeds, progress):
    rows = [C.claim("x > y", "p", "o", C.greater([10, 11, 12], [5, 6, 7]))]
    return ExperimentResult("ch98", budget, list(seeds), claims=C.claims_table(rows))


def _exp(name, run):
    return Experiment(name=name, title=f"{name} study", study=STUDY, run=run, default_seeds=lambda b: [0, 1])


def test_no_training_refuses_to_train_names_the_command_and_restores_the_environment():
    before = {k: os.environ.get(k) for k in (NO_TRAIN_ENV, "NAVLAB_USER_PRETRAINED")}
    assert training_allowed()
    with no_training():
        assert not training_allowed()
        with pytest.raises(NotShippedError, match=r"ch99: agent 'missing_agent' is not shipped at budget 'smoke'.*"
                                                  r"navlab train ch99 --budget smoke --ship"):
            _needs_agent("smoke", [0], False)
    assert {k: os.environ.get(k) for k in before} == before and training_allowed()


def test_no_training_hides_the_users_own_agents(tmp_path, monkeypatch):
    """A report built on shipped agents must not fly an agent that only the user trained."""
    from stable_baselines3 import PPO
    import gymnasium as gym

    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path))
    model = PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=64, batch_size=32, device="cpu")
    save_pretrained(model, "ch99", "mine", command="test", seed=0, budget="smoke", env_params={"a": 1})
    trained = []
    fit = lambda: (trained.append(1), (model, {}))[1]  # noqa: E731
    get_or_train("ch99", "mine", env_params={"a": 1}, train_fn=fit, budget="smoke", seed=0, command="t")
    assert trained == []  # found in the user folder
    with no_training(), pytest.raises(NotShippedError):
        get_or_train("ch99", "mine", env_params={"a": 1}, train_fn=fit, budget="smoke", seed=0, command="t")
    assert trained == [] and os.environ["NAVLAB_USER_PRETRAINED"] == str(tmp_path)


def test_chapter_without_its_agent_is_marked_not_run_and_the_pages_say_so(tmp_path):
    missing = chapter_section(_exp("ch99", _needs_agent), "smoke", tmp_path / "results", progress=False, train=False)
    assert missing.not_run and "navlab train ch99 --budget smoke --ship" in missing.not_run
    assert missing.claims.empty and not (tmp_path / "results" / "ch99" / "smoke").exists()
    ran = chapter_section(_exp("ch98", _no_agents), "smoke", tmp_path / "results", progress=False, train=False)
    assert not ran.not_run and ran.counts()["yes"] == 1

    from navlab.report import render_html, render_markdown, report_index

    page, md = render_html([missing, ran], "smoke", 1.0), render_markdown([missing, ran], "smoke", 1.0, {})
    assert "Not run at smoke:" in page and "**Not run at smoke:**" in md and "not run at smoke" in md
    index = report_index([missing, ran], "smoke", train=False)
    assert index["chapters"]["ch99"]["ran"] is False and index["chapters"]["ch98"]["counts"]["yes"] == 1


def test_report_json_hashes_the_shipped_records_and_staleness_is_detected(tmp_path, monkeypatch):
    import navlab.report as R

    out = tmp_path / "report"
    fakes = {"ch98": _exp("ch98", _no_agents), "ch99": _exp("ch99", _needs_agent)}
    with monkeypatch.context() as m:
        m.setattr(R, "available", lambda: fakes)
        build_report("smoke", out=out, results=tmp_path / "results", progress=False, train=False)
    index = json.loads((out / "report.json").read_text())
    assert index["budget"] == "smoke" and index["trained_for_report"] is False
    assert index["chapters"]["ch98"]["records_hash"] == shipped_records_hash("ch98", "smoke")
    assert index["chapters"]["ch99"]["ran"] is False
    assert "--no-train" in (out / "report.md").read_text()
    # a second no-train build reuses what the first flew (same records), and reruns once the records change
    saved = tmp_path / "results" / "ch98" / "smoke"
    assert json.loads((saved / "shipped_agents.json").read_text())["records_hash"] == shipped_records_hash("ch98", "smoke")
    ran = chapter_section(fakes["ch98"], "smoke", tmp_path / "results", progress=False, train=False)
    assert ran.reused
    (saved / "shipped_agents.json").write_text(json.dumps({"records_hash": "0" * 64}))
    assert not chapter_section(fakes["ch98"], "smoke", tmp_path / "results", progress=False, train=False).reused
    # a report that lacks chapters, or whose hashes are not today's records', is stale
    assert "ch02" in stale_chapters(index)
    full = {"budget": "full", "chapters": {n: {"records_hash": shipped_records_hash(n, "full")} for n in available()}}
    assert stale_chapters(full) == []
    full["chapters"]["ch04"]["records_hash"] = "0" * 64
    assert stale_chapters(full) == ["ch04"]


def test_records_hash_changes_with_a_shipped_full_record(tmp_path, monkeypatch):
    import navlab.pretrained as P

    monkeypatch.setattr(P, "shipped_dir", lambda chapter: tmp_path / chapter)
    (tmp_path / "ch99").mkdir()
    empty = P.shipped_records_hash("ch99", "full")
    (tmp_path / "ch99" / "a.json").write_text(json.dumps({"budget": "quick"}))
    assert P.shipped_records_hash("ch99", "full") == empty  # another budget's agent does not count
    (tmp_path / "ch99" / "b.json").write_text(json.dumps({"budget": "full", "seed": 0}))
    first = P.shipped_records_hash("ch99", "full")
    assert first != empty
    (tmp_path / "ch99" / "b.json").write_text(json.dumps({"budget": "full", "seed": 1}))
    assert P.shipped_records_hash("ch99", "full") != first


def test_records_hash_covers_the_chapter_s_shipped_sweep_results_of_that_budget(tmp_path, monkeypatch):
    """Chapter 05's report at full reads its shipped classifier fits (data/sweeps/ch05_classifiers_full/): a fit
    added there makes the committed report stale, as a new agent does; another budget's or chapter's does not."""
    data = tmp_path / "data"
    (data / "pretrained" / "ch99").mkdir(parents=True)
    monkeypatch.setenv("NAVLAB_DATA", str(data))
    import navlab.pretrained as P

    empty = P.shipped_records_hash("ch99", "full")
    for other in ("ch99_fits_quick", "ch98_fits_full"):
        (data / "sweeps" / other).mkdir(parents=True)
        (data / "sweeps" / other / "run.json").write_text("{}")
    assert P.shipped_records_hash("ch99", "full") == empty
    (data / "sweeps" / "ch99_fits_full").mkdir()
    (data / "sweeps" / "ch99_fits_full" / "run0.json").write_text('{"result": 1}')
    one = P.shipped_records_hash("ch99", "full")
    assert one != empty
    (data / "sweeps" / "ch99_fits_full" / "run0.json").write_text('{"result": 2}')
    assert P.shipped_records_hash("ch99", "full") not in (empty, one)


def _nothing_measured(budget, seeds, progress):
    rows = [C.claim("x > y", "Table 1", "n/a", C.undetermined("rule: needs the agents; agents not available: a_s0")),
            C.claim("NA", "None", "NaN", C.greater([10, 11, 12], [5, 6, 7]))]
    return ExperimentResult("ch97", budget, list(seeds), claims=C.claims_table(rows))


def test_a_claims_text_that_reads_like_a_missing_value_is_shown_as_written(tmp_path):
    # pandas reads "n/a", "NA", "None" and "NaN" as missing by default: the report showed an empty "ours" for
    # every claim whose agents were not trained ("n/a"); the section read back from claims.csv keeps the text
    exp = _exp("ch97", _nothing_measured)
    first = chapter_section(exp, "smoke", tmp_path / "results", progress=False)
    again = chapter_section(exp, "smoke", tmp_path / "results", progress=False)
    assert again.reused
    for s in (first, again):
        assert list(s.claims["ours"]) == ["n/a", "NaN"] and list(s.claims["claim"]) == ["x > y", "NA"]
        assert list(s.claims["paper"]) == ["Table 1", "None"]
