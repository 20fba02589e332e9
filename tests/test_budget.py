import pytest

from navlab.budget import BUDGETS, BudgetError, PerBudget, resolve_budget


def test_default_is_quick(monkeypatch):
    monkeypatch.delenv("NAVLAB_BUDGET", raising=False)
    assert resolve_budget() == "quick"


@pytest.mark.parametrize("value", ["smoke", "QUICK", " full "])
def test_env_var_is_read(monkeypatch, value):
    monkeypatch.setenv("NAVLAB_BUDGET", value)
    assert resolve_budget() == value.strip().lower()


def test_argument_wins_over_env(monkeypatch):
    monkeypatch.setenv("NAVLAB_BUDGET", "full")
    assert resolve_budget("smoke") == "smoke"


def test_unknown_budget_lists_valid_ones(monkeypatch):
    monkeypatch.setenv("NAVLAB_BUDGET", "huge")
    with pytest.raises(BudgetError) as err:
        resolve_budget()
    for b in BUDGETS:
        assert b in str(err.value)
    assert "huge" in str(err.value) and "NAVLAB_BUDGET" in str(err.value)


def test_per_budget_picks_and_validates():
    sizes = PerBudget(smoke=1, quick=10, full=100)
    assert [sizes(b) for b in BUDGETS] == [1, 10, 100]
    with pytest.raises(BudgetError):
        sizes("medium")
    with pytest.raises(BudgetError, match="missing"):
        PerBudget.from_mapping({"smoke": 1, "quick": 2})
    assert PerBudget.from_mapping({"smoke": 1, "quick": 2, "full": 3}).full == 3
