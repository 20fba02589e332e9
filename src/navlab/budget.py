"""The one switch that sets training sizes: ``NAVLAB_BUDGET=smoke|quick|full``.

* ``smoke``: CI. Every notebook runs in under a minute; numbers are not meaningful.
* ``quick``: the classroom default. Minutes on a laptop, still showing the study's trend.
* ``full``: the paper's scale.

Every experiment config declares its sizes for all three budgets with :class:`PerBudget`, so
a missing size is an error when the config is defined, not when a student runs ``full``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Generic, Mapping, TypeVar

BUDGETS: tuple[str, ...] = ("smoke", "quick", "full")
DEFAULT_BUDGET = "quick"
ENV_VAR = "NAVLAB_BUDGET"

T = TypeVar("T")


class BudgetError(ValueError):
    """An unknown budget name."""


def resolve_budget(name: str | None = None) -> str:
    """Return a valid budget name.

    ``name`` wins when given; otherwise ``$NAVLAB_BUDGET``; otherwise ``"quick"``.
    Surrounding whitespace and case are ignored. An unknown value raises
    :class:`BudgetError` listing the valid ones.
    """
    source = "argument"
    if name is None:
        name = os.environ.get(ENV_VAR)
        source = f"${ENV_VAR}"
    if name is None or str(name).strip() == "":
        return DEFAULT_BUDGET
    value = str(name).strip().lower()
    if value not in BUDGETS:
        raise BudgetError(
            f"unknown budget {name!r} (from {source}); valid budgets are: {', '.join(BUDGETS)}"
        )
    return value


def agent_set(budget: str | None = None) -> str:
    """The set of pretrained agents a budget trains and reads: ``"quick"`` for smoke and quick
    (smoke runs the quick agents on fewer episodes), ``"full"`` for full.

    Chapters that ship agents at both scales name the full ones apart (``..._full_...``): the
    pretrained store lets a larger budget replace a smaller one of the same name, which would
    delete the quick set that the classroom default and its documented tables rely on."""
    return "full" if resolve_budget(budget) == "full" else "quick"


def agent_set_tag(budget: str | None = None) -> str:
    """The part an agent's file name carries for its set (:func:`agent_set`): ``""`` for the quick
    set (the names agents had before there were two sets), ``"full"`` for the full set."""
    return "" if agent_set(budget) == "quick" else "full"


@dataclass(frozen=True)
class PerBudget(Generic[T]):
    """One value per budget, e.g. ``PerBudget(smoke=50, quick=2_000, full=20_000)``."""

    smoke: T
    quick: T
    full: T

    def __call__(self, budget: str | None = None) -> T:
        """The value for ``budget`` (resolved with :func:`resolve_budget`)."""
        return getattr(self, resolve_budget(budget))

    @classmethod
    def from_mapping(cls, values: Mapping[str, T]) -> "PerBudget[T]":
        missing = [b for b in BUDGETS if b not in values]
        extra = [k for k in values if k not in BUDGETS]
        if missing or extra:
            raise BudgetError(
                f"a per-budget mapping needs exactly {', '.join(BUDGETS)}; "
                f"missing {missing or 'none'}, unknown {extra or 'none'}"
            )
        return cls(**{b: values[b] for b in BUDGETS})
