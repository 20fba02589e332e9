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


def test_rhomboid_without_pixel_noise_is_one_deterministic_run_per_controller():
    """noise_px=0, the agents' training condition: classic IBVS has one row (repeating a noise-free run adds
    nothing), the rows say their noise, and the run differs from the noisy one only by the noise."""
    a, runs = ch05.rhomboid_table({}, "smoke", noise_px=0.0)
    b, _ = ch05.rhomboid_table({}, "smoke", noise_px=0.0)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 1 and a.noise_px.tolist() == [0.0] and list(runs) == ["classic"]
    noisy, _ = ch05.rhomboid_table({}, "smoke")
    assert len(noisy) == ch05.CONFIG.smoke.noise_seeds and (noisy.noise_px == ch05.NOISE_PX).all()
    # noise roughens the commands: the noise-free run is smoother than every noisy one
    assert (a.smoothness_mps_per_step.iloc[0] < noisy.smoothness_mps_per_step).all()
    with pytest.raises(ValueError, match="noise_px"):
        ch05.rhomboid_table({}, "smoke", noise_px=-1.0)


def test_noise_free_claims_judge_rl_seeds_against_the_one_classic_run():
    rows = _fake_rows([30, 31, 30.5], [40]).assign(noise_px=0.0)
    table = ch05.claims(_fake_rows([30, 31, 30.5], [40, 40.2]), _fake_sweep(), {}, {}, None, rows)
    C.validate_claims(table)
    free = table[table.claim.str.contains("no pixel noise")]
    assert len(free) == 2
    std = free[free.claim.str.contains("error std")].iloc[0]
    smooth = free[free.claim.str.contains("smoother")].iloc[0]
    assert std.holds == "yes" and "deterministic: one run" in std.ours  # 30-31 px against classic's 40 px
    assert smooth.holds == "yes"  # RL 0.0050-0.0052 against classic's 0.01 m/s per step
    # the wrong direction is refuted: RL rougher than the noise-free classic run
    rough = rows.assign(smoothness_mps_per_step=np.where(rows.approach == "RL", 0.03, 0.01))
    row = ch05.noise_free_claims(rough, "Table 5")[1]
    assert row["holds"] == "no"
    # rows with pixel noise are refused: they are not the training condition
    with pytest.raises(ValueError, match="noise_px=0"):
        ch05.noise_free_claims(rows.assign(noise_px=1.0), "Table 5")
    # without the noise-free rows the table has no such claim (the old call still works)
    assert not ch05.claims(_fake_rows([30, 31, 30.5], [40, 40.2]), _fake_sweep(), {}, {}, None).claim.str.contains(
        "no pixel noise").any()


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


def _po_sweep():
    """A synthetic λ sweep: the std falls with λ while the overshoot rises; λ = 8 loses the target."""
    spec = [  # gain, std x, std y, PO x %, PO y %, lost
        (0.75, 60.0, 40.0, 0.0, 0.0, 0), (1.5, 37.0, 25.0, 5.0, 4.0, 0), (4.0, 17.5, 11.4, 48.0, 30.0, 0),
        (5.0, 15.0, 10.0, 60.0, 35.0, 0), (6.0, 14.0, 9.5, 50.0, 45.0, 0), (8.0, 10.0, 7.0, 20.0, 20.0, 1)]
    return pd.DataFrame([{"gain": g, "ex_std_px": sx, "ey_std_px": sy, "po_ex_pct": px, "po_ey_pct": py, "lost": lost,
                          "smoothness_mps_per_step": 0.01 * g, "ex_std_values": [sx, sx + 0.1],
                          "ey_std_values": [sy, sy + 0.1]} for g, sx, sy, px, py, lost in spec])


def _po_rows():
    """RL rows whose PO is 55.0 / 41.1 % on average over seeds: two noise seeds per RL seed, PO ± 2 % about the
    seed's mean (the same std in both, so only PO differs from the :func:`_fake_rows` ones)."""
    rows = _fake_rows([22.0, 27.0, 18.0], [62.0, 63.0]).astype({"po_ex_pct": float, "po_ey_pct": float})
    per_seed = {0: (1.4, 45.2), 1: (150.1, 77.8), 2: (13.5, 0.3)}
    rl = rows[rows.approach == "RL"]
    noisy = [rl.assign(po_ex_pct=rl.seed.map(lambda s: per_seed[s][0] + d),
                       po_ey_pct=rl.seed.map(lambda s: per_seed[s][1] - d), noise_seed=k)
             for k, d in enumerate((-2.0, 2.0))]
    return pd.concat([rows[rows.approach == "Classic"], *noisy], ignore_index=True)


