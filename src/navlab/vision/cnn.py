"""The eight CNNs of Table 2 (torch), their training (§5.2.2) and per-image timing.

Architecture (§4.3.2, §5.2.2): conv(k1, f1) → ReLU → max-pool 2 → dropout → conv(k2, f2) → ReLU →
max-pool 2 → dropout → dense 256 → ReLU → dropout → dense 2 (softmax). "Valid" convolutions and
flooring pools as in Keras, input 56 (height) × 72 (width) × channels: these give exactly Table 2's
parameter counts (a test checks all eight). Dropout rates are not given: 0.25 after each pool, 0.5
after the dense layer (the Keras examples of the time). Training: categorical cross-entropy with
Adam (lr 1e-3), mini-batches of 128, at most 60 epochs, early stopping on the validation loss with
patience 5 (the best epoch's weights are kept).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from navlab.vision.synthetic import IMAGE_SHAPE, to_gray

__all__ = ["CNNSpec", "TABLE2", "build_cnn", "count_parameters", "train_cnn", "predict", "time_per_image", "prepare"]


@dataclass(frozen=True)
class CNNSpec:
    """One row of Table 2: input channels, feature maps and filter sizes of the two conv layers."""

    name: str
    channels: int
    maps: tuple[int, int]
    kernels: tuple[int, int]
    paper_params: int


TABLE2: dict[str, CNNSpec] = {s.name: s for s in [
    CNNSpec("CNN1", 1, (32, 64), (3, 3), 3_165_314),
    CNNSpec("CNN2", 1, (32, 64), (5, 3), 3_165_826),
    CNNSpec("CNN3", 1, (32, 64), (5, 5), 2_756_226),
    CNNSpec("CNN4", 1, (16, 32), (5, 5), 1_365_698),
    CNNSpec("CNN5", 1, (8, 16), (5, 5), 680_034),
    CNNSpec("CNN6", 1, (4, 8), (5, 5), 339_602),
    CNNSpec("CNN7", 3, (32, 64), (3, 3), 3_165_890),
    CNNSpec("CNN8", 3, (32, 64), (5, 5), 2_757_826),
]}


def build_cnn(spec: CNNSpec):
    """The torch ``nn.Sequential`` of ``spec`` (outputs 2 logits; softmax is in the loss)."""
    from torch import nn

    h, w = IMAGE_SHAPE
    (f1, f2), (k1, k2) = spec.maps, spec.kernels
    h1, w1 = (h - k1 + 1) // 2, (w - k1 + 1) // 2
    h2, w2 = (h1 - k2 + 1) // 2, (w1 - k2 + 1) // 2
    return nn.Sequential(
        nn.Conv2d(spec.channels, f1, k1), nn.ReLU(), nn.MaxPool2d(2), nn.Dropout(0.25),
        nn.Conv2d(f1, f2, k2), nn.ReLU(), nn.MaxPool2d(2), nn.Dropout(0.25),
        nn.Flatten(), nn.Linear(f2 * h2 * w2, 256), nn.ReLU(), nn.Dropout(0.5), nn.Linear(256, 2),
    )


def count_parameters(model) -> int:
    return int(sum(p.numel() for p in model.parameters()))


def prepare(images: np.ndarray, channels: int) -> np.ndarray:
    """uint8 (n, 56, 72, 3) → float32 (n, C, 56, 72) in [0, 1] (grey for one channel)."""
    if channels == 1:
        return (to_gray(images)[:, None] / 255.0).astype(np.float32)
    return (np.asarray(images, np.float32).transpose(0, 3, 1, 2) / 255.0).astype(np.float32)


def train_cnn(spec: CNNSpec, x_train: np.ndarray, y_train: np.ndarray, x_val: np.ndarray, y_val: np.ndarray,
              seed: int = 0, max_epochs: int = 60, patience: int = 5, batch_size: int = 128,
              progress: Callable[[int, float], None] | None = None):
    """Train ``spec`` on prepared arrays (see :func:`prepare`); returns ``(model, history)``.

    ``history`` is a list of ``{"epoch", "train_loss", "val_loss", "seconds"}``; the returned model
    holds the weights of the epoch with the lowest validation loss.
    """
    import torch
    from torch import nn

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = build_cnn(spec)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    loss_fn = nn.CrossEntropyLoss()
    xt, yt = torch.as_tensor(x_train), torch.as_tensor(y_train, dtype=torch.long)
    xv, yv = torch.as_tensor(x_val), torch.as_tensor(y_val, dtype=torch.long)
    best, best_state, wait, history = np.inf, None, 0, []
    for epoch in range(1, max_epochs + 1):
        t0 = time.perf_counter()
        model.train()
        perm = rng.permutation(len(xt))
        total = 0.0
        for i in range(0, len(perm), batch_size):
            idx = torch.as_tensor(perm[i:i + batch_size])
            opt.zero_grad()
            loss = loss_fn(model(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        model.eval()
        with torch.no_grad():
            val = float(loss_fn(model(xv), yv))
        history.append({"epoch": epoch, "train_loss": total / len(xt), "val_loss": val,
                        "seconds": time.perf_counter() - t0})
        if progress is not None:
            progress(epoch, val)
        if val < best - 1e-6:
            best, best_state, wait = val, copy.deepcopy(model.state_dict()), 0
        else:
            wait += 1
            if wait >= patience:
                break
    if best_state is not None:
        model.load_state_dict(best_state)
    model.eval()
    return model, history


def predict(model, x: np.ndarray, batch: int = 512) -> np.ndarray:
    import torch

    out = []
    with torch.no_grad():
        for i in range(0, len(x), batch):
            out.append(model(torch.as_tensor(x[i:i + batch])).argmax(1).numpy())
    return np.concatenate(out) if out else np.zeros(0, int)


def time_per_image(model, images: np.ndarray, channels: int, n: int = 128) -> float:
    """Mean ms per image over ``n`` images one at a time (preparation + forward), Table 4's test time."""
    import torch

    imgs = images[:n]
    with torch.no_grad():
        t0 = time.perf_counter()
        for im in imgs:
            model(torch.as_tensor(prepare(im[None], channels)))
    return 1000.0 * (time.perf_counter() - t0) / len(imgs)
