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
* :func:`every` joins the decisions of a **universal** claim ("on every map", "every CNN", "A is the
  smoothest", a conjunction of parts): any ``no`` → ``no`` (one refuted case refutes it); all ``yes`` →
  ``yes``; otherwise ``undetermined``.
* :func:`combine` joins the decisions of a claim made **on most cases** (not a universal rule):
  all ``yes`` → ``yes``; all ``no`` → ``no``; some ``yes`` or ``partly`` → ``partly``; else ``undetermined``.
  Use it only where the paper does not claim every case; a universal claim goes through :func:`every`.
* :func:`by_construction` marks a fact that holds by construction of the setup (a reward bound, a
  simulated timing): ``yes``, but not a reproduced finding.

**Why a verdict is undetermined, or why it is yes.** A :class:`Decision` carries ``why`` (one of
:data:`WHY`), which the report counts:

``"inside the noise"``  the noise rule could not separate the values (intervals or spreads overlap) although,
                       as far as we know, the sample could have: for a rate comparison with the paper's own
                       rates (``paper=``), our n reaches :func:`required_n`; without the paper's rates power is
                       not assessed and an overlap is reported as inside the noise (the evidence says
                       "power not assessed");
``"underpowered"``     the sample is too small for the rule to decide: a rate comparison whose n is below
                       :func:`required_n` at the paper's own rates (the evidence gives the n needed), or a
                       seed-spread rule with fewer than 2 seeds (it needs at least 2);
``"by construction"``  (``yes`` only) the claim holds by construction of the setup, not as a finding;
``""``                 anything else (not measured, rules that disagree, mixed reasons).

The claims table keeps its five columns: ``why`` travels as a fixed tag at the **end** of the evidence
(``[undetermined: inside the noise]``, ``[undetermined: underpowered]``, ``[by construction]``), so that
``claims.csv`` files keep their schema and :func:`why_of` reads it back (the report counts with it).
A :class:`Decision` built from an evidence that ends with a tag gets that ``why`` back.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

HOLDS = ("yes", "partly", "no", "undetermined")
CLAIM_COLUMNS = ("claim", "paper", "ours", "holds", "evidence")
INSIDE_NOISE, UNDERPOWERED, BY_CONSTRUCTION = "inside the noise", "underpowered", "by construction"
#: the values of :attr:`Decision.why` ("" = not stated), and the verdict each belongs to
WHY = ("", INSIDE_NOISE, UNDERPOWERED, BY_CONSTRUCTION)
_WHY_HOLDS = {INSIDE_NOISE: "undetermined", UNDERPOWERED: "undetermined", BY_CONSTRUCTION: "yes"}
_TAGS = {INSIDE_NOISE: "[undetermined: inside the noise]", UNDERPOWERED: "[undetermined: underpowered]",
         BY_CONSTRUCTION: "[by construction]"}
_TAG_RE = re.compile(r"\[(undetermined: inside the noise|undetermined: underpowered|by construction)\]\s*$")
#: the largest n per arm :func:`required_n` searches
REQUIRED_N_CAP = 10**6


def why_of(holds: str, evidence: str) -> str:
    """The ``why`` of a claims-table row: the tag at the end of its evidence, if it fits its verdict, else ""."""
    m = _TAG_RE.search(str(evidence))
    if not m:
        return ""
    why = m.group(1).replace("undetermined: ", "")
    return why if _WHY_HOLDS[why] == holds else ""


@dataclass(frozen=True)
class Decision:
    """The verdict on one claim and the evidence for it (the rule first, then the numbers).

    ``why`` (one of :data:`WHY`) says why an ``undetermined`` is undetermined (inside the noise or
    underpowered) or that a ``yes`` holds by construction; it is appended to the evidence as a tag (see the
    module docstring), and read back from an evidence that already ends with one.
    """

    holds: str
    evidence: str
    why: str = ""

    def __post_init__(self) -> None:
        if self.holds not in HOLDS:
            raise ValueError(f"holds must be one of {', '.join(HOLDS)}, got {self.holds!r}")
        if self.why not in WHY:
            raise ValueError(f"why must be one of {', '.join(map(repr, WHY))}, got {self.why!r}")
        if self.why and _WHY_HOLDS[self.why] != self.holds:
            raise ValueError(f"why={self.why!r} belongs to holds={_WHY_HOLDS[self.why]!r}, not {self.holds!r}")
        if self.why:
            if why_of(self.holds, self.evidence) != self.why:
                object.__setattr__(self, "evidence", f"{_TAG_RE.sub('', self.evidence).rstrip()} {_TAGS[self.why]}")
        else:
            object.__setattr__(self, "why", why_of(self.holds, self.evidence))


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


def _z(confidence: float) -> float:
    if not (isinstance(confidence, (int, float)) and 0 < confidence < 1):
        raise ValueError(f"confidence must lie strictly between 0 and 1, got {confidence!r}")
    from scipy.stats import norm

    return float(norm.ppf(0.5 + confidence / 2))


def _wilson(k, n, z: float):
    """The Wilson bounds for successes ``k`` of ``n`` (scalars or NumPy arrays; the one formula of the module)."""
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return np.maximum(0.0, centre - half), np.minimum(1.0, centre + half)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion, as fractions in [0, 1]."""
    if n <= 0:
        raise ValueError(f"wilson_interval: n must be positive, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: successes must lie in [0, {n}], got {successes}")
    lo, hi = _wilson(float(successes), float(n), _z(confidence))
    return float(lo), float(hi)


def _check_rate(p: float, what: str) -> float:
    try:
        v = float(p)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a rate (a fraction in [0, 1]), got {p!r}") from None
    if not 0.0 <= v <= 1.0:  # NaN fails too
        raise ValueError(f"{what} must be a rate (a fraction in [0, 1], not a percentage), got {p!r}")
    return v


def required_n(p_a: float, p_b: float, confidence: float = 0.95, *, max_n: int = REQUIRED_N_CAP) -> int:
    """The smallest number of episodes per arm at which two true rates become separable.

    For each ``n`` = 1, 2, ... the successes are ``k = round(p·n)`` (half to even, as Python's ``round``) for
    both rates, and ``n`` is returned at the first ``n`` where the two Wilson intervals
    (:func:`wilson_interval` at ``confidence``) do not overlap (strictly, as :func:`rate_greater` decides).
    Because ``k`` is rounded, a few ``n`` above the answer may still overlap; the answer is the first one.
    The search runs over ``n`` in blocks of growing size with one vectorised Wilson formula (the one
    :func:`wilson_interval` uses) and checks the answer with :func:`wilson_interval` itself.

    Raises:
        ValueError: a rate outside [0, 1] (or NaN; rates are fractions, not percentages); ``confidence``
            not strictly between 0 and 1; ``p_a == p_b`` (equal rates are never separable: no sentinel is
            returned); ``max_n`` < 1; or rates so close that no ``n`` ≤ ``max_n`` (default
            :data:`REQUIRED_N_CAP` = 10**6) separates them.
    """
    a, b = _check_rate(p_a, "required_n: p_a"), _check_rate(p_b, "required_n: p_b")
    z = _z(confidence)
    if a == b:
        raise ValueError(f"required_n: equal rates ({a:g} and {b:g}) are never separable, at any n")
    if int(max_n) < 1:
        raise ValueError(f"required_n: max_n must be at least 1, got {max_n!r}")
    start, block, cap = 1, 256, int(max_n)
    while start <= cap:
        n = np.arange(start, min(cap, start + block - 1) + 1, dtype=float)
        lo_a, hi_a = _wilson(np.rint(a * n), n, z)
        lo_b, hi_b = _wilson(np.rint(b * n), n, z)
        apart = np.flatnonzero((lo_a > hi_b) | (lo_b > hi_a))
        if apart.size:
            found = int(n[apart[0]])
            la, ha = wilson_interval(round(a * found), found, confidence)
            lb, hb = wilson_interval(round(b * found), found, confidence)
            assert la > hb or lb > ha, "required_n: vectorised and scalar Wilson intervals disagree"
            return found
        start += block
        block *= 2
    raise ValueError(f"required_n: rates {a:g} and {b:g} are not separable with n <= {cap} episodes per arm")


def fmt_rate(successes: int, n: int) -> str:
    """``"94.0 % [90.0, 96.5] (188/200)"``: the rate and its Wilson 95 % interval, in percent."""
    if n == 0:
        return "no episodes"
    lo, hi = wilson_interval(successes, n)
    return f"{100 * successes / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] ({successes}/{n})"


def undetermined(reason: str, why: str = "") -> Decision:
    """A claim that cannot be decided here (budget too small, not measurable in our simulator).

    ``why``: :data:`INSIDE_NOISE` or :data:`UNDERPOWERED` where one applies; "" (the default) otherwise."""
    return Decision("undetermined", reason, why)


def by_construction(reason: str, *, check: bool = True, measured: str = "") -> Decision:
    """A fact that holds by construction of the setup (a reward bound, a simulated timing), not a finding.

    ``yes`` with ``why = "by construction"``; the report counts it apart from the reproduced ``yes``.
    ``reason`` says why it must hold; ``measured`` (optional) adds what we measured, for information.
    ``check=False`` (our numbers contradict the construction: a bug) gives ``no`` instead.
    """
    rule = "rule: holds by construction of the setup, not a reproduced claim"
    body = reason + (f"; measured, for information: {measured}" if measured else "")
    if not check:
        return Decision("no", f"{rule}; {body}: our numbers contradict the construction (a bug to look for)")
    return Decision("yes", f"{rule}; {body}", BY_CONSTRUCTION)


def greater(a: Iterable[float], b: Iterable[float], *, names: Sequence[str] = ("A", "B"),
            higher_is_better: bool = True, fmt: str = "{:.3g}") -> Decision:
    """Is ``a`` better than ``b`` beyond the spread over seeds?

    Args:
        a, b: one value per seed for each method (NaNs dropped).
        names: labels for the evidence text.
        higher_is_better: ``False`` to claim that ``a`` is lower than ``b`` (e.g. a time).

    ``undetermined`` is *underpowered* with fewer than 2 values on a side, *inside the noise* when the
    ranges overlap.
    """
    a_, b_ = _values(a, f"greater: {names[0]}"), _values(b, f"greater: {names[1]}")
    ma, sa, na = mean_std(a_)
    mb, sb, nb = mean_std(b_)
    word = "higher" if higher_is_better else "lower"
    rule = (f"rule: {names[0]} {word} than {names[1]} beyond the spread over seeds "
            "(mean ± std ranges must not overlap, at least 2 seeds each)")
    nums = f"{names[0]} {fmt.format(ma)} ± {fmt.format(sa)} (n={na}), {names[1]} {fmt.format(mb)} ± {fmt.format(sb)} (n={nb})"
    if na < 2 or nb < 2:
        return Decision("undetermined", f"{rule}; {nums}: fewer than 2 seeds, one seed decides nothing "
                                        "(at least 2 seeds each needed)", UNDERPOWERED)
    sign = 1.0 if higher_is_better else -1.0
    if sign * (ma - mb) > 0 and (ma - sign * sa - (mb + sign * sb)) * sign > 0:
        return Decision("yes", f"{rule}; {nums}")
    if sign * (mb - ma) > 0 and (mb - sign * sb - (ma + sign * sa)) * sign > 0:
        return Decision("no", f"{rule}; {nums}: {names[1]} is {word}")
    return Decision("undetermined", f"{rule}; {nums}: the difference is inside the spread", INSIDE_NOISE)


def similar(a: Iterable[float], b: Iterable[float], tolerance: float, *, relative: bool = False,
            names: Sequence[str] = ("A", "B"), fmt: str = "{:.3g}") -> Decision:
    """Are ``a`` and ``b`` alike within ``tolerance`` (absolute, or a fraction of ``b``'s mean)?

    The difference of means, widened by both spreads (std_a + std_b), must lie inside ±tolerance
    for a ``yes``; ``no`` when even the narrowed difference lies outside; otherwise ``undetermined``
    (*inside the noise*). Needs at least two values each (one seed decides nothing: *underpowered*).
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
        return Decision("undetermined", f"{rule}; {nums}: fewer than 2 seeds, one seed decides nothing "
                                        "(at least 2 seeds each needed)", UNDERPOWERED)
    if abs(diff) + spread <= tol:
        return Decision("yes", f"{rule}; {nums}")
    if abs(diff) - spread > tol:
        return Decision("no", f"{rule}; {nums}")
    return Decision("undetermined", f"{rule}; {nums}: the spread straddles the tolerance", INSIDE_NOISE)


def _power(n_a: int, n_b: int, paper: tuple[float, float] | None, names: Sequence[str]) -> tuple[str, str]:
    """(why, sentence) for two overlapping rate intervals: underpowered or inside the noise, from the paper's rates."""
    if paper is None:
        return INSIDE_NOISE, "power not assessed (no paper rates given)"
    pa, pb = _check_rate(paper[0], "paper rate of " + names[0]), _check_rate(paper[1], "paper rate of " + names[1])
    at = f"at the paper's rates {100 * pa:.1f} % vs {100 * pb:.1f} %"
    if pa == pb:
        return INSIDE_NOISE, f"{at} no n separates the intervals (the paper's own rates are equal)"
    try:
        need = required_n(pa, pb)
    except ValueError:
        return INSIDE_NOISE, f"{at} no n <= {REQUIRED_N_CAP} separates the intervals"
    ours = min(n_a, n_b)
    if ours < need:
        return UNDERPOWERED, (f"underpowered: {at} the Wilson intervals separate only from n = {need} episodes per "
                              f"arm; we have {n_a} and {n_b}")
    return INSIDE_NOISE, (f"inside the noise: {at} n = {need} episodes per arm would separate the intervals and "
                          f"we have {n_a} and {n_b}, so the paper's gap would have shown")


def rate_greater(k_a: int, n_a: int, k_b: int, n_b: int, *, names: Sequence[str] = ("A", "B"),
                 paper: tuple[float, float] | None = None) -> Decision:
    """Is success rate ``k_a/n_a`` higher than ``k_b/n_b`` beyond their Wilson 95 % intervals?

    ``paper=(p_a, p_b)``: the paper's own rates (fractions) of the two arms. When the intervals overlap, the
    verdict is ``undetermined`` and says why: *underpowered* when the smaller of our two n is below
    :func:`required_n` ``(p_a, p_b)`` (the evidence gives the n needed), *inside the noise* when it is not
    (the paper's gap would have shown). Without ``paper`` an overlap is *inside the noise* with "power not
    assessed" (nothing is known about the n the claim needs).
    """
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
    why, sentence = _power(n_a, n_b, paper, names)
    return Decision("undetermined", f"{rule}; {nums}: the intervals overlap; {sentence}", why)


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
    return Decision("undetermined", f"{rule}; {nums}: the range straddles the threshold", INSIDE_NOISE)


def below(values: Iterable[float] | float, threshold: float, *, name: str = "value", fmt: str = "{:.3g}") -> Decision:
    """Are the values below ``threshold`` beyond their spread? (one value: compared as it is)"""
    return _side(values, threshold, True, name, fmt)


def above(values: Iterable[float] | float, threshold: float, *, name: str = "value", fmt: str = "{:.3g}") -> Decision:
    """Are the values above ``threshold`` beyond their spread? (one value: compared as it is)"""
    return _side(values, threshold, False, name, fmt)


def rate_at_least(successes: int, n: int, level: float, *, name: str = "success rate") -> Decision:
    """Is the rate at least ``level`` (a fraction)? ``yes`` if the Wilson interval lies above it.

    An interval containing the level is *inside the noise* ("power not assessed": no paper rate is used)."""
    if n == 0:
        return undetermined(f"rule: {name} with its Wilson 95 % interval; no episodes")
    lo, hi = wilson_interval(successes, n)
    rule = f"rule: {name} at least {100 * level:.1f} % with its Wilson 95 % interval"
    nums = f"{name} {fmt_rate(successes, n)}"
    if lo >= level:
        return Decision("yes", f"{rule}; {nums}")
    if hi < level:
        return Decision("no", f"{rule}; {nums}")
    return Decision("undetermined", f"{rule}; {nums}: the interval contains the level; power not assessed",
                    INSIDE_NOISE)


def _items(decisions: Sequence[Decision] | Mapping[str, Decision], who: str) -> list[tuple[str, Decision]]:
    items = list(decisions.items()) if isinstance(decisions, Mapping) else [(str(i), d) for i, d in enumerate(decisions)]
    if not items:
        raise ValueError(f"{who}: no decisions")
    return items


def _joined_why(holds: str, items: Sequence[tuple[str, Decision]]) -> str:
    """The ``why`` of a joined decision: shared by all its undetermined parts (or, for a yes, all its parts)."""
    if holds == "undetermined":
        whys = {d.why for _, d in items if d.holds == "undetermined"}
        return whys.pop() if len(whys) == 1 and "partly" not in {d.holds for _, d in items} else ""
    if holds == "yes":
        return BY_CONSTRUCTION if all(d.why == BY_CONSTRUCTION for _, d in items) else ""
    return ""


def _body(items: Sequence[tuple[str, Decision]]) -> str:
    return " | ".join(f"{label}: {d.holds} ({d.evidence.split('; ', 1)[-1]})" for label, d in items)


def agree(decisions: Mapping[str, Decision], *, rule: str) -> Decision:
    """One claim judged by several noise rules at once (e.g. pooled Wilson intervals *and* the spread over
    seeds): ``yes`` (``no``) only when every rule says ``yes`` (``no``), otherwise ``undetermined``.

    ``rule`` describes the combination (it must not contain "; "); each labelled decision's numbers
    follow it in the evidence. An undetermined result is *inside the noise* / *underpowered* when all the
    undetermined rules say so (rules that contradict each other: no ``why``).
    """
    items = _items(decisions, "agree")
    verdicts = {d.holds for _, d in items}
    holds = verdicts.pop() if len(verdicts) == 1 and items[0][1].holds in ("yes", "no") else "undetermined"
    return Decision(holds, f"rule: {rule}; {_body(items)}", _joined_why(holds, items))


def every(decisions: Sequence[Decision] | Mapping[str, Decision], *, what: str = "cases") -> Decision:
    """Join the decisions of a **universal** claim over several cases (every map, every CNN, each part).

    Any ``no`` → ``no`` (one refuted case refutes a universal claim); all ``yes`` → ``yes``; otherwise
    (some ``undetermined`` or ``partly``, no ``no``) → ``undetermined``, *inside the noise* or *underpowered*
    when all its undetermined cases say so. A mapping labels each case in the evidence.
    """
    items = _items(decisions, "every")
    verdicts = [d.holds for _, d in items]
    n_yes, n_no = verdicts.count("yes"), verdicts.count("no")
    holds = "no" if n_no else "yes" if n_yes == len(verdicts) else "undetermined"
    head = (f"rule: universal claim, it must hold in every one of the {what}: any no -> no, all yes -> yes, "
            f"otherwise undetermined; {n_yes}/{len(items)} {what} yes, {n_no} no")
    return Decision(holds, f"{head}; {_body(items)}", _joined_why(holds, items))


def combine(decisions: Sequence[Decision] | Mapping[str, Decision], *, what: str = "cases") -> Decision:
    """Join the decisions of a claim made **on most cases** (maps, starts, scenarios); not a universal rule.

    All ``yes`` → ``yes``; all ``no`` → ``no``; at least one ``yes`` or ``partly`` → ``partly``; else
    ``undetermined``. A claim the paper makes for *every* case goes through :func:`every` instead: here
    {no, no, no, undetermined} is ``undetermined``, while one refuted case refutes a universal claim.
    A mapping labels each case in the evidence.
    """
    items = _items(decisions, "combine")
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
    head = (f"rule: claim on most {what} (not a universal rule): all {what} yes -> yes, all no -> no, "
            f"some yes or partly -> partly; {n_yes}/{len(items)} {what} yes")
    return Decision(holds, f"{head}; {_body(items)}", _joined_why(holds, items))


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
