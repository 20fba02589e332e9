"""ch05 vision: Table 2's CNNs, HOG features, the synthetic data set, augmentation and splits."""

from dataclasses import replace

import numpy as np
import pytest

from navlab import papers
from navlab.vision import cnn as V
from navlab.vision import hog as H
from navlab.vision.synthetic import IMAGE_SHAPE, augment, grouped_split, make_dataset, make_image, paper_split


@pytest.mark.parametrize("name", list(V.TABLE2))
def test_every_cnn_has_table2_parameter_count(name):
    spec = V.TABLE2[name]
    paper = papers.table("sampedro", "table2").set_index("cnn")
    assert V.count_parameters(V.build_cnn(spec)) == spec.paper_params == int(paper.loc[name, "params"])


def test_same_padding_would_not_match_table2():
    """The count check rejects a plausible wrong architecture (a 'same'-padded first conv)."""
    import torch.nn as nn

    spec = V.TABLE2["CNN5"]
    net = V.build_cnn(spec)
    net[0] = nn.Conv2d(1, 8, 5, padding=2)
    with pytest.raises(RuntimeError):
        import torch

        net(torch.zeros(1, 1, *IMAGE_SHAPE))


def test_cnn_forward_shapes():
    import torch

    for spec in V.TABLE2.values():
        out = V.build_cnn(spec)(torch.zeros(2, spec.channels, *IMAGE_SHAPE))
        assert out.shape == (2, 2)


def test_hog_has_1728_features_and_c_grid_is_the_papers():
    rng = np.random.default_rng(0)
    f = H.hog_features(np.stack([make_image(1, rng), make_image(0, rng)]))
    assert f.shape == (2, 1728)
    assert len(H.C_GRID_PAPER) == 31 and H.C_GRID_PAPER[0] == 1e-4 and H.C_GRID_PAPER[-1] == 100.0
    assert 3e-4 in H.C_GRID_PAPER and 9.0 in H.C_GRID_PAPER
    with pytest.raises(ValueError, match="56 × 72"):
        H.hog_features(np.zeros((1, 72, 56)))


def test_dataset_counts_follow_the_paper_at_full_scale_fractions():
    d = make_dataset(scale=0.04, seed=0)
    bucket_src, bg_src = round(875 * 0.04), round(2250 * 0.04)
    bucket_aug, bg_aug = round(375 * 0.04), round(550 * 0.04)
    assert (d.labels == 1).sum() == 12 * bucket_aug + (bucket_src - bucket_aug)
    assert (d.labels == 0).sum() == 6 * bg_aug + (bg_src - bg_aug)
    assert d.images.shape[1:] == IMAGE_SHAPE + (3,) and d.images.dtype == np.uint8
    assert len(np.unique(d.groups)) == bucket_src + bg_src


def test_augmentation_makes_12_and_6_siblings_with_flip_and_noise():
    rng = np.random.default_rng(1)
    img = make_image(1, rng)
    a = augment(img, rng, 1)
    assert len(a) == 12 and len(augment(make_image(0, rng), rng, 0)) == 6
    np.testing.assert_array_equal(a[4], a[0][:, ::-1])  # flipped crop
    diff = a[8].astype(float) - a[0].astype(float)
    assert 7 < diff.std() < 12  # Gaussian noise σ = 10 (clipped at 0/255)


def test_dataset_is_reproducible():
    a, b = make_dataset(0.01, seed=3), make_dataset(0.01, seed=3)
    np.testing.assert_array_equal(a.images, b.images)
    assert not np.array_equal(a.images, make_dataset(0.01, seed=4).images)


def test_paper_split_leaks_siblings_and_grouped_split_does_not():
    d = make_dataset(0.03, seed=0)
    rng = np.random.default_rng(0)
    tr, va, te = paper_split(len(d), rng)
    assert len(tr) + len(va) + len(te) == len(d)
    assert set(d.groups[tr]) & set(d.groups[te])  # the paper's way: siblings on both sides
    tr, va, te = grouped_split(d.groups, rng)
    assert len(tr) + len(va) + len(te) == len(d)
    assert not set(d.groups[tr]) & set(d.groups[te]) and not set(d.groups[tr]) & set(d.groups[va])
    assert 0.6 < len(tr) / len(d) < 0.8


def test_hog_linear_classifier_learns_easy_images():
    d = make_dataset(0.02, seed=0, difficulty="easy")
    f = H.hog_features(d.images)
    rng = np.random.default_rng(0)
    tr, va, te = grouped_split(d.groups, rng)
    model, c = H.fit_linear("L2R-LR", f[tr], d.labels[tr], c_grid=(0.1, 1.0), folds=3)
    assert c in (0.1, 1.0)
    assert (model.predict(f[te]) == d.labels[te]).mean() > 0.8
    assert model.intercept_ == 0  # Eq. 2 has no bias


def test_bad_inputs_are_named():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="difficulty"):
        make_image(1, rng, "extreme")
    with pytest.raises(ValueError, match="label"):
        make_image(2, rng)
    with pytest.raises(ValueError, match="model"):
        H.fit_linear("RBF-SVM", np.zeros((4, 2)), np.array([0, 1, 0, 1]))


def _unit(w):
    w = np.ravel(w)
    return w / np.linalg.norm(w)


def test_l_svm_on_liblinear_is_libsvms_model():
    """Full's L-SVM (LIBLINEAR's hinge-loss dual solver) against the paper's LIBSVM ``SVC(kernel="linear")`` on the
    same 351 images and C: the same separating direction (cosine > 0.999) and the same test predictions.
    LinearSVC's default squared hinge (another loss, a plausible slip) and L2R-LR (another model) are told apart by
    the direction at C = 0.01, where the margin is soft. Measured (22 Dec 2026): cosine 0.9998 / 1.0000 at C =
    0.01 / 1, squared hinge 0.9625, L2R-LR 0.9109. At C = 1e-4 LIBLINEAR's penalty on the bias shows (cosine
    0.889), but there both predict a single class (47.6 % accuracy), a C cross-validation never keeps."""
    d = make_dataset(0.05, seed=0, difficulty="medium")
    f = H.hog_features(d.images)
    tr, _, te = grouped_split(d.groups, np.random.default_rng(0))
    from sklearn.svm import LinearSVC

    for c in (0.01, 1.0):
        ref = H._estimator("L-SVM", c, "libsvm").fit(f[tr], d.labels[tr])
        fast = H._estimator("L-SVM", c, "liblinear").fit(f[tr], d.labels[tr])
        cos = float(_unit(ref.coef_) @ _unit(fast.coef_))
        agree = float((ref.predict(f[te]) == fast.predict(f[te])).mean())
        assert cos > 0.999 and agree > 0.97, (c, cos, agree)
    squared = LinearSVC(C=0.01, intercept_scaling=10.0, max_iter=20_000).fit(f[tr], d.labels[tr])
    lr = H._estimator("L2R-LR", 0.01).fit(f[tr], d.labels[tr])
    ref = H._estimator("L-SVM", 0.01, "libsvm").fit(f[tr], d.labels[tr])
    for other in (squared, lr):
        assert float(_unit(ref.coef_) @ _unit(other.coef_)) < 0.99, type(other).__name__
    with pytest.raises(ValueError, match="svm_solver"):
        H._estimator("L-SVM", 1.0, "sgd")
    with pytest.raises(ValueError, match="svm_solver"):
        from navlab.experiments.ch05_config import CONFIG

        replace(CONFIG.smoke, svm_solver="sgd")
