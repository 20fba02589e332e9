"""Shared test set-up: one torch thread (CI has 2 cores and runs 2 pytest workers), Agg backend."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# One OpenMP/BLAS thread in every process the tests start too (notebook kernels of nbmake and otter, the browser
# tests' Jupyter servers, joblib and Ray workers), unless the caller sets a count (the CI matrix runs
# OMP_NUM_THREADS=2 as the other float path). Two pytest workers with two threads each oversubscribe the 2 cores,
# and then torch's OpenMP barriers wait for a descheduled thread: on the loaded 2-core box a forward pass of
# a 40-64-64-3 MLP took 15-20 ms with two threads and 0.6-0.9 ms with one (tests/conftest.py's only reason to
# set it; the kit's own training entry points set one torch thread themselves).
os.environ.setdefault("OMP_NUM_THREADS", "1")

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
