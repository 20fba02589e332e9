"""Chapter 06's config: one frozen Ch06Config per budget, resolved once; what records store of it is unchanged
(``extra["config"]`` = ``as_dict()``: no ``budget``, no ``checkpoint_every``), and a small config reaches the
sweep's worker through the run's parameters."""

import dataclasses
import json

import pytest

from navlab import pretrained
from navlab.budget import BUDGETS
from navlab.experiments import ch06

#: the keys of extra["config"] in every ch06 record written so far
RECORDED_KEYS = ["scale", "max_steps", "stage_steps", "random_steps", "buffer_size", "batch_size", "net_arch",
                 "eval_episodes", "learning_rate", "gamma"]


@pytest.mark.parametrize("budget", BUDGETS)
def test_each_budget_has_one_config_named_by_its_budget(budget):
    cfg = ch06.CONFIG(budget)
    assert isinstance(cfg, ch06.Ch06Config) and cfg.budget == budget
    assert list(cfg.as_dict()) == RECORDED_KEYS
    assert cfg.checkpoint_every == (10_000 if budget == "full" else None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.batch_size = 1  # type: ignore[misc]


def test_shipped_records_store_the_current_config():
    """The parameter check of a record: its stored config is today's as_dict() of its budget."""
    recs = pretrained.list_pretrained("ch06", source="shipped")
    if not recs:
        pytest.skip("no shipped ch06 agents")
    for rec in recs:
        if "config" in rec.extra:
            assert rec.extra["config"] == ch06.CONFIG(rec.budget).as_dict(), rec.name


def test_budget_is_a_label_and_params_round_trip():
    small = dataclasses.replace(ch06.CONFIG.smoke, stage_steps=(10, 5, 5), net_arch=(8,))
    assert dataclasses.replace(small, budget="quick") == small
    back = ch06.Ch06Config.from_params(json.loads(json.dumps(small.to_params())))
    assert back == small and back.budget == "smoke" and back.stage_steps == (10, 5, 5)
    with pytest.raises(ValueError, match="unknown"):
        ch06.Ch06Config.from_params({**small.to_params(), "tau": 0.01})


def test_entry_points_resolve_once_and_refuse_a_mismatch():
    small = dataclasses.replace(ch06.CONFIG.smoke, eval_episodes=2)
    assert ch06.resolve_config("smoke", small) is small and ch06.resolve_config("quick") is ch06.CONFIG.quick
    with pytest.raises(ValueError, match="budget 'full'"):
        ch06.resolve_config("full", small)
    with pytest.raises(TypeError, match="Ch06Config"):
        ch06.train_agent("sac", 0, "smoke")  # type: ignore[arg-type]  leaf functions take the object


def test_the_sweep_carries_a_small_config_but_not_the_budgets_own():
    small = dataclasses.replace(ch06.CONFIG.smoke, eval_episodes=2)
    plain = ch06.sweep_runs("smoke", [0], {"agents": "sac"}, ch06.CONFIG.smoke)
    assert [r.params for r in plain] == [{"agent": "sac", "seed": 0, "budget": "smoke"}]  # as the CLI's runs
    [run] = ch06.sweep_runs("smoke", [0], {"agents": "sac"}, small)
    assert ch06.Ch06Config.from_params(run.params["config"]) == small
