"""Chapter 04's config: one frozen Ch04Config per budget, resolved once, matching the shipped agents' records."""

from __future__ import annotations

import dataclasses

import pytest

from navlab.budget import BUDGETS
from navlab.experiments import ch04
from navlab.experiments.ch04_config import CONFIG, Ch04Config, as_config, resolve_config
from navlab.pretrained import list_pretrained


def test_one_whole_config_per_budget():
    for b in BUDGETS:
        cfg = CONFIG(b)
        assert isinstance(cfg, Ch04Config) and cfg.budget == b and cfg is getattr(CONFIG, b)
        assert cfg.allocation is None and cfg.ppo == ch04.PPO_SETTINGS["sb3_defaults"]
    # the paper's sizes at full (§2.2.4, §3.1)
    full = CONFIG.full
    assert (full.train_steps, full.curriculum_episodes, full.d2_episodes, full.eval_episodes) == (240_000, 150, 400, 200)
    with pytest.raises(dataclasses.FrozenInstanceError):
        full.train_steps = 1


def test_budget_names_the_config_but_is_never_compared():
    a = dataclasses.replace(CONFIG.smoke, budget="quick")
    assert a == CONFIG.smoke and a.budget != CONFIG.smoke.budget


def test_resolve_config_and_as_config():
    small = dataclasses.replace(CONFIG.smoke, train_steps=256)
    assert resolve_config("smoke") is CONFIG.smoke and resolve_config(None, small) is small
    assert resolve_config("smoke", small) is small
    with pytest.raises(ValueError, match="given together"):
        resolve_config("quick", small)
    assert as_config(small) is small and as_config("full") is CONFIG.full
    with pytest.raises(ValueError, match="unknown budget"):
        as_config("huge")


@pytest.mark.parametrize("record", [r for r in list_pretrained("ch04", source="shipped") if "_C_" in r.name],
                         ids=lambda r: r.name)
def test_shipped_records_were_trained_with_these_values(record):
    """The values of CONFIG are the ones the shipped agents' records name (changing one would make the shipped
    set a set of another config)."""
    cfg = CONFIG(record.budget)
    extra = record.extra
    assert extra["curriculum_episodes"] == cfg.curriculum_episodes
    ppo = ch04.PPO_SETTINGS[extra["ppo"]["name"]]
    # PPO collects whole rollouts: learn(train_steps) stops at the first multiple of n_steps at or above it
    assert cfg.train_steps <= extra["train_steps"] < cfg.train_steps + ppo.n_steps or "_D2_" in record.name
    if "_D2_" in record.name:
        assert extra["d2_episodes"] == cfg.d2_episodes
    # the training curve: a validation score every eval_every timesteps up to train_steps (then one at the end)
    steps = [h[0] for h in extra["eval_history"]]
    n = cfg.train_steps // cfg.eval_every
    assert steps[:n] == [cfg.eval_every * (k + 1) for k in range(n)], steps
