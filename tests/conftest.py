"""Shared test set-up: one torch thread (CI has 2 cores and runs 2 pytest workers), Agg backend."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

try:  # noqa: SIM105
    import torch  # noqa: E402

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(autouse=True)
def _isolated_user_agents(tmp_path_factory, monkeypatch):
    """Every test sees an empty user-trained agent folder: tests never read or write results/pretrained."""
    monkeypatch.setenv("NAVLAB_USER_PRETRAINED", str(tmp_path_factory.mktemp("user_pretrained")))