def test_overshoot_matched_gain_differs_from_the_10_percent_one():
    sweep, rows = _po_sweep(), _po_rows()
    assert ch05.rl_mean_po(rows) == pytest.approx((55.0, 41.1))
    # PO ≤ 10 % on both axes: only 0.75 and 1.5 qualify, 1.5 has the lower std
    assert ch05.tuned_gain(sweep) == ch05.best_gain(sweep) == 1.5
    # PO ≤ RL's 55.0 / 41.1 %: 5.0 overshoots x by 60 %, 6.0 overshoots y by 45 %, 8.0 lost the target: λ = 4
    assert ch05.tuned_gain(sweep, ch05.rl_mean_po(rows)) == 4.0
    assert ch05.best_gain(sweep, (55.0, 41.1)) == ch05.best_gain(sweep, {"x": 55.0, "y": 41.1}) == 4.0
    # the limit is per axis: swapping the two limits changes the pick
    assert ch05.tuned_gain(sweep, (41.1, 55.0)) == 1.5
    # nothing qualifies: tuned_gain says so, best_gain keeps its old fallback (lowest std among runs not lost)
    assert ch05.tuned_gain(sweep, (-1.0, -1.0)) is None and ch05.best_gain(sweep, -1.0) == 6.0
    with pytest.raises(ValueError, match="pair"):
        ch05.tuned_gain(sweep, (1.0, 2.0, 3.0))


def test_claims_have_the_10_percent_and_the_overshoot_matched_rows():
    table = ch05.claims(_po_rows(), _po_sweep(), {}, {}, None)
    C.validate_claims(table)
    tuned = table[table.claim.str.startswith("RL's error std is below the best-tuned classic")]
    matched = table[table.claim.str.startswith("RL's error std is below the overshoot-matched classic")]
    assert len(tuned) == 1 and len(matched) == 1
    tuned, matched = tuned.iloc[0], matched.iloc[0]
    assert "λ = 1.5, PO ≤ 10 %" in tuned.claim and "λ = 4, PO ≤ RL's 55.0 / 41.1 %" in matched.claim
    # the evidence names the matched λ, its PO and RL's, and each axis is judged (every over the axes)
    assert "RL's own mean PO on each axis" in matched.evidence and "here ≤ 55.0 / 41.1 % (x / y)" in matched.evidence
    assert "picked λ = 4, PO 48.0 / 30.0 %" in matched.evidence and "picked λ = 1.5, PO 5.0 / 4.0 %" in tuned.evidence
    assert "universal claim" in matched.evidence and "x: " in matched.evidence and "y: " in matched.evidence
    # RL 22.3 ± 4.5 / 22.3 ± 4.5 px: below λ = 1.5 (37 / 25 px) on x, inside the noise on y; λ = 4 (17.5 / 11.4 px)
    # is below RL on both axes -> at matched overshoot the claim is refuted
    assert tuned.holds == "undetermined" and matched.holds == "no"
    # no λ of the sweep at or under RL's overshoot: the row says so, undetermined
    none = ch05.claims(_po_rows(), _po_sweep().assign(lost=1), {}, {}, None)
    row = none[none.claim.str.startswith("RL's error std is below the overshoot-matched")].iloc[0]
    assert row.holds == "undetermined" and "no λ qualifies" in row.claim and "no λ of the sweep" in row.evidence


def test_fig10_conventions_shift_the_recorded_curve_by_the_mean_reset_shaping():
    s0_mean, s0_std = ch05.reset_shaping_stats()
    # the grid mean agrees with the shaping of env resets (the starts the env draws)
    from navlab.envs.servo import ServoEnv

    env, s0 = ServoEnv(), []
    for k in range(300):
        env.reset(seed=k)
        s0.append(env._prev_shaping)
    assert np.mean(s0) == pytest.approx(s0_mean, abs=3 * s0_std / np.sqrt(300))
    assert -40 < s0_mean < -20  # a start 0.55 m off on average: ~30 of shaping
    curve = [[400 * (i + 1), 25.0 + (i % 3), 1.0, 100.0] for i in range(300)]
    tab = ch05.fig10_conventions({0: curve}, {}).set_index("first_shaping")
    assert list(tab.index) == ["reset_state", "zero"]
    assert tab.loc["reset_state", "train_late_return"] == pytest.approx(ch05.training_curve_stats(curve)["late_return"])
    assert tab.loc["zero", "train_late_return"] == pytest.approx(tab.loc["reset_state", "train_late_return"] + s0_mean)
    assert tab.loc["zero", "train_shift_se"] == pytest.approx(s0_std / np.sqrt(60))
    assert "eval_return_mean" not in tab  # no model, no evaluation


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
    # the same run also gives its last weights (the paper's agent), kept when the run reached the budget
    last = read_record(paths[1], "user")
    assert [rec.name, last.name] == ["ddpg_seed0", "ddpg_last_seed0"] and last.extra["weights"] == "last"
    assert last.extra["selected_step"] == smoke.train_steps and "weights" not in rec.extra
    assert (T.run_dir(0, smoke) / "last_smoke.zip").is_file() and T.last_path(0, smoke).name == "last_smoke.zip"
    import torch

    want = T.load_last(0, smoke).actor.state_dict()
    got = ch05.load_models([0], smoke, weights="last")[0][0].actor.state_dict()
    assert all(torch.equal(want[k], got[k]) for k in want)
    # the last weights are not the selected policy unless the last validation was the best
    sel_step = T.selection(T.read_state(0, smoke), smoke)["step"]
    assert rec.extra["selected_step"] == sel_step
    # a budget the run has not reached has no last weights, and says so
    with pytest.raises(FileNotFoundError, match="holds no weights at 2000 steps"):
        T.last_path(0, dataclasses.replace(smoke, train_steps=2000))
    with pytest.raises(ValueError, match="weights"):
        ch05.train("smoke", [0], progress=False, weights=("best",))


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
    got = {k: v for k, v in dataclasses.asdict(cfg).items() if k not in ("budget", "agent_weights", "svm_solver")}
    assert got == OLD_CONFIG[budget] and cfg.budget == budget
    # added for #21: L-SVM on LIBLINEAR at full, where LIBSVM's cross-validation alone takes days (docs/ch05.md)
    assert cfg.svm_solver == ("liblinear" if budget == "full" else "libsvm")
    # added for #21 (the paper's agent is the run's last weights); the selected policy until those are shipped
    assert cfg.agent_weights == "selected"
    with pytest.raises(ValueError, match="agent_weights"):
        dataclasses.replace(cfg, agent_weights="best")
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


