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


# ------------------------------------------------------------------ universal claims, power, by construction
Y, N, U = C.Decision("yes", "rule: a; 1"), C.Decision("no", "rule: a; 2"), C.undetermined("rule: a; 3")


def test_every_refutes_a_universal_claim_with_one_refuted_case():
    # OLD behaviour: combine({no, no, no, undetermined}) is "undetermined"; for a universal claim ("on every
    # map") one refuted case refutes it. This asserts the new rule; with only combine available it cannot hold.
    assert C.combine([N, N, N, U]).holds == "undetermined"  # unchanged: combine is the "on most cases" rule
    assert C.every([N, N, N, U]).holds == "no"
    assert C.every([Y, Y, N]).holds == "no"  # combine says "partly" here
    assert C.combine([Y, Y, N]).holds == "partly"
    assert C.every([Y, U]).holds == "undetermined"  # combine says "partly"
    assert C.every([Y, C.Decision("partly", "rule: a; 4")]).holds == "undetermined"
    assert C.every([Y, Y]).holds == "yes" and C.every([N]).holds == "no"
    d = C.every({"Map 1": Y, "Map 2": N}, what="maps")
    assert d.evidence.startswith("rule: universal claim") and "any no -> no" in d.evidence
    assert "all yes -> yes" in d.evidence and "otherwise undetermined" in d.evidence
    assert "Map 2: no (2)" in d.evidence
    with pytest.raises(ValueError):
        C.every([])


def test_combine_says_it_is_the_on_most_cases_rule():
    # OLD text: "rule: all cases yes -> yes, ..." did not say that combine is not a universal rule
    ev = C.combine([Y, N], what="maps").evidence
    assert ev.startswith("rule: claim on most maps (not a universal rule)")


def test_required_n_known_values_and_minimality():
    # Map 2 of the SaferSAC paper: 93.33 % vs 63.33 %
    n = C.required_n(0.9333, 0.6333)
    lo_a, hi_a = C.wilson_interval(round(0.9333 * n), n)
    lo_b, hi_b = C.wilson_interval(round(0.6333 * n), n)
    assert lo_a > hi_b  # separated at n ...
    for m in range(1, n):  # ... and at no smaller n
        la, _ = C.wilson_interval(round(0.9333 * m), m)
        _, hb = C.wilson_interval(round(0.6333 * m), m)
        assert not la > hb, m
    assert C.required_n(0.6333, 0.9333) == n  # symmetric
    assert C.required_n(1.0, 0.0) == C.required_n(0.0, 1.0) <= 5
    assert C.required_n(0.9333, 0.6333, confidence=0.99) > n
    assert C.required_n(0.55, 0.45) > 150  # a 10-point gap at 50 % needs a few hundred episodes per arm


