"""ch04: the paper's findings under the noise rule, and run() end to end at smoke."""

import numpy as np
import pandas as pd

from navlab.envs.usv import grid_names
from navlab.experiments import ch04

HIGH = "CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*) (§3.1)"
EASIER = ("CA2 is easier than CA1: dynamic obstacles are avoided more effectively than static ones "
          "(success over the whole grid, §3.2)")
CA2_98 = ch04.CA2_MOST_98
TRADE = "CA1: higher velocities go with smaller minimum distances across the agents (§3.1, Fig. 8b)"
CA3_COL = "CA3: the primary failure mode is collision, not time-outs or workspace exits (§3.3)"


def _episodes(rates: dict[str, float], n: int = 200, other: str = "collision", seed: int = 0) -> pd.DataFrame:
    rows = []
    for name, rate in rates.items():
        k = int(round(rate * n))
        for i in range(n):
            rows.append({"name": name, "seed": seed, "outcome": "target_reached" if i < k else other,
                         "min_distance": 10.0 + int(name[2]) if name.startswith("C_") else 10.0,
                         "mean_velocity": 2.0 - 0.5 * int(name[2]) if name.startswith("C_") else 1.0})
    return pd.DataFrame(rows)


def test_d2_small_gain_is_not_a_yes():
    """5 % -> 9 % over 200 episodes (the old 'holds') is inside the binomial intervals."""
    ep = _episodes({**{g: 0.9 for g in grid_names()}, "C_2_1_D1": 0.05, "C_2_1_D2": 0.09})
    c = ch04.claims({"CA1": ep}).set_index("claim")["holds"]
    assert c["CA1: D2 retraining raises success under disturbance above D1 (C_2_1)"] == "undetermined"
    ep = _episodes({**{g: 0.9 for g in grid_names()}, "C_2_1_D1": 0.05, "C_2_1_D2": 0.95})
    c = ch04.claims({"CA1": ep}).set_index("claim")["holds"]
    assert c["CA1: D2 retraining raises success under disturbance above D1 (C_2_1)"] == "yes"


def test_findings_follow_the_numbers():
    rates = {g: (0.2 if g in ("C_3_1", "C_3_2") else 0.95) for g in grid_names()}
    ep1 = _episodes(rates, other="exited_workspace")
    ep2 = _episodes({g: 0.99 for g in grid_names()})
    c = ch04.claims({"CA1": ep1, "CA2": ep2}).set_index("claim")["holds"]
    assert c[HIGH] == "yes"
    assert c["CA1: those failures are time-outs and workspace exits, not collisions (§3.1)"] == "yes"
    assert c["CA1: C_3_2 frequently exits the workspace (§3.1; Table 2: in most episodes)"] == "yes"
    assert c["CA1: a larger γ_OA keeps a larger minimum distance (successful episodes; §3.1, Fig. 8a)"] == "yes"
    assert c["CA1: a larger γ_OA makes the agent slower (successful episodes; §3.1, Fig. 8a)"] == "yes"
    assert c[EASIER] == "yes"
    assert c[CA2_98] == "undetermined"
    # the mirror image is a "no", not an "undetermined"
    flipped = _episodes({g: (0.95 if g in ("C_3_1", "C_3_2") else 0.2) for g in grid_names()})
    c = ch04.claims({"CA1": flipped}).set_index("claim")["holds"]
    assert c[HIGH] == "no"


def test_ca2_claim_waits_for_every_grid_agent():
    """One CA2 agent at 100 % is not "most grid agents reach the target in > 98 %" (a partial sweep said yes)."""
    one = ch04.claims({"CA2": _episodes({"C_1_1": 1.0})}).set_index("claim")
    assert one.loc[CA2_98, "holds"] == "undetermined"
    assert "8/9 agents without episodes" in one.loc[CA2_98, "evidence"] and "(1 of 9 agents)" in one.loc[CA2_98, "ours"]
    all_nine = ch04.claims({"CA2": _episodes({g: 1.0 for g in grid_names()})}).set_index("claim")
    assert all_nine.loc[CA2_98, "holds"] == "yes" and "of 9 agents" not in all_nine.loc[CA2_98, "ours"]
    one_low = _episodes({g: (0.5 if g == "C_3_2" else 1.0) for g in grid_names()})
    assert ch04.claims({"CA2": one_low}).set_index("claim").loc[CA2_98, "holds"] == "partly"


