"""ch04: the paper's findings under the noise rule, and run() end to end at smoke."""

import numpy as np
import pandas as pd

from navlab.envs.usv import grid_names
from navlab.experiments import ch04


def _episodes(rates: dict[str, float], n: int = 200, other: str = "collision") -> pd.DataFrame:
    rows = []
    for name, rate in rates.items():
        k = int(round(rate * n))
        for i in range(n):
            rows.append({"name": name, "seed": 0, "outcome": "target_reached" if i < k else other,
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
    assert c["CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*)"] == "yes"
    assert c["CA1: those failures are time-outs and workspace exits, not collisions"] == "yes"
    assert c["CA1: C_3_2 exits the workspace in most episodes"] == "yes"
    assert c["CA1: a larger γ_OA keeps a larger minimum distance (successful episodes)"] == "yes"
    assert c["CA1: a larger γ_OA makes the agent slower (successful episodes)"] == "yes"
    assert c["CA2 is easier than CA1 (success over the whole grid)"] == "yes"
    assert c["CA2: every grid agent reaches the target in at least 98 % of episodes"] == "undetermined"
    # the mirror image is a "no", not an "undetermined"
    flipped = _episodes({g: (0.95 if g in ("C_3_1", "C_3_2") else 0.2) for g in grid_names()})
    c = ch04.claims({"CA1": flipped}).set_index("claim")["holds"]
    assert c["CA1: high γ_OA against low γ_TC (C_3_1, C_3_2) fails more often than γ_OA = 0.1 (C_1_*)"] == "no"


def test_run_smoke_tables_claims_figures():
    r = ch04.run("smoke", [0], progress=False)
    assert set(r.claims["holds"]) <= {"yes", "partly", "no", "undetermined"}
    assert len(r.claims) >= 8
    for s in ch04.SCENARIOS:
        ep = r.tables[f"{s}_episodes"]
        assert len(ep) == (9 + 2) * ch04.CONFIG.eval_episodes("smoke")
        assert set(ep["outcome"]) <= {"target_reached", "collision", "step_limit", "exited_workspace"}
        side = r.tables[f"{ch04.PAPER_TABLE[s]}_{s}_vs_paper"]
        assert any("paper: Table" in c for c in side.columns)
        assert f"{s}_boxplots" in r.figures
        assert np.isfinite(ep["return"]).all()