def test_required_n_rejects_bad_input():
    with pytest.raises(ValueError, match="never separable"):
        C.required_n(0.5, 0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        C.required_n(93.3, 0.6)  # a percentage, not a fraction
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        C.required_n(-0.1, 0.6)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        C.required_n(float("nan"), 0.6)
    for bad in (0, 1, 1.5, -0.2):
        with pytest.raises(ValueError, match="confidence"):
            C.required_n(0.9, 0.6, confidence=bad)
    with pytest.raises(ValueError, match="not separable"):
        C.required_n(0.5, 0.5001, max_n=10_000)  # beyond the cap


def test_undetermined_rate_verdicts_say_underpowered_or_inside_the_noise():
    # OLD behaviour: rate_greater had no paper= and said only "the intervals overlap", whatever the n
    paper = (0.9333, 0.6333)  # needs 29 episodes per arm
    small = C.rate_greater(6, 10, 5, 10, names=("SaferSAC", "SAC"), paper=paper)
    assert small.holds == "undetermined" and small.why == C.UNDERPOWERED
    assert f"n = {C.required_n(*paper)} episodes per arm" in small.evidence
    assert small.evidence.endswith("[undetermined: underpowered]")
    big = C.rate_greater(60, 100, 55, 100, paper=paper)
    assert big.holds == "undetermined" and big.why == C.INSIDE_NOISE
    assert big.evidence.endswith("[undetermined: inside the noise]") and "would have shown" in big.evidence
    unequal = C.rate_greater(20, 100, 2, 10, paper=paper)  # the smaller arm decides the power
    assert unequal.why == C.UNDERPOWERED
    # without the paper's rates nothing is known about power: inside the noise, said so
    blind = C.rate_greater(6, 10, 5, 10)
    assert blind.why == C.INSIDE_NOISE and "power not assessed" in blind.evidence
    # the paper's own rates equal: no n can separate them
    assert C.rate_greater(6, 10, 5, 10, paper=(0.5, 0.5)).why == C.INSIDE_NOISE
    # decided verdicts carry no why
    assert C.rate_greater(190, 200, 100, 200, paper=paper).why == "" and C.rate_greater(190, 200, 100, 200).holds == "yes"
    with pytest.raises(ValueError, match="fraction"):
        C.rate_greater(6, 10, 5, 10, paper=(93.33, 63.33))
    assert C.rate_at_least(196, 200, 0.98).why == C.INSIDE_NOISE


def test_seed_rules_say_underpowered_with_one_seed_and_inside_the_noise_on_overlap():
    assert C.greater([1.0], [2.0]).why == C.UNDERPOWERED
    assert C.greater([1, 3], [3, 4], higher_is_better=False).why == C.INSIDE_NOISE
    assert C.similar([500], [500], 0.05, relative=True).why == C.UNDERPOWERED
    assert C.below([1.4, 1.7], 1.5).why == C.INSIDE_NOISE
    assert C.greater([10, 11, 12], [5, 6, 7]).why == ""


def test_joined_decisions_carry_a_shared_why_only():
    up, noise = C.greater([1.0], [2.0]), C.greater([1, 3], [3, 4])
    assert C.every([Y, up, up]).why == C.UNDERPOWERED
    assert C.every([up, noise]).why == ""  # mixed reasons
    assert C.combine([N, noise]).why == C.INSIDE_NOISE
    assert C.agree({"a": Y, "b": up}, rule="both").why == C.UNDERPOWERED
    assert C.agree({"a": Y, "b": N}, rule="both").why == ""  # the rules contradict each other
    d = C.every({"Map 1": Y, "Map 2": up})
    assert d.evidence.endswith("[undetermined: underpowered]") and C.why_of(d.holds, d.evidence) == C.UNDERPOWERED


def test_decision_why_is_validated_and_read_back_from_the_evidence():
    with pytest.raises(ValueError, match="why"):
        C.Decision("undetermined", "rule: r; n", "maybe")
    with pytest.raises(ValueError, match="belongs to"):
        C.Decision("yes", "rule: r; n", C.UNDERPOWERED)
    d = C.Decision("undetermined", "rule: r; n", C.UNDERPOWERED)
    assert d.evidence == "rule: r; n [undetermined: underpowered]"
    again = C.Decision(d.holds, d.evidence)  # e.g. a row read back from claims.csv
    assert again.why == C.UNDERPOWERED and again.evidence == d.evidence
    assert C.Decision("undetermined", d.evidence, C.UNDERPOWERED).evidence == d.evidence  # not tagged twice
    assert C.why_of("yes", d.evidence) == ""  # a tag that does not fit the verdict is ignored
    assert C.why_of("undetermined", "rule: r; x (y [undetermined: underpowered]) | z") == ""  # only the final tag
    assert C.Decision("yes", "rule: r; n").why == ""


def test_by_construction_is_a_yes_that_is_not_a_finding():
    # OLD behaviour: no way to mark a fact true by construction; it counted as a reproduced "yes"
    d = C.by_construction("5 pings of at most 30 ms each", measured="0.15 s")
    assert d.holds == "yes" and d.why == C.BY_CONSTRUCTION and d.evidence.endswith("[by construction]")
    assert d.evidence.startswith("rule: holds by construction") and "not a reproduced claim" in d.evidence
    assert "measured, for information: 0.15 s" in d.evidence
    bad = C.by_construction("5 pings of at most 30 ms each", check=False)
    assert bad.holds == "no" and bad.why == ""
    assert C.every([d, d]).why == C.BY_CONSTRUCTION and C.every([d, Y]).why == ""
    t = C.claims_table([C.claim("reading < 0.2 s", "Table 1", "0.15 s", d)])
    assert tuple(t.columns) == C.CLAIM_COLUMNS  # the schema is unchanged: the why travels in the evidence
    assert C.why_of(t["holds"][0], t["evidence"][0]) == C.BY_CONSTRUCTION
