"""What chapter 05's classifier study costs at the paper's scale, measured here (one torch thread).

    python benchmarks/bench_ch05_classifier.py [--epochs 1] [--scale 1.0] [--only CNN5,CNN6]

Tables 2-4 at ``--budget full`` (:data:`navlab.experiments.ch05_config.CONFIG` ``.full``: the paper's 10 000
images, 6 evaluation tests, up to 60 epochs with early stopping after 5 epochs without a better validation loss,
the paper's 31-value C grid with 5-fold cross-validation, every Table 2 CNN and both linear models on the paper's
split and on the split grouped by source image) are one ``classifier_table`` call. This script times its pieces
on this machine: the data set and its HOG features once, ``--epochs`` epochs of each CNN on the paper split's
training set (70 %), and each linear model's cross-validated fit. It then prints each model's cost for the whole
study (6 tests x 2 splits), with the CNNs between two bounds: the fewest epochs early stopping allows
(patience + 1 = 6) and the cap (60), and which CNNs fit in the issue's 12 CPU-hours (#21), cheapest first.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

BUDGET_CPU_H = 12.0  # the limit for the whole classifier set at the paper's scale


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--epochs", type=int, default=1, help="CNN epochs timed per model (default 1)")
    p.add_argument("--scale", type=float, default=1.0, help="data-set scale (1.0 = the paper's 10 000 images)")
    p.add_argument("--only", default="", help="comma-separated models to time (default: all of Table 2 + LR, SVM)")
    args = p.parse_args()

    from navlab.experiments.ch05_config import CONFIG
    from navlab.vision import cnn as V
    from navlab.vision import hog as H
    from navlab.vision.synthetic import make_dataset, paper_split

    torch.set_num_threads(1)
    full = CONFIG.full
    runs = full.clf_tests * 2  # tests x {paper, grouped} splits (grouped_models None: every model on both)
    print(f"machine: {machine()}")
    print(f"full config: scale {full.clf_scale}, {full.clf_tests} tests x 2 splits = {runs} fits per model, "
          f"epochs <= {full.clf_epochs} (patience {full.clf_patience}), C grid {len(H.C_GRID_PAPER)} values x 5 folds")

    t0 = time.perf_counter()
    data = make_dataset(args.scale, seed=0, difficulty=full.difficulty)
    t_data = time.perf_counter() - t0
    t0 = time.perf_counter()
    feats = H.hog_features(data.images)
    t_hog = time.perf_counter() - t0
    print(f"data set: {len(data)} images {data.images.shape[1:]} in {t_data:.1f} s; HOG features {feats.shape} in "
          f"{t_hog:.1f} s (once per study)")
    tr, va, te = paper_split(len(data), np.random.default_rng(1000))
    models = [m.strip() for m in args.only.split(",") if m.strip()] or list(full.cnns) + list(H.LINEAR_MODELS)
    rows = []
    for name in models:
        if name in H.LINEAR_MODELS:
            t0 = time.perf_counter()
            H.fit_linear(name, feats[np.r_[tr, va]], data.labels[np.r_[tr, va]], H.C_GRID_PAPER, seed=0)
            fit = time.perf_counter() - t0
            rows.append((name, fit * runs, fit * runs, f"cross-validated fit {fit:.1f} s"))
            print(f"  {name}: cross-validated fit {fit:.1f} s", flush=True)
            continue
        spec = V.TABLE2[name]
        x = V.prepare(data.images, spec.channels)
        _, hist = V.train_cnn(spec, x[tr], data.labels[tr], x[va], data.labels[va], seed=0, max_epochs=args.epochs,
                              patience=args.epochs + 1)
        epoch = float(np.mean([h["seconds"] for h in hist]))
        low, high = epoch * (full.clf_patience + 1) * runs, epoch * full.clf_epochs * runs
        rows.append((name, low, high, f"{epoch:.1f} s per epoch on {len(tr)} images"))
        print(f"  {name}: {epoch:.1f} s per epoch", flush=True)
    print(f"\nper model, the whole study ({runs} fits; CNNs from {full.clf_patience + 1} to {full.clf_epochs} epochs "
          "each), CPU-hours:")
    for name, low, high, what in rows:
        span = f"{low / 3600:.2f}" if low == high else f"{low / 3600:.2f} - {high / 3600:.2f}"
        print(f"  {name:7s} {span:>14s}   ({what})")
    total_low, total_high = sum(r[1] for r in rows), sum(r[2] for r in rows)
    print(f"all of them: {total_low / 3600:.1f} - {total_high / 3600:.1f} CPU-hours (the issue's limit: "
          f"{BUDGET_CPU_H:g})")
    fit, used = [], 0.0
    for name, _, high, _ in sorted(rows, key=lambda r: r[2]):  # cheapest first, at the 60-epoch cap
        if used + high <= BUDGET_CPU_H * 3600:
            fit.append(name)
            used += high
    print(f"within {BUDGET_CPU_H:g} CPU-hours even at the epoch cap: {', '.join(fit) or 'none'} "
          f"({used / 3600:.1f} CPU-hours)")


if __name__ == "__main__":
    main()
