"""One claims schema for every chapter, and the noise rules that decide each claim.

Every experiment's ``run()`` returns a ``claims`` table with exactly the columns
``claim, paper, ours, holds, evidence``:

``claim``     what the paper says, in one sentence;
``paper``     the paper's own value or statement (labelled as the paper's);
``ours``      our value, with its spread over seeds or its interval;
``holds``     one of :data:`HOLDS`;
``evidence``  the rule that decided it, then the numbers it was applied to.

The rules account for noise, so that a difference inside the spread over seeds, or inside a
binomial confidence interval, is never a ``yes``:

* :func:`greater` compares per-seed values of two methods: ``yes`` only when each has at least two
  seeds and the ranges ``mean ± std`` do not overlap in the claimed direction; ``no`` when they do
  not overlap in the other direction; otherwise ``undetermined``. One seed decides nothing.
* :func:`rate_greater` compares two success rates: ``yes`` when the Wilson 95 % intervals do not
  overlap in the claimed direction, ``no`` in the other, otherwise ``undetermined``.
* :func:`below` / :func:`above` test per-seed (or per-trial) values against a threshold: ``yes`` when
  ``mean ± std`` lies entirely on the claimed side, ``no`` when entirely on the other.
* :func:`similar` tests that two methods agree within a tolerance, the difference widened by the
  spreads (the thesis's "similar distances").
* :func:`rate_at_least` tests one success rate against a level with its Wilson interval.
* :func:`combine` joins the decisions of a claim made over several cases (maps, starts):
  all ``yes`` → ``yes``; all ``no`` → ``no``; some ``yes`` or ``partly`` → ``partly``; else ``undetermined``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

HOLDS = ("yes", "partly", "no", "undetermined")
CLAIM_COLUMNS = ("claim", "paper", "ours", "holds", "evidence")


@dataclass(frozen=True)
class Decision:
    """The verdict on one claim and the evidence for it (the rule first, then the numbers)."""

    holds: str
    evidence: str

    def __post_init__(self) -> None:
        if self.holds not in HOLDS:
            raise ValueError(f"holds must be one of {', '.join(HOLDS)}, got {self.holds!r}")


def _values(values: Iterable[float] | float, what: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    arr = arr[~np.isnan(arr)]
    if arr.size == 0:
        raise ValueError(f"{what}: no (non-NaN) values to decide on")
    return arr


def mean_std(values: Iterable[float]) -> tuple[float, float, int]:
    """Mean, sample standard deviation (ddof=1; 0 for one value) and count, NaNs dropped."""
    arr = _values(values, "mean_std")
    std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return float(arr.mean()), std, int(arr.size)


def fmt_spread(values: Iterable[float], fmt: str = "{:.2f}") -> str:
    """``"12.30 ± 0.40 (n=3)"``: mean ± std over seeds; ``"12.30 (n=1)"`` for one value."""
    m, s, n = mean_std(values)
    if n == 1:
        return f"{fmt.format(m)} (n=1)"
    return f"{fmt.format(m)} ± {fmt.format(s)} (n={n})"


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion, as fractions in [0, 1]."""
    if n <= 0:
        raise ValueError(f"wilson_interval: n must be positive, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: successes must lie in [0, {n}], got {successes}")
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def fmt_rate(successes: int, n: int) -> str:
    """``"94.0 % [90.0, 96.5] (188/200)"``: the rate and its Wilson 95 % interval, in percent."""
    if n == 0:
        return "no episodes"
    lo, hi = wilson_interval(successes, n)
    return f"{100 * successes / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] ({successes}/{n})"


def undetermined(reason: str) -> Decision:
    """A claim that cannot be decided here (budget too small, not measurable in our simulator)."""
    return Decision("undetermined", reason)


def greater(a: Iterable[float], b: Iterable[float], *, names: Sequence[str] = ("A", "B"),
            higher_is_better: bool = True, fmt: str = "{:.3g}") -> Decision:
    """Is ``a`` better than ``b`` beyond the spread over seeds?

    Args:
        a, b: one value per seed for each method (NaNs dropped).
        names: labels for the evidence text.
        higher_is_better: ``False`` to claim that ``a`` is lower than ``b`` (e.g. a time).
    """
    a_, b_ = _values(a, f"greater: {names[0]}"), _values(b, f"greater: {names[1]}")
    ma, sa, na = mean_std(a_)
    mb, sb, nb = mean_std(b_)
    word = "higher" if higher_is_better else "lower"
    rule = (f"rule: {names[0]} {word} than {names[1]} beyond the spread over seeds "
            "(mean ± std ranges must not overlap, at least 2 seeds each)")
    nums = f"{names[0]} {fmt.format(ma)} ± {fmt.format(sa)} (n={na}), {names[1]} {fmt.format(mb)} ± {fmt.format(sb)} (n={nb})"
    if na < 2 or nb < 2:
        return Decision("undetermined", f"{rule}; {nums}: fewer than 2 seeds, one seed decides nothing")
    sign = 1.0 if higher_is_better else -1.0
    if sign * (ma - mb) > 0 and (ma - sign * sa - (mb + sign * sb)) * sign > 0:
        return Decision("yes", f"{rule}; {nums}")
    if sign * (mb - ma) > 0 and (mb - sign * sb - (ma + sign * sa)) * sign > 0:
        return Decision("no", f"{rule}; {nums}: {names[1]} is {word}")
    return Decision("undetermined", f"{rule}; {nums}: the difference is inside the spread")