def test_several_seeds_must_agree_beyond_their_spread():
    """Pooled over seeds a gap can look certain while one seed contradicts it: then it is undetermined."""
    grid = grid_names()
    a = _episodes({g: (0.2 if g in ("C_3_1", "C_3_2") else 0.95) for g in grid}, seed=0, other="step_limit")
    b = _episodes({g: (0.3 if g in ("C_3_1", "C_3_2") else 0.9) for g in grid}, seed=1, other="step_limit")
    c = _episodes({g: (1.0 if g in ("C_3_1", "C_3_2") else 0.85) for g in grid}, seed=2,
                  other="step_limit")  # this seed shows the opposite
    three = ch04.claims({"CA1": pd.concat([a, b, c])}).set_index("claim")
    assert three.loc[HIGH, "holds"] == "undetermined"
    assert "over seeds" in three.loc[HIGH, "evidence"]
    c2 = _episodes({g: (0.25 if g in ("C_3_1", "C_3_2") else 0.93) for g in grid}, seed=2, other="step_limit")
    assert ch04.claims({"CA1": pd.concat([a, b, c2])}).set_index("claim").loc[HIGH, "holds"] == "yes"


def test_speed_clearance_tradeoff_and_ca3_failure_mode():
    grid = grid_names()
    frames = []
    for seed in (0, 1, 2):
        frames.append(_episodes({g: 0.9 for g in grid}, n=20, seed=seed))
    ep = pd.concat(frames)  # _episodes: distance grows, velocity falls with gamma_OA -> negative correlation
    ep["min_distance"] += ep["name"].map(lambda n: int(n[4]) * 0.1)  # break ties inside a row
    c = ch04.claims({"CA1": ep}).set_index("claim")["holds"]
    assert c[TRADE] == "yes"
    flipped = ep.copy()
    flipped["mean_velocity"] = 3.0 - flipped["mean_velocity"]  # faster with more clearance: the mirror image
    assert ch04.claims({"CA1": flipped}).set_index("claim")["holds"][TRADE] == "no"
    one = ch04.claims({"CA1": frames[0]}).set_index("claim")["holds"]
    assert one[TRADE] == "undetermined"  # one seed decides nothing
    col = ch04.claims({"CA3": _episodes({g: 0.9 for g in grid}, other="collision")}).set_index("claim")["holds"]
    assert col[CA3_COL] == "yes"
    te = ch04.claims({"CA3": _episodes({g: 0.9 for g in grid}, other="step_limit")}).set_index("claim")["holds"]
    assert te[CA3_COL] == "no"


def test_run_smoke_tables_claims_figures():
    r = ch04.run("smoke", [0], progress=False, cache="read")
    assert set(r.claims["holds"]) <= {"yes", "partly", "no", "undetermined"}
    assert len(r.claims) >= 8
    assert "CA1_training_curves" in r.figures and len(r.tables["CA1_training_curves"])
    for s in r.extra["seeds"]:
        ep = r.tables[f"{s}_episodes"]
        n_agents = ep.groupby(["name", "seed"]).ngroups
        assert len(ep) == n_agents * ch04.CONFIG.smoke.eval_episodes
        assert set(ep["outcome"]) <= {"target_reached", "collision", "step_limit", "exited_workspace"}
        side = r.tables[f"{ch04.PAPER_TABLE[s]}_{s}_vs_paper"]
        assert any("paper: Table" in c for c in side.columns)
        assert f"{s}_boxplots" in r.figures
        assert np.isfinite(ep["return"]).all()