def test_classifier_sweep_gives_the_table_s_rows_one_file_per_fit(tmp_path):
    """`navlab sweep ch05 --set study=classifiers` (the paper's scale runs there, resumable): one result file per
    fit, and the rows read back are classifier_table's, fit for fit (the same splits from each test's generator)."""
    from navlab.cli import main
    from navlab.sweep import load_results

    out = tmp_path / "clf"
    assert main(["sweep", "ch05", "--budget", "smoke", "--set", "study=classifiers", "--set", "models=CNN6,L2R-LR",
                 "--out", str(out), "--no-progress"]) == 0
    files = sorted(p.name for p in out.glob("*.json"))
    # smoke: 2 tests; CNN6 on the paper split only (grouped_models = CNN5, L2R-LR), L2R-LR on both
    assert files == sorted(f"clf_smoke_test{t}_{s}_{m}.json" for t in (0, 1)
                           for s, m in (("paper", "CNN6"), ("paper", "L2R-LR"), ("grouped", "L2R-LR")))
    swept = ch05.classifier_rows_from_sweep(load_results(out))
    # the shipped fits are read the same way, that budget's only (data/sweeps/ch05_classifiers_<budget>/ at full)
    pd.testing.assert_frame_equal(ch05.shipped_classifier_rows("smoke", out), swept)
    assert ch05.shipped_classifier_rows("quick", out).empty
    assert ch05.fit_coverage(swept, ch05.CONFIG.smoke, "grouped") == {"CNN5": 0, "L2R-LR": 2}
    assert ch05.shipped_fits_dir("full").parts[-2:] == ("sweeps", "ch05_classifiers_full")
    table = ch05.classifier_table("smoke")
    table = table[table.classifier.isin(["CNN6", "L2R-LR"])].reset_index(drop=True)
    cols = ["test", "split", "classifier", "set", "n_train", "n_test", "C", "epochs"] + ch05.SCORE_COLS
    pd.testing.assert_frame_equal(swept[cols], table[cols])
    # the λ sweep is unchanged and the options are checked
    assert [r.run_id for r in ch05.SWEEP.runs("smoke", [0], {})] == [f"gain{g:g}_mean" for g in ch05.CONFIG.smoke.gains]
    with pytest.raises(ValueError, match="CNN9"):
        ch05.SWEEP.runs("smoke", [0], {"study": "classifiers", "models": "CNN9"})
    with pytest.raises(ValueError, match="study"):
        ch05.SWEEP.runs("smoke", [0], {"study": "cnn"})
    with pytest.raises(ValueError, match="study=classifiers"):
        ch05.SWEEP.runs("smoke", [0], {"models": "CNN5"})


def test_shipped_full_classifier_fits_are_fits_of_the_full_config():
    """Every file in data/sweeps/ch05_classifiers_full/ is one run of the full config's classifier sweep (the
    same run id and parameters), with its training and test rows on the paper's data size."""
    from navlab.sweep import load_results

    folder = ch05.shipped_fits_dir("full")
    assert (folder / "README.md").is_file()
    runs = {r.run_id: r.params for r in ch05.classifier_sweep_runs(ch05.CONFIG.full)}
    results = load_results(folder)
    for res in results:
        assert runs[res["run_id"]] == res["params"], res["run_id"]
        train, test = res["result"]["rows"]
        assert (train["set"], test["set"]) == ("train", "test")
        assert train["n_train"] + test["n_test"] + 1_500 == 10_000 or res["params"]["split"] == "grouped"
        assert 0.5 < test["f1_c1"] <= 1 and test["ms_per_image"] > 0
    rows = ch05.shipped_classifier_rows("full")
    assert len(rows) == 2 * len(results)
    # what run() and notebook 05 show at full: these rows, nothing trained
    pd.testing.assert_frame_equal(ch05.classifier_rows("full"), rows)
