"""What every experiment provides, and the registry that finds them.

An experiment is a plain function ``run(budget, seeds, progress) -> ExperimentResult``. Its result
holds named tables (pandas) and figures (matplotlib), which :meth:`ExperimentResult.save` writes as
CSV and PNG. Writing goes to a temporary folder first and is moved in place at the end, so a failed
run leaves nothing half-written in ``out``.
"""

from __future__ import annotations

import importlib
import pkgutil
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd


@dataclass
class ExperimentResult:
    """Tables and figures of one experiment run.

    Attributes:
        name: experiment name (``"ch01"``).
        budget: the budget it ran at.
        seeds: the seeds it ran over.
        tables: name → DataFrame; written as ``<name>.csv``.
        figures: name → matplotlib Figure; written as ``<name>.png``.
        extra: anything else a notebook wants (trained agents, raw histories); not written.
    """

    name: str
    budget: str
    seeds: list[int]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    def save(self, out: str | Path) -> list[Path]:
        """Write tables as CSV and figures as PNG into ``out`` (created if missing).

        Files are written into a temporary folder beside ``out`` and moved in only when all
        of them were written, so an error leaves ``out`` as it was.
        """
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        written: list[Path] = []
        with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.tmp") as tmp:
            tmp_path = Path(tmp)
            names = []
            for name, frame in self.tables.items():
                frame.to_csv(tmp_path / f"{name}.csv", index=False)
                names.append(f"{name}.csv")
            for name, fig in self.figures.items():
                fig.savefig(tmp_path / f"{name}.png", dpi=110, bbox_inches="tight")
                names.append(f"{name}.png")
            out.mkdir(parents=True, exist_ok=True)
            for n in names:
                shutil.move(str(tmp_path / n), out / n)
                written.append(out / n)
        return written


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes:
        name: what ``navlab run <name>`` takes.
        title: one line for ``navlab list``.
        run: ``run(budget: str, seeds: Sequence[int], progress: bool) -> ExperimentResult``.
        default_seeds: per budget, the seeds used when none are given
            (a function ``budget -> list[int]``).
        train: optional ``train(budget, seed, out_dir, progress) -> list[Path]`` that produces
            pretrained agents (``navlab train <name>``).
    """

    name: str
    title: str
    run: Callable[..., ExperimentResult]
    default_seeds: Callable[[str], list[int]]
    train: Callable[..., list[Path]] | None = None


def _discover() -> dict[str, Experiment]:
    import navlab.experiments as pkg

    found: dict[str, Experiment] = {}
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if not info.name.startswith("ch"):
            continue
        module = importlib.import_module(f"navlab.experiments.{info.name}")
        exp = getattr(module, "EXPERIMENT", None)
        if isinstance(exp, Experiment):
            found[exp.name] = exp
    return found


def available() -> dict[str, Experiment]:
    """All experiments, by name."""
    return _discover()


def get(name: str) -> Experiment:
    """The experiment called ``name``; a KeyError lists the known ones."""
    exps = available()
    if name not in exps:
        raise KeyError(f"unknown experiment {name!r}; known experiments: {', '.join(exps) or 'none'}")
    return exps[name]


def parse_seeds(text: str | Sequence[int] | None, budget: str, exp: Experiment) -> list[int]:
    """Seeds from ``"0,1,2"``, ``"0-9"`` or a sequence; ``None`` gives the experiment's defaults."""
    if text is None:
        return list(exp.default_seeds(budget))
    if not isinstance(text, str):
        return [int(s) for s in text]
    return parse_seed_list(text)


def parse_seed_list(text: str) -> list[int]:
    """Seeds from ``"0"``, ``"0,1,2"`` or ``"0-9"`` (ranges inclusive); a ValueError names bad input."""
    message = f"seeds must be non-negative integers like '0,1,2' or '0-9', got {text!r}"
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                lo, hi = part.split("-", 1)
                seeds += list(range(int(lo), int(hi) + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise ValueError(message) from None
    if not seeds or any(s < 0 for s in seeds):
        raise ValueError(message)
    return seeds
