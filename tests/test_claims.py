"""The claims schema and its noise rules: each rule is shown rejecting a plausible wrong 'yes'."""

import math

import pandas as pd
import pytest

from navlab import claims as C


def test_greater_needs_separation_beyond_the_spread():
    assert C.greater([10, 11, 12], [5, 6, 7]).holds == "yes"
    # 0.99 s vs 1.02 s with a 0.05 s spread: the ch01 case the old verdicts called "yes"
    assert C.greater([0.99, 0.94, 1.04], [1.02, 0.97, 1.07], higher_is_better=False).holds == "undetermined"
    assert C.greater([5, 6, 7], [10, 11, 12]).holds == "no"
    assert C.greater([1.0], [2.0], higher_is_better=False).holds == "undetermined"  # one seed decides nothing
    d = C.greater([1, 2], [3, 4], names=("Q", "S"), higher_is_better=False)
    assert d.holds == "yes" and d.evidence.startswith("rule:") and "Q 1.5" in d.evidence
    assert C.greater([1, 3], [3, 4], higher_is_better=False).holds == "undetermined"


def test_rate_greater_uses_wilson_intervals():
    # ch04's D2 case: 9 % vs 5 % over 200 episodes is inside the intervals
    assert C.rate_greater(18, 200, 10, 200, names=("D2", "D1")).holds == "undetermined"
    assert C.rate_greater(190, 200, 100, 200).holds == "yes"
    assert C.rate_greater(100, 200, 190, 200).holds == "no"
    assert C.rate_greater(0, 0, 10, 200).holds == "undetermined"


def test_wilson_interval_known_values():
    lo, hi = C.wilson_interval(188, 200)
    assert lo == pytest.approx(0.8981, abs=1e-3) and hi == pytest.approx(0.9653, abs=1e-3)
    assert C.wilson_interval(0, 10)[0] == 0.0 and C.wilson_interval(10, 10)[1] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        C.wilson_interval(11, 10)


def test_below_above_and_rate_at_least():
    assert C.below([1.0, 1.1, 0.9], 1.5).holds == "yes"
    assert C.below([1.4, 1.7], 1.5).holds == "undetermined"
    assert C.below([2.0, 2.1], 1.5).holds == "no"
    assert C.above([2.0, 2.1], 1.5).holds == "yes"
    assert C.rate_at_least(200, 200, 0.98).holds == "yes"  # [98.1, 100]
    assert C.rate_at_least(196, 200, 0.98).holds == "undetermined"
    assert C.rate_at_least(150, 200, 0.98).holds == "no"
    assert C.rate_at_least(195, 200, 0.9).holds == "yes"


def test_similar_widens_by_the_spread():
    assert C.similar([500, 505, 495], [510, 505, 515], 0.05, relative=True).holds == "yes"
    assert C.similar([500, 505, 495], [700, 705, 695], 0.05, relative=True).holds == "no"
    assert C.similar([500, 560, 440], [510, 505, 515], 0.05, relative=True).holds == "undetermined"
    assert C.similar([500], [500], 0.05, relative=True).holds == "undetermined"


def test_combine():
    y, n, u = C.Decision("yes", "rule: a; 1"), C.Decision("no", "rule: a; 2"), C.undetermined("rule: a; 3")
    assert C.combine([y, y]).holds == "yes"
    assert C.combine([n, n]).holds == "no"
    assert C.combine([y, n]).holds == "partly"
    assert C.combine([y, u]).holds == "partly"
    assert C.combine([n, u]).holds == "undetermined"
    p = C.Decision("partly", "rule: a; 4")
    assert C.combine([p, p]).holds == "partly" and C.combine([p, n]).holds == "partly"
    assert "start A: yes" in C.combine({"start A": y, "start B": n}).evidence


def test_claims_table_schema_is_enforced():
    row = C.claim("X beats Y", "paper 1", "ours 2", C.Decision("yes", "rule: r; n"))
    t = C.claims_table([row])
    assert tuple(t.columns) == C.CLAIM_COLUMNS
    with pytest.raises(ValueError, match="holds"):
        C.Decision("holds", "rule: r")
    bad = t.assign(holds="maybe")
    with pytest.raises(ValueError, match="maybe"):
        C.validate_claims(bad)
    with pytest.raises(ValueError, match="columns"):
        C.validate_claims(t.rename(columns={"holds": "verdict"}))
    with pytest.raises(ValueError, match="evidence"):
        C.validate_claims(t.assign(evidence=""))


def test_fmt_helpers():
    assert C.fmt_spread([1.0, 2.0, 3.0]) == "2.00 ± 1.00 (n=3)"
    assert C.fmt_spread([1.0, math.nan]) == "1.00 (n=1)"
    assert C.fmt_rate(0, 0) == "no episodes"
    assert C.fmt_rate(188, 200).startswith("94.0 % [89.8, 96.5]")


def test_every_experiment_returns_valid_claims_columns():
    """The contract: every registered experiment's run() result carries a claims table (checked on ch01)."""
    from navlab.experiments import ch01

    r = ch01.run("smoke", [0, 1], progress=False, maps=["cliff_world"], figures=False)
    assert isinstance(r.claims, pd.DataFrame) and tuple(r.claims.columns) == C.CLAIM_COLUMNS


def test_agree_needs_every_rule_to_say_the_same():
    from navlab.claims import Decision, agree

    yes, no, und = Decision("yes", "rule: a; 1 vs 2"), Decision("no", "rule: b; 3 vs 4"), Decision("undetermined", "rule: c; 5")
    assert agree({"pooled": yes, "over seeds": yes}, rule="both").holds == "yes"
    assert agree({"pooled": no, "over seeds": no}, rule="both").holds == "no"
    # one rule convinced, the other not (or contradicting): never a yes
    assert agree({"pooled": yes, "over seeds": und}, rule="both").holds == "undetermined"
    assert agree({"pooled": yes, "over seeds": no}, rule="both").holds == "undetermined"
    assert agree({"pooled": und, "over seeds": und}, rule="both").holds == "undetermined"
    d = agree({"pooled": yes, "per seed": und}, rule="both must agree")
    assert d.evidence.startswith("rule: both must agree; ")
    assert "pooled: yes (1 vs 2)" in d.evidence and "per seed: undetermined (5)" in d.evidence
    with pytest.raises(ValueError):
        agree({}, rule="both")
