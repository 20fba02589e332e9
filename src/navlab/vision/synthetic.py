"""Synthetic bucket / background images for ch05's classifiers, the §5.2.1 augmentation and the splits.

The paper's data set (875 bucket and 2250 background photographs from the front camera, 56 × 72 ROIs)
is not public. We draw numpy images of the same size (height 56, width 72, RGB uint8):

* **bucket** — a cylinder seen obliquely from the front camera: a shaded body (rectangle with a
  horizontal cosine shading), an elliptical rim on top and an elliptical bottom edge, in a random
  saturated colour (red, blue, green, yellow, orange), on a background scene;
* **background** — floor and office-furniture-like scenes: tiled or wood-grain floors, boxes (table
  tops, drawers, chair legs), plain walls.

``difficulty`` sets how hard the two classes are to tell apart:

* ``"easy"`` — plain backgrounds, a large centred bucket, no distractors;
* ``"medium"`` (default) — textured backgrounds, bucket scale and position jitter, brightness
  changes, mild blur, coloured boxes in background scenes;
* ``"hard"`` — additionally partial occlusion and cropping of the bucket at the image edge, low
  contrast, motion blur, and background distractors that are coloured *cylinders without a rim*
  (a coloured rectangle with shading) or ellipses.

Augmentation (§5.2.1): four crops per image, each taken with a random offset from one of the four
corners and resized back; horizontal flips; Gaussian noise of σ = 10 grey levels. The paper turns
375 of 875 bucket images into 4 500 and 550 of 2 250 background images into 3 300, i.e. 12 and 6
images per source; we read that as ``crops + flipped crops + noisy crops`` (12) for buckets and
``crops + flip + noise`` (6) for backgrounds, and keep the untouched remainder (500 + 1 700), for
5 000 images per class at ``scale=1``.

Two splits: :func:`paper_split` (70/15/15 at random over the augmented set, as the paper does it,
so augmented siblings of one photograph land in train *and* test) and :func:`grouped_split`
(the same proportions by source image: no sibling crosses a split).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["IMAGE_SHAPE", "DIFFICULTIES", "Dataset", "make_image", "make_dataset", "augment", "paper_split",
           "grouped_split", "to_gray"]

IMAGE_SHAPE = (56, 72)  # height, width (Table 2's 56 × 72 input; 1 728 HOG features)
DIFFICULTIES = ("easy", "medium", "hard")
COLOURS = np.array([[200, 30, 30], [30, 60, 200], [30, 160, 60], [220, 200, 40], [230, 120, 30]], float)


def _check_difficulty(difficulty: str) -> str:
    if difficulty not in DIFFICULTIES:
        raise ValueError(f"difficulty must be one of {', '.join(DIFFICULTIES)}, got {difficulty!r}")
    return difficulty


def _background(rng: np.random.Generator, difficulty: str) -> np.ndarray:
    h, w = IMAGE_SHAPE
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    base = rng.uniform(60, 200, size=3)
    kind = 0 if difficulty == "easy" else rng.integers(0, 4)
    img = np.ones((h, w, 3)) * base
    if kind == 1:  # tiles
        s = rng.integers(8, 20)
        tiles = (((xx + rng.integers(s)) // s + (yy + rng.integers(s)) // s) % 2)[..., None]
        img = img * (0.8 + 0.3 * tiles)
    elif kind == 2:  # wood grain / carpet
        f = rng.uniform(0.2, 0.8)
        img = img * (0.85 + 0.15 * np.sin(f * yy + 3 * np.sin(0.05 * xx + rng.uniform(0, 6))))[..., None]
    elif kind == 3:  # floor / wall horizon
        y0 = rng.integers(10, h - 10)
        img[:y0] = rng.uniform(80, 220, size=3)
    if difficulty != "easy":  # furniture-like boxes
        for _ in range(rng.integers(0, 4)):
            y0, x0 = rng.integers(0, h), rng.integers(0, w)
            hh, ww = rng.integers(3, 25), rng.integers(3, 30)
            img[y0:y0 + hh, x0:x0 + ww] = rng.uniform(30, 230, size=3)
    return img


def _bucket(img: np.ndarray, rng: np.random.Generator, difficulty: str, rim: bool = True) -> np.ndarray:
    h, w = IMAGE_SHAPE
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    if difficulty == "easy":
        cx, cy, half_w = w / 2 + rng.uniform(-3, 3), h / 2 + rng.uniform(-3, 3), rng.uniform(16, 20)
    else:
        cx, cy, half_w = w / 2 + rng.uniform(-10, 10), h / 2 + rng.uniform(-8, 8), rng.uniform(10, 22)
        if difficulty == "hard" and rng.random() < 0.3:
            cx += rng.choice([-1, 1]) * rng.uniform(10, 20)  # cut by the image edge
    body_h = half_w * rng.uniform(1.0, 1.5)
    ell = half_w * rng.uniform(0.3, 0.5)  # rim ellipse half-height (oblique view)
    top, bottom = cy - body_h / 2, cy + body_h / 2
    colour = COLOURS[rng.integers(len(COLOURS))] * rng.uniform(0.7, 1.1)
    inside_x = np.abs(xx - cx) <= half_w * (1 - 0.08 * (yy - top) / max(body_h, 1))  # slight taper
    body = inside_x & (yy >= top) & (yy <= bottom)
    bottom_cap = ((xx - cx) / half_w) ** 2 + ((yy - bottom) / ell) ** 2 <= 1
    shade = 0.55 + 0.45 * np.cos(np.clip((xx - cx) / half_w, -1, 1) * np.pi / 2)
    mask = body | bottom_cap
    img[mask] = (colour * shade[..., None])[mask]
    if rim:
        top_ell = ((xx - cx) / half_w) ** 2 + ((yy - top) / ell) ** 2
        img[top_ell <= 1] = colour * 0.35  # dark inside of the bucket
        ring = (top_ell > 0.75) & (top_ell <= 1.25)
        img[ring] = np.minimum(colour * 1.3 + 30, 255)
    if difficulty == "hard" and rim and rng.random() < 0.3:  # occluder
        y0, x0 = rng.integers(0, h), rng.integers(0, w)
        img[y0:y0 + rng.integers(5, 20), x0:x0 + rng.integers(5, 25)] = rng.uniform(30, 230, size=3)
    return img


def _blur(img: np.ndarray, k: int, horizontal: bool = False) -> np.ndarray:
    if k <= 1:
        return img
    kernel = np.ones(k) / k
    out = img
    axes = (1,) if horizontal else (0, 1)
    for ax in axes:
        out = np.apply_along_axis(lambda m: np.convolve(m, kernel, mode="same"), ax, out)
    return out


def make_image(label: int, rng: np.random.Generator, difficulty: str = "medium") -> np.ndarray:
    """One (56, 72, 3) uint8 image: ``label`` 1 = bucket (class C1), 0 = background (class C2)."""
    _check_difficulty(difficulty)
    if label not in (0, 1):
        raise ValueError(f"label must be 1 (bucket) or 0 (background), got {label!r}")
    img = _background(rng, difficulty)
    if label == 1:
        img = _bucket(img, rng, difficulty)
    elif difficulty == "hard" and rng.random() < 0.4:
        img = _bucket(img, rng, "medium", rim=False)  # a coloured box that is not a bucket
    if difficulty != "easy":
        img = img * rng.uniform(0.7, 1.2)
        img = _blur(img, int(rng.integers(1, 3)))
        if difficulty == "hard":
            img = 128 + (img - 128) * rng.uniform(0.5, 1.0)
            if rng.random() < 0.3:
                img = _blur(img, int(rng.integers(3, 7)), horizontal=True)
    return np.clip(img, 0, 255).astype(np.uint8)


def to_gray(images: np.ndarray) -> np.ndarray:
    """(n, 56, 72, 3) uint8 → (n, 56, 72) float in [0, 255] (ITU-R 601 luma)."""
    return np.asarray(images, float) @ np.array([0.299, 0.587, 0.114])


def _resize(img: np.ndarray) -> np.ndarray:
    from skimage.transform import resize

    return np.clip(resize(img, IMAGE_SHAPE + (3,), order=1, preserve_range=True, anti_aliasing=False), 0, 255)


def augment(img: np.ndarray, rng: np.random.Generator, label: int, max_offset: float = 0.15) -> list[np.ndarray]:
    """§5.2.1 augmentation of one source image: 12 images for a bucket, 6 for a background (see module doc)."""
    h, w = IMAGE_SHAPE
    crops = []
    for corner in range(4):
        dy, dx = int(rng.integers(1, int(max_offset * h) + 1)), int(rng.integers(1, int(max_offset * w) + 1))
        top = corner in (0, 1)
        left = corner in (0, 2)
        sl_y = slice(0, h - dy) if top else slice(dy, h)
        sl_x = slice(0, w - dx) if left else slice(dx, w)
        crops.append(_resize(img[sl_y, sl_x].astype(float)))

    def noisy(x):
        return np.clip(x + rng.normal(0, 10.0, size=x.shape), 0, 255)

    if label == 1:
        out = crops + [c[:, ::-1] for c in crops] + [noisy(c) for c in crops]
    else:
        out = crops + [img[:, ::-1].astype(float), noisy(img.astype(float))]
    return [np.clip(o, 0, 255).astype(np.uint8) for o in out]


@dataclass
class Dataset:
    """Images with labels and the id of the source photograph each was made from.

    Attributes:
        images: (n, 56, 72, 3) uint8; labels: (n,) int, 1 bucket / 0 background;
        groups: (n,) source-image id (augmented siblings share it); augmented: (n,) bool.
    """

    images: np.ndarray
    labels: np.ndarray
    groups: np.ndarray
    augmented: np.ndarray

    def __len__(self) -> int:
        return len(self.labels)

    def subset(self, idx: np.ndarray) -> "Dataset":
        return Dataset(self.images[idx], self.labels[idx], self.groups[idx], self.augmented[idx])


def make_dataset(scale: float = 1.0, seed: int = 0, difficulty: str = "medium") -> Dataset:
    """The §5.2.1 data set at ``scale`` (1.0 = 875 + 2 250 sources, 10 000 images after augmentation).

    Of the bucket sources, 375/875 are augmented ×12; of the background sources, 550/2 250 ×6; the
    rest are kept as they are (the same fractions at any scale).
    """
    _check_difficulty(difficulty)
    if not 0 < scale <= 10:
        raise ValueError(f"scale must be in (0, 10], got {scale}")
    rng = np.random.default_rng(seed)
    plan = {1: (875, 375), 0: (2250, 550)}
    imgs, labels, groups, aug = [], [], [], []
    gid = 0
    for label, (n_src, n_aug) in plan.items():
        n_src_s, n_aug_s = max(2, round(n_src * scale)), max(1, round(n_aug * scale))
        for k in range(n_src_s):
            src = make_image(label, rng, difficulty)
            if k < n_aug_s:
                batch = augment(src, rng, label)
                imgs += batch
                aug += [True] * len(batch)
            else:
                batch = [src]
                imgs.append(src)
                aug.append(False)
            labels += [label] * len(batch)
            groups += [gid] * len(batch)
            gid += 1
    return Dataset(np.stack(imgs), np.array(labels), np.array(groups), np.array(aug))


def paper_split(n: int, rng: np.random.Generator, fractions=(0.70, 0.15, 0.15)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random 70/15/15 split of ``n`` augmented images (the paper's way: siblings leak across the split)."""
    perm = rng.permutation(n)
    a, b = int(round(fractions[0] * n)), int(round((fractions[0] + fractions[1]) * n))
    return perm[:a], perm[a:b], perm[b:]


def grouped_split(groups: np.ndarray, rng: np.random.Generator, fractions=(0.70, 0.15, 0.15)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same proportions drawn by source image: all siblings of a photograph fall in one split."""
    groups = np.asarray(groups)
    ids = rng.permutation(np.unique(groups))
    sizes = np.array([np.sum(groups == g) for g in ids])
    cum = np.cumsum(sizes) / sizes.sum()
    tr_ids = set(ids[cum <= fractions[0]])
    va_ids = set(ids[(cum > fractions[0]) & (cum <= fractions[0] + fractions[1])])
    where = np.array([0 if g in tr_ids else 1 if g in va_ids else 2 for g in groups])
    return np.flatnonzero(where == 0), np.flatnonzero(where == 1), np.flatnonzero(where == 2)
