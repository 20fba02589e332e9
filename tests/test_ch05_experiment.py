"""ch05 experiment: Table 5 metrics, the λ sweep, claims, reproducibility, training bookkeeping."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from navlab import claims as C
from navlab.envs.servo import ServoParams
from navlab.experiments import ch05
from navlab.experiments import ch05_train as T


def test_step_metrics_on_a_known_response():
    dt = 0.05
    t = np.arange(100) * dt
    e = 40.0 * np.exp(-t / 0.3) * np.cos(6 * t)  # a damped oscillation: it overshoots
    mask = np.zeros(100, int)
    ess, po = ch05.step_metrics(e, mask, dt)
    assert ess == pytest.approx(np.abs(e[-20:]).mean())
    assert po == pytest.approx(max(0, (-e).max()) / 40 * 100)
    assert po > 1
    # a monotone decay has no overshoot; a response with the sign convention reversed would report one
    e2 = 40.0 * np.exp(-t / 0.3)
    assert ch05.step_metrics(e2, mask, dt)[1] == 0.0
    assert ch05.step_metrics(-e2, mask, dt)[1] == 0.0


def test_classic_on_the_rhomboid_is_deterministic_and_sensible():
    a, _ = ch05.rhomboid_table({}, "smoke")
    b, _ = ch05.rhomboid_table({}, "smoke")
    pd.testing.assert_frame_equal(a, b)
    assert not a.lost.any()
    assert (a.ex_std_px > 5).all() and (a.ex_std_px < 200).all()
    # noise seeds differ
    assert a.ex_std_px.iloc[0] != a.ex_std_px.iloc[1]


def test_higher_gain_tracks_tighter_but_rougher():
    s = ch05.lambda_sweep("smoke", gains=(0.5, 3.0))
    lo, hi = s.iloc[0], s.iloc[1]
    assert hi.ex_std_px < lo.ex_std_px and hi.ey_std_px < lo.ey_std_px
    assert hi.smoothness_mps_per_step > lo.smoothness_mps_per_step
    assert ch05.best_gain(s, max_po=1e9) == 3.0
    s.loc[1, "po_ex_pct"] = 50.0  # a λ that overshoots 50 % is not a tuned one
    assert ch05.best_gain(s) == 0.5


def test_classic_ibvs_static_convergence_is_exponential():
    e = ch05.static_convergence(ch05.classic_controller(), steps=300)
    assert e[-1] < 1e-4 * e[0]
    # the log-error slope settles at the closed-loop rate (lag included), not zero
    slope = np.diff(np.log(e[150:250])).mean()
    assert slope < -0.02


def test_validation_starts_are_fixed_and_apart_from_the_test_path():
    a, b = T.validation_starts(), T.validation_starts()
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= ServoParams().start_half_width)
    assert T.VALIDATION_SEED != ch05.NOISE_SEED_BASE


def _fake_rows(rl_std, cl_std, rl_mean=0.2, rl_ss=0.1):
    rows = []
    for s, v in enumerate(cl_std):
        rows.append({"approach": "Classic", "seed": -1, "ex_std_px": v, "ey_std_px": v, "ex_mean_px": 0.3,
                     "ey_mean_px": 0.2, "ex_ss_px": 0.5, "ey_ss_px": 0.5, "po_ex_pct": 1, "po_ey_pct": 1,
                     "smoothness_mps_per_step": 0.01, "gain": 0.75})
    for s, v in enumerate(rl_std):
        rows.append({"approach": "RL", "seed": s, "ex_std_px": v, "ey_std_px": v, "ex_mean_px": rl_mean,
                     "ey_mean_px": rl_mean, "ex_ss_px": rl_ss, "ey_ss_px": rl_ss, "po_ex_pct": 1, "po_ey_pct": 1,
                     "smoothness_mps_per_step": 0.005 + 0.0001 * s, "gain": np.nan})
    return pd.DataFrame(rows)


def _fake_sweep():
    return pd.DataFrame([{"gain": 0.75, "ex_std_px": 40.0, "ey_std_px": 40.0, "smoothness_mps_per_step": 0.01, "lost": 0,
                          "po_ex_pct": 0.0, "po_ey_pct": 0.0,
                          "ex_std_values": [40.0, 40.1], "ey_std_values": [40.0, 40.1]}])


def test_claims_follow_the_numbers_and_reject_the_wrong_direction():
    good = ch05.claims(_fake_rows([30, 31, 30.5], [40, 40.2]), _fake_sweep(), {}, {}, None)
    C.validate_claims(good)
    row = good[good.claim.str.startswith("RL's error std is below classic")].iloc[0]
    assert row.holds == "yes"
    bad = ch05.claims(_fake_rows([50, 51, 50.5], [40, 40.2]), _fake_sweep(), {}, {}, None)
    assert bad[bad.claim.str.startswith("RL's error std is below classic")].iloc[0].holds == "no"
    biased = ch05.claims(_fake_rows([30, 31, 30.5], [40, 40.2], rl_mean=3.0, rl_ss=2.0), _fake_sweep(), {}, {}, None)
    assert biased[biased.claim.str.contains("mean error")].iloc[0].holds == "no"
    assert biased[biased.claim.str.contains("steady-state")].iloc[0].holds == "no"


def test_training_curve_claim_needs_both_parts():
    n = 200
    rising = [[i, 0.5, 0.01 * i, 0.0] for i in range(n)]
    flat_q = [[i, 0.5, 1.0 + 0.001 * np.sin(i), 0.0] for i in range(n)]
    far = [[i, -50.0, 0.01 * i, 0.0] for i in range(n)]
    get = lambda curves: ch05.claims(_fake_rows([30, 31], [40, 41]), _fake_sweep(), {}, curves, None) \
        .set_index("claim").filter(like="Training", axis=0).iloc[0].holds
    assert get({0: rising, 1: rising}) == "yes"
    assert get({0: flat_q, 1: [[i, 0.4, 1.0 + 0.001 * np.cos(i), 0] for i in range(n)]}) != "yes"
    assert get({0: far, 1: far}) != "yes"


def test_tradeoff_distance_picks_the_knee():
    tab = pd.DataFrame({"classifier": ["fast_bad", "knee", "slow_good"], "ms_per_image": [1.0, 2.0, 6.0],
                        "f1_c1": [0.90, 0.985, 0.99], "f1_c2": [0.90, 0.985, 0.99]})
    assert ch05.tradeoff_distance(tab).idxmin() == "knee"


def test_train_runs_resume_and_record(tmp_path, monkeypatch):
    monkeypatch.setenv("NAVLAB_CH05_RUNS", str(tmp_path / "runs"))
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path / "pre"))
    smoke = ch05.CONFIG.smoke
    s1 = T.train_seed(0, dataclasses.replace(smoke, train_steps=500))  # a small config, passed in
    assert s1["steps_done"] == 500 and len(s1["validation"]) == 1
    s2 = T.train_seed(0, smoke, steps=1000)
    assert s2["steps_done"] == 1000 and s2["resumed_at"] == [500] and len(s2["validation"]) == 2
    assert T.run_dir(0, smoke) != T.run_dir(0, ch05.CONFIG.quick) == T.run_dir(0, ch05.CONFIG.full) == T.run_dir(0)
    # a config built by hand never trains in the quick/full run's folder (the shipped agents' run)
    assert T.run_dir(0, dataclasses.replace(ch05.CONFIG.quick, budget="custom")) != T.run_dir(0, ch05.CONFIG.quick)
    paths = ch05.train("smoke", [0], progress=False)
    from navlab.pretrained import read_record

    rec = read_record(paths[0], "user")
    assert rec.budget == "smoke" and rec.algorithm_path == "navlab.agents.sb3.ddpg:TwoRateDDPG"
    assert rec.extra["steps_reached"] == ch05.CONFIG.smoke.train_steps and rec.extra["quality_floor"]["metric"]
    assert "navlab train ch05" in rec.command


# the values of the per-field config before it became one Ch05Config per budget (issue #20), with the
# steps that were ch05_train's TRAIN_STEPS / EVAL_EVERY: records and run folders depend on them
OLD_CONFIG = {
    "smoke": dict(train_steps=1_500, eval_every=500, seeds=(0,), noise_seeds=2, gains=(0.5, 0.75, 1.5, 3.0),
                  clf_scale=0.015, clf_tests=2, clf_epochs=2, clf_patience=1, c_grid=(0.01, 1.0),
                  cnns=("CNN5", "CNN6"), grouped_models=("CNN5", "L2R-LR"), difficulty="medium"),
    "quick": dict(train_steps=50_000, eval_every=5_000, seeds=(0, 1, 2), noise_seeds=5,
                  gains=tuple(np.round(np.geomspace(0.25, 8.0, 11), 3)), clf_scale=0.05, clf_tests=2, clf_epochs=8,
                  clf_patience=3, c_grid=(1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0),
                  cnns=("CNN1", "CNN3", "CNN5", "CNN6"), grouped_models=("CNN5", "L2R-LR"), difficulty="medium"),
    "full": dict(train_steps=560_000, eval_every=5_000, seeds=(0, 1, 2), noise_seeds=10,
                 gains=tuple(np.round(np.geomspace(0.25, 8.0, 16), 3)), clf_scale=1.0, clf_tests=6, clf_epochs=60,
                 clf_patience=5, c_grid=None, cnns=tuple(f"CNN{i}" for i in range(1, 9)), grouped_models=None,
                 difficulty="medium"),
}


@pytest.mark.parametrize("budget", ["smoke", "quick", "full"])
def test_config_values_are_those_of_the_per_field_config(budget):
    cfg = ch05.CONFIG(budget)
    got = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "budget"}
    assert got == OLD_CONFIG[budget] and cfg.budget == budget
    assert ch05.default_seeds(budget) == list(OLD_CONFIG[budget]["seeds"])
    assert ch05.as_config(budget) is cfg and ch05.as_config(cfg) is cfg
    assert dataclasses.replace(cfg, budget="custom") == cfg  # the label is left out of comparisons


def test_classifier_table_is_reproducible_and_has_both_splits():
    a = ch05.classifier_table("smoke", tests=[0])
    b = ch05.classifier_table("smoke", tests=[0])
    cols = ["test", "split", "classifier", "set"] + ch05.SCORE_COLS
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert set(a.split) == {"paper", "grouped"}
    t4 = ch05.table4_ours(a, "paper")
    assert list(t4.classifier) == ["CNN5", "CNN6", "L2R-LR", "L-SVM"] and (t4.ms_per_image > 0).all()
