"""Repo-rooted paths. navlab is installed editable (``pip install -e .``), so the data that
ships with the kit lives beside the package, at ``<repo>/data``. ``$NAVLAB_DATA`` overrides it."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def data_dir() -> Path:
    """The kit's ``data/`` folder (maps, paper tables, pretrained agents)."""
    override = os.environ.get("NAVLAB_DATA")
    path = Path(override) if override else REPO_ROOT / "data"
    if not path.is_dir():
        raise FileNotFoundError(
            f"navlab data folder not found at {path}; install the kit editable from its repo "
            "(pip install -e .) or set NAVLAB_DATA"
        )
    return path


def data_path(*parts: str) -> Path:
    """A path inside ``data/``, e.g. ``data_path("maps", "cliff.txt")``."""
    return data_dir().joinpath(*parts)
