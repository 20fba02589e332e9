"""Chapter 05's target classifiers (§4.3.2, §5.2, Tables 2-4): HOG + L2R-LR / L-SVM and the CNNs of Table 2 on the
synthetic data set (:mod:`navlab.vision.synthetic`), on the paper's split and on one grouped by source image.

:func:`classifier_fit` is one fit: one evaluation test, one split, one classifier, two rows (its training and test
sets). :func:`classifier_table` runs every fit of a :class:`~navlab.experiments.ch05_config.Ch05Config` in one
process (``navlab run ch05``, notebook 05); :func:`classifier_sweep_runs` hands the same fits to the resumable sweep
engine, one result file per fit (``navlab sweep ch05 --budget full --set study=classifiers --set
models=CNN5,CNN6``), for the paper's scale, where the whole set costs far more CPU than one session has
(``benchmarks/bench_ch05_classifier.py`` measures it). Both give the same rows: each fit draws its splits from
the generator of its test, as the table always did.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from navlab.experiments.ch05_config import CONFIG, Ch05Config, as_config
from navlab.sweep import SweepRun

SPLITS = ("paper", "grouped")
"""``"paper"``: random over augmented images (siblings of one source leak across the sets, as in the paper);
``"grouped"``: by source image."""


def _scores(y: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    from sklearn.metrics import precision_recall_fscore_support

    p, r, f, _ = precision_recall_fscore_support(y, pred, labels=[1, 0], zero_division=0)
    return {"precision_c1": p[0], "precision_c2": p[1], "recall_c1": r[0], "recall_c2": r[1], "f1_c1": f[0], "f1_c2": f[1]}


@functools.lru_cache(maxsize=2)
def _data_and_features(scale: float, difficulty: str) -> tuple[Any, np.ndarray]:
    """The data set (seed 0) and its HOG features, built once per process for each size (a sweep worker runs
    many fits on the same data)."""
    from navlab.vision import hog as H
    from navlab.vision.synthetic import make_dataset

    data = make_dataset(scale, seed=0, difficulty=difficulty)
    return data, H.hog_features(data.images)


def models_of(cfg: Ch05Config, split: str) -> list[str]:
    """The classifiers ``cfg`` fits on ``split``: its CNNs and both linear models (on the grouped split only
    ``cfg.grouped_models``, when set)."""
    from navlab.vision import hog as H

    models = list(cfg.cnns) + list(H.LINEAR_MODELS)
    if split == "grouped" and cfg.grouped_models is not None:
        models = [m for m in models if m in cfg.grouped_models]
    return models


def classifier_fit(cfg: Ch05Config | str | None, test: int, split: str, name: str) -> list[dict[str, Any]]:
    """One fit of Tables 3-4: classifier ``name`` on evaluation test ``test``'s ``split``; returns its two rows
    (``set`` = ``"train"`` and ``"test"``) with precision/recall/F1 per class, the CNN's epochs and seconds per
    epoch or the linear model's C and fit seconds, and the ms per image on the test set (HOG included for the
    linear models)."""
    import torch

    from navlab.vision import cnn as V
    from navlab.vision import hog as H
    from navlab.vision.synthetic import grouped_split, paper_split

    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if name not in V.TABLE2 and name not in H.LINEAR_MODELS:
        raise ValueError(f"unknown classifier {name!r}: one of {', '.join([*V.TABLE2, *H.LINEAR_MODELS])}")
    torch.set_num_threads(1)
    cfg = as_config(cfg)
    data, feats = _data_and_features(cfg.clf_scale, cfg.difficulty)
    rng = np.random.default_rng(1000 + int(test))  # both splits from the test's generator, paper first
    splits = {"paper": paper_split(len(data), rng), "grouped": grouped_split(data.groups, rng)}
    tr, va, te = splits[split]
    row: dict[str, Any] = {"test": int(test), "split": split, "classifier": name, "n_train": len(tr), "n_test": len(te)}
    if name in H.LINEAR_MODELS:
        t0 = time.perf_counter()
        model, c = H.fit_linear(name, feats[np.r_[tr, va]], data.labels[np.r_[tr, va]], cfg.c_grid or H.C_GRID_PAPER,
                                seed=int(test), svm_solver=cfg.svm_solver)
        row.update(C=c, fit_s=time.perf_counter() - t0, train_s_per_epoch=np.nan)
        pred_tr, pred_te = model.predict(feats[tr]), model.predict(feats[te])
        ms = H.time_per_image(model, data.images[te])
    else:
        spec = V.TABLE2[name]
        x = V.prepare(data.images, spec.channels)
        model, hist = V.train_cnn(spec, x[tr], data.labels[tr], x[va], data.labels[va], seed=int(test),
                                  max_epochs=cfg.clf_epochs, patience=cfg.clf_patience)
        row.update(C=np.nan, epochs=len(hist), train_s_per_epoch=float(np.mean([h["seconds"] for h in hist])))
        pred_tr, pred_te = V.predict(model, x[tr]), V.predict(model, x[te])
        ms = V.time_per_image(model, data.images[te], spec.channels)
    return [{**row, "set": "train", **_scores(data.labels[tr], pred_tr), "ms_per_image": np.nan},
            {**row, "set": "test", **_scores(data.labels[te], pred_te), "ms_per_image": ms}]


def classifier_table(cfg: Ch05Config | str | None = None, tests: Sequence[int] | None = None,
                     progress: bool = False) -> pd.DataFrame:
    """Tables 3-4 ours: one row per (evaluation test, split, classifier, set) (:func:`classifier_fit`, every fit of
    ``cfg``: ``clf_*``, ``c_grid``, ``cnns``, ``grouped_models``). ``cfg``: a :class:`Ch05Config`, or a budget name
    (notebook 05 passes one)."""
    cfg = as_config(cfg)
    tests = list(range(cfg.clf_tests)) if tests is None else list(tests)
    fits = [(t, split, name) for t in tests for split in SPLITS for name in models_of(cfg, split)]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(fits), desc="classifiers", leave=False)
    rows = []
    for fit in fits:
        rows += classifier_fit(cfg, *fit)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return pd.DataFrame(rows)


def classifier_sweep_runs(cfg: Ch05Config, models: Sequence[str] | None = None) -> list[SweepRun]:
    """The fits of ``cfg`` as sweep runs (one result file each), optionally only ``models``."""
    runs = []
    for t in range(cfg.clf_tests):
        for split in SPLITS:
            for name in models_of(cfg, split):
                if models is None or name in models:
                    runs.append(SweepRun(f"clf_{cfg.budget}_test{t}_{split}_{name}",
                                         {"study": "classifiers", "budget": cfg.budget, "test": t, "split": split,
                                          "classifier": name}))
    return runs


def classifier_sweep_one(params: Mapping[str, Any]) -> dict[str, Any]:
    """One sweep run of :func:`classifier_sweep_runs` (top-level, picklable): the fit's rows."""
    rows = classifier_fit(CONFIG(params["budget"]), int(params["test"]), str(params["split"]), str(params["classifier"]))
    return {"rows": [{k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in r.items()} for r in rows]}


