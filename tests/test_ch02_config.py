"""Chapter 02's config: one frozen Ch02Config per budget, resolved once, and nothing of it that records store
changes (the shipped agents' records were written before the config became one object per budget)."""

import dataclasses

import pytest

from navlab.budget import BUDGETS
from navlab.experiments import ch02

#: the values the shipped agents were trained with (the records' env parameters and extra): any change is a
#: change of the study, not a refactor
RECORDED = {
    "smoke": dict(timesteps=300, keep_at=300, learning_rate=1e-4, image=(36, 64)),
    "quick": dict(timesteps=30_000, keep_at=30_000, learning_rate=1e-4, image=(36, 64)),
    "full": dict(timesteps=200_000, keep_at=140_000, learning_rate=6e-6, image=(180, 320)),
}


@pytest.mark.parametrize("budget", BUDGETS)
def test_each_budget_has_one_frozen_config_named_by_its_budget(budget):
    cfg = ch02.CONFIG(budget)
    assert isinstance(cfg, ch02.Ch02Config) and cfg.budget == budget
    assert {k: getattr(cfg, k) for k in RECORDED[budget]} == RECORDED[budget]
    assert (cfg.batch_size, cfg.gamma) == (32, 0.95)  # Table 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.timesteps = 1  # type: ignore[misc]
    h, w = cfg.image
    assert ch02.env_params_for(cfg).to_dict() == ch02.env_params_for(budget).to_dict()
    assert (ch02.env_params_for(cfg).height, ch02.env_params_for(cfg).width) == (h, w)


def test_the_budget_field_is_a_label_not_a_setting():
    a = dataclasses.replace(ch02.CONFIG.smoke, budget="quick")
    assert a == ch02.CONFIG.smoke  # compare=False: two configs of the same sizes are equal
    assert dataclasses.replace(ch02.CONFIG.smoke, timesteps=10) != ch02.CONFIG.smoke


def test_entry_points_resolve_once_and_refuse_a_mismatch():
    small = dataclasses.replace(ch02.CONFIG.smoke, n_starts=2)
    assert ch02.resolve_config(None, small) is small and ch02.resolve_config("smoke", small) is small
    assert ch02.resolve_config("full") is ch02.CONFIG.full
    with pytest.raises(ValueError, match="budget 'quick'"):
        ch02.resolve_config("quick", small)



def test_the_shipped_agents_class_path_still_resolves():
    """Agent files name their feature extractor navlab.experiments.ch02.SmallDepthCNN (where it was defined)."""
    from navlab.experiments import ch02_dqn

    assert ch02.SmallDepthCNN is ch02_dqn.SmallDepthCNN