def similar(a: Iterable[float], b: Iterable[float], tolerance: float, *, relative: bool = False,
            names: Sequence[str] = ("A", "B"), fmt: str = "{:.3g}") -> Decision:
    """Are ``a`` and ``b`` alike within ``tolerance`` (absolute, or a fraction of ``b``'s mean)?

    The difference of means, widened by both spreads (std_a + std_b), must lie inside ±tolerance
    for a ``yes``; ``no`` when even the narrowed difference lies outside; otherwise ``undetermined``.
    Needs at least two values each (one seed decides nothing).
    """
    ma, sa, na = mean_std(_values(a, f"similar: {names[0]}"))
    mb, sb, nb = mean_std(_values(b, f"similar: {names[1]}"))
    tol = tolerance * abs(mb) if relative else tolerance
    tol_text = f"{100 * tolerance:.0f} % of {names[1]}'s mean" if relative else fmt.format(tolerance)
    rule = (f"rule: |{names[0]} − {names[1]}| within {tol_text}, the difference widened by both spreads "
            "(at least 2 seeds each)")
    diff, spread = ma - mb, sa + sb
    nums = (f"{names[0]} {fmt.format(ma)} ± {fmt.format(sa)} (n={na}), {names[1]} {fmt.format(mb)} ± "
            f"{fmt.format(sb)} (n={nb}), difference {fmt.format(diff)}")
    if na < 2 or nb < 2:
        return Decision("undetermined", f"{rule}; {nums}: fewer than 2 seeds, one seed decides nothing")
    if abs(diff) + spread <= tol:
        return Decision("yes", f"{rule}; {nums}")
    if abs(diff) - spread > tol:
        return Decision("no", f"{rule}; {nums}")
    return Decision("undetermined", f"{rule}; {nums}: the spread straddles the tolerance")


def rate_greater(k_a: int, n_a: int, k_b: int, n_b: int, *, names: Sequence[str] = ("A", "B")) -> Decision:
    """Is success rate ``k_a/n_a`` higher than ``k_b/n_b`` beyond their Wilson 95 % intervals?"""
    if n_a == 0 or n_b == 0:
        return undetermined(f"rule: success rates with Wilson 95 % intervals; no episodes of "
                            f"{names[0] if n_a == 0 else names[1]} to compare")
    lo_a, hi_a = wilson_interval(k_a, n_a)
    lo_b, hi_b = wilson_interval(k_b, n_b)
    rule = f"rule: {names[0]}'s success rate above {names[1]}'s with non-overlapping Wilson 95 % intervals"
    nums = f"{names[0]} {fmt_rate(k_a, n_a)}, {names[1]} {fmt_rate(k_b, n_b)}"
    if lo_a > hi_b:
        return Decision("yes", f"{rule}; {nums}")
    if lo_b > hi_a:
        return Decision("no", f"{rule}; {nums}: {names[1]} is higher")
    return Decision("undetermined", f"{rule}; {nums}: the intervals overlap")


def _side(values: Iterable[float] | float, threshold: float, below_: bool, name: str, fmt: str) -> Decision:
    arr = _values(values, name)
    m, s, n = mean_std(arr)
    word = "below" if below_ else "above"
    rule = f"rule: {name} {word} {fmt.format(threshold)} for the whole range mean ± std"
    nums = f"{name} {fmt.format(m)} ± {fmt.format(s)} (n={n})"
    lo, hi = m - s, m + s
    if (hi < threshold) if below_ else (lo > threshold):
        return Decision("yes", f"{rule}; {nums}")
    if (lo > threshold) if below_ else (hi < threshold):
        return Decision("no", f"{rule}; {nums}")
    return Decision("undetermined", f"{rule}; {nums}: the range straddles the threshold")