def classifier_rows_from_sweep(results: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """The rows of finished classifier sweep runs (:func:`navlab.sweep.load_results`) as one table, in the
    order :func:`classifier_table` gives them."""
    from navlab.vision import cnn as V
    from navlab.vision import hog as H

    split_order = {s: i for i, s in enumerate(SPLITS)}
    model_order = {m: i for i, m in enumerate([*V.TABLE2, *H.LINEAR_MODELS])}
    runs = sorted((res for res in results if res["params"].get("study") == "classifiers"),
                  key=lambda res: (int(res["params"]["test"]), split_order[res["params"]["split"]],
                                   model_order[res["params"]["classifier"]]))
    rows = [r for res in runs for r in res["result"]["rows"]]  # each fit's train row, then its test row
    return pd.DataFrame(rows)


def shipped_fits_dir(budget: str = "full") -> Path:
    """``data/sweeps/ch05_classifiers_<budget>/``: the classifier fits of the paper's scale that ship with the kit,
    one sweep result file per fit, written there by ``navlab sweep ch05 --budget full --set study=classifiers
    --set models=... --out data/sweeps/ch05_classifiers_full`` (the folder's README names the command and what is in)."""
    from navlab.paths import data_path

    return data_path("sweeps", f"ch05_classifiers_{budget}")


def shipped_classifier_rows(cfg: Ch05Config | str | None, folder: str | Path | None = None) -> pd.DataFrame:
    """The shipped fits of ``cfg.budget`` (:func:`shipped_fits_dir`, or ``folder``) as :func:`classifier_table`'s
    rows; empty when none is shipped. Only files of that budget are read; the fits may be any subset of
    :func:`classifier_sweep_runs` (:func:`fit_coverage` says which are missing)."""
    from navlab.sweep import load_results

    cfg = as_config(cfg)
    results = [r for r in load_results(shipped_fits_dir(cfg.budget) if folder is None else folder)
               if r.get("params", {}).get("study") == "classifiers" and r["params"].get("budget") == cfg.budget]
    return classifier_rows_from_sweep(results)


def classifier_rows(cfg: Ch05Config | str | None = None, progress: bool = False,
                    train: bool = True) -> pd.DataFrame | None:
    """Tables 3-4's rows as the chapter shows them: at ``full``, the shipped fits of the paper's scale
    (:func:`shipped_classifier_rows`, a subset that grows session by session) when there are any; else every fit of
    ``cfg`` trained now (:func:`classifier_table`), or ``None`` where ``train`` is false (a run on shipped agents
    only). ``cfg``: a :class:`Ch05Config`, or a budget name (notebook 05 passes one)."""
    cfg = as_config(cfg)
    shipped = shipped_classifier_rows(cfg) if cfg.budget == "full" else pd.DataFrame()
    if len(shipped):
        return shipped
    return classifier_table(cfg, progress=progress) if train else None


def fit_coverage(clf: pd.DataFrame, cfg: Ch05Config, split: str) -> dict[str, int]:
    """For each classifier ``cfg`` fits on ``split`` (:func:`models_of`), how many of its ``cfg.clf_tests``
    evaluation tests ``clf`` holds (a shipped subset of the paper's scale may hold fewer, or none)."""
    d = clf[(clf.split == split) & (clf.set == "test")] if len(clf) else clf
    return {m: int(d[d.classifier == m].test.nunique()) if len(d) else 0 for m in models_of(cfg, split)}


SCORE_COLS = ["precision_c1", "precision_c2", "recall_c1", "recall_c2", "f1_c1", "f1_c2"]


def table4_ours(clf: pd.DataFrame, split: str = "paper", which: str = "test") -> pd.DataFrame:
    """Mean over evaluation tests, Table 3/4 layout (``which`` = "train" or "test")."""
    d = clf[(clf.split == split) & (clf.set == which)]
    extra = "ms_per_image" if which == "test" else "train_s_per_epoch"
    order = [m for m in ["CNN1", "CNN2", "CNN3", "CNN4", "CNN5", "CNN6", "CNN7", "CNN8", "L2R-LR", "L-SVM"]
             if m in set(d.classifier)]
    return d.groupby("classifier")[SCORE_COLS + [extra]].mean().loc[order].reset_index()


def tradeoff_distance(tab: pd.DataFrame) -> pd.Series:
    """Fig. 8's criterion: distance to (time 0, F1 1) after min-max normalising time and mean F1."""
    t = tab["ms_per_image"].to_numpy(float)
    f = tab[["f1_c1", "f1_c2"]].mean(axis=1).to_numpy(float)
    tn = (t - t.min()) / max(t.max() - t.min(), 1e-12)
    fn = (f - f.min()) / max(f.max() - f.min(), 1e-12)
    return pd.Series(np.hypot(tn, 1 - fn), index=tab["classifier"].to_numpy())
