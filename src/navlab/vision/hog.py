"""HOG features and the two linear classifiers of §4.3.2 (L2R-LR, L-SVM), C chosen by 5-fold CV.

HOG (scikit-image ``hog``) as the paper's: 56 × 72 window, 8 × 8 cells, 16 × 16 blocks (2 × 2
cells) moved by 8 px, 9 unsigned orientation bins of 20°, L2-Hys block normalisation (OpenCV's
``HOGDescriptor`` default) → (56/8 - 1) × (72/8 - 1) × 4 × 9 = 1 728 features, on the grey image.

* **L2R-LR** (Eq. 2, LIBLINEAR): ``LogisticRegression(penalty="l2", fit_intercept=False,
  solver="liblinear")`` — Eq. 2 has no bias term.
* **L-SVM** (Eq. 3 with the linear kernel of Eq. 5, LIBSVM): ``SVC(kernel="linear")``, with bias. At the
  paper's data size LIBSVM's kernel solver is far too slow (measured: 5 of the 31 C values of one cross-
  validation in ~31 CPU-minutes on 7 000 images, docs/ch05.md), so ``svm_solver="liblinear"`` fits the same
  hinge-loss linear SVM with LIBLINEAR's dual coordinate descent: ``LinearSVC(loss="hinge")``. One difference
  in the model: LIBLINEAR regularises the bias too (as a feature of value ``intercept_scaling`` = 10, which
  makes its penalty small); tests/test_vision.py compares the two on a small set.

C grid (§5.2.2): "from 10⁻⁴ to 10² with a step of 2 × 10^p, p from -4 to 1": in each decade
``10^p, 3·10^p, 5·10^p, 7·10^p, 9·10^p`` and finally 10² (31 values, :data:`C_GRID_PAPER`).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np

from navlab.vision.synthetic import IMAGE_SHAPE, to_gray

__all__ = ["HOG_PARAMS", "C_GRID_PAPER", "hog_features", "fit_linear", "LINEAR_MODELS", "SVM_SOLVERS", "time_per_image"]

HOG_PARAMS = dict(orientations=9, pixels_per_cell=(8, 8), cells_per_block=(2, 2), block_norm="L2-Hys",
                  transform_sqrt=False, feature_vector=True)
C_GRID_PAPER: tuple[float, ...] = tuple(sorted({round(m * 10.0 ** p, 12) for p in range(-4, 2) for m in (1, 3, 5, 7, 9)} | {100.0}))
LINEAR_MODELS = ("L2R-LR", "L-SVM")
#: L-SVM's solvers: the paper's LIBSVM (``SVC(kernel="linear")``) or LIBLINEAR (``LinearSVC(loss="hinge")``)
SVM_SOLVERS = ("libsvm", "liblinear")


def hog_features(images: np.ndarray) -> np.ndarray:
    """(n, 56, 72[, 3]) images → (n, 1728) HOG descriptors."""
    from skimage.feature import hog

    imgs = np.asarray(images)
    if imgs.ndim == 4:
        imgs = to_gray(imgs)
    if imgs.shape[1:] != IMAGE_SHAPE:
        raise ValueError(f"HOG expects 56 × 72 (height × width) windows, got {imgs.shape[1:]}")
    return np.stack([hog(im, **HOG_PARAMS) for im in imgs]).astype(np.float32)


def _estimator(name: str, c: float, svm_solver: str = "libsvm") -> Any:
    from sklearn.linear_model import LogisticRegression
    from sklearn.svm import SVC, LinearSVC

    if svm_solver not in SVM_SOLVERS:
        raise ValueError(f"svm_solver must be one of {SVM_SOLVERS}, got {svm_solver!r}")
    if name == "L2R-LR":
        return LogisticRegression(C=c, fit_intercept=False, solver="liblinear", max_iter=1000)
    if name == "L-SVM" and svm_solver == "libsvm":
        return SVC(C=c, kernel="linear")
    if name == "L-SVM":
        return LinearSVC(C=c, loss="hinge", dual=True, intercept_scaling=10.0, max_iter=20_000, random_state=0)
    raise ValueError(f"model must be one of {', '.join(LINEAR_MODELS)}, got {name!r}")


def fit_linear(name: str, x: np.ndarray, y: np.ndarray, c_grid: Sequence[float] = C_GRID_PAPER, folds: int = 5,
               seed: int = 0, svm_solver: str = "libsvm") -> tuple[Any, float]:
    """Choose C by ``folds``-fold stratified cross-validation (accuracy), refit on all of ``x``; returns (model, C).
    ``svm_solver`` picks L-SVM's solver (:data:`SVM_SOLVERS`; L2R-LR is LIBLINEAR's either way)."""
    from sklearn.model_selection import GridSearchCV, StratifiedKFold

    search = GridSearchCV(_estimator(name, 1.0, svm_solver), {"C": list(c_grid)},
                          cv=StratifiedKFold(folds, shuffle=True, random_state=seed), n_jobs=1, refit=True)
    search.fit(x, y)
    return search.best_estimator_, float(search.best_params_["C"])


def time_per_image(model: Any, images: np.ndarray, n: int = 128) -> float:
    """Mean ms per image over ``n`` images, one at a time: HOG extraction plus inference (Table 4's test time)."""
    imgs = images[:n]
    t0 = time.perf_counter()
    for im in imgs:
        model.predict(hog_features(im[None]))
    return 1000.0 * (time.perf_counter() - t0) / len(imgs)