def below(values: Iterable[float] | float, threshold: float, *, name: str = "value", fmt: str = "{:.3g}") -> Decision:
    """Are the values below ``threshold`` beyond their spread? (one value: compared as it is)"""
    return _side(values, threshold, True, name, fmt)


def above(values: Iterable[float] | float, threshold: float, *, name: str = "value", fmt: str = "{:.3g}") -> Decision:
    """Are the values above ``threshold`` beyond their spread? (one value: compared as it is)"""
    return _side(values, threshold, False, name, fmt)


def rate_at_least(successes: int, n: int, level: float, *, name: str = "success rate") -> Decision:
    """Is the rate at least ``level`` (a fraction)? ``yes`` if the Wilson interval lies above it."""
    if n == 0:
        return undetermined(f"rule: {name} with its Wilson 95 % interval; no episodes")
    lo, hi = wilson_interval(successes, n)
    rule = f"rule: {name} at least {100 * level:.1f} % with its Wilson 95 % interval"
    nums = f"{name} {fmt_rate(successes, n)}"
    if lo >= level:
        return Decision("yes", f"{rule}; {nums}")
    if hi < level:
        return Decision("no", f"{rule}; {nums}")
    return Decision("undetermined", f"{rule}; {nums}: the interval contains the level")


def agree(decisions: Mapping[str, Decision], *, rule: str) -> Decision:
    """One claim judged by several noise rules at once (e.g. pooled Wilson intervals *and* the spread over
    seeds): ``yes`` (``no``) only when every rule says ``yes`` (``no``), otherwise ``undetermined``.

    ``rule`` describes the combination (it must not contain "; "); each labelled decision's numbers
    follow it in the evidence.
    """
    items = list(decisions.items())
    if not items:
        raise ValueError("agree: no decisions")
    verdicts = {d.holds for _, d in items}
    holds = verdicts.pop() if len(verdicts) == 1 and items[0][1].holds in ("yes", "no") else "undetermined"
    body = " | ".join(f"{label}: {d.holds} ({d.evidence.split('; ', 1)[-1]})" for label, d in items)
    return Decision(holds, f"rule: {rule}; {body}")


def combine(decisions: Sequence[Decision] | Mapping[str, Decision], *, what: str = "cases") -> Decision:
    """Join the decisions of one claim over several cases (maps, starts, scenarios).

    All ``yes`` → ``yes``; all ``no`` → ``no``; at least one ``yes`` or ``partly`` → ``partly``; else
    ``undetermined``.
    A mapping labels each case in the evidence.
    """
    items = list(decisions.items()) if isinstance(decisions, Mapping) else [(str(i), d) for i, d in enumerate(decisions)]
    if not items:
        raise ValueError("combine: no decisions")
    verdicts = [d.holds for _, d in items]
    n_yes = verdicts.count("yes")
    if n_yes == len(verdicts):
        holds = "yes"
    elif verdicts.count("no") == len(verdicts):
        holds = "no"
    elif n_yes or "partly" in verdicts:
        holds = "partly"
    else:
        holds = "undetermined"
    head = (f"rule: all {what} yes -> yes, all no -> no, some yes or partly -> partly; "
            f"{n_yes}/{len(items)} {what} yes")
    body = " | ".join(f"{label}: {d.holds} ({d.evidence.split('; ', 1)[-1]})" for label, d in items)
    return Decision(holds, f"{head}; {body}")


def claim(claim: str, paper: str, ours: str, decision: Decision) -> dict[str, str]:
    """One row of a claims table."""
    return {"claim": claim, "paper": paper, "ours": ours, "holds": decision.holds, "evidence": decision.evidence}


def validate_claims(table: pd.DataFrame) -> pd.DataFrame:
    """Raise a ValueError unless ``table`` has exactly the claims columns and valid ``holds`` values."""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"a claims table must be a pandas DataFrame, got {type(table).__name__}")
    if tuple(table.columns) != CLAIM_COLUMNS:
        raise ValueError(f"a claims table has the columns {', '.join(CLAIM_COLUMNS)}; got {', '.join(map(str, table.columns))}")
    bad = sorted(set(table["holds"]) - set(HOLDS))
    if bad:
        raise ValueError(f"claims 'holds' must be one of {', '.join(HOLDS)}; got {', '.join(map(repr, bad))}")
    empty = table.index[table["evidence"].astype(str).str.strip() == ""].tolist()
    if empty:
        raise ValueError(f"claims rows {empty} have no evidence (each claim states the rule that decided it)")
    return table


def claims_table(rows: Iterable[Mapping[str, str]]) -> pd.DataFrame:
    """The claims table from rows made by :func:`claim` (validated)."""
    table = pd.DataFrame(list(rows), columns=list(CLAIM_COLUMNS))
    return validate_claims(table)
