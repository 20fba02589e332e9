"""The chapter contract: what every experiment provides, and the registry that finds them.

A chapter module ``navlab.experiments.chNN`` defines ``EXPERIMENT = Experiment(...)`` and is found
automatically by ``navlab list/run/train/sweep/report``; adding a chapter edits no shared module.

An experiment's ``run(budget, seeds, progress) -> ExperimentResult`` returns named tables (pandas),
figures (matplotlib) and, always, a ``claims`` table in the schema of :mod:`navlab.claims`.
:meth:`ExperimentResult.save` writes the tables as CSV, the figures as PNG, ``claims.csv`` and
``meta.json`` (budget, seeds, machine, run time). Writing goes to a temporary folder first and is
moved in place at the end, so a failed run leaves nothing half-written in ``out``.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from navlab.claims import validate_claims
from navlab.fileio import atomic_dir, atomic_write_json


@dataclass
class ExperimentResult:
    """Tables, figures and claims of one experiment run.

    Attributes:
        name: experiment name (``"ch01"``).
        budget: the budget it ran at.
        seeds: the seeds it ran over.
        tables: name → DataFrame; written as ``<name>.csv``.
        figures: name → matplotlib Figure; written as ``<name>.png``.
        claims: the paper's claims judged on this run (columns of :data:`navlab.claims.CLAIM_COLUMNS`);
            written as ``claims.csv``. Required: every chapter says what reproduces.
        extra: anything else a notebook wants (trained agents, raw histories); not written.
        seconds: wall-clock run time, filled in by :func:`run_experiment`.
    """

    name: str
    budget: str
    seeds: list[int]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    claims: pd.DataFrame | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.claims is not None:
            validate_claims(self.claims)
        if "claims" in self.tables:
            raise ValueError("'claims' is not a table name: pass the claims table as claims=")

    def meta(self) -> dict[str, Any]:
        """What ``meta.json`` records: budget, seeds, machine and run time."""
        return {
            "experiment": self.name,
            "budget": self.budget,
            "seeds": [int(s) for s in self.seeds],
            "seconds": self.seconds,
            "machine": machine_description(),
            "finished": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "tables": sorted(self.tables),
            "figures": sorted(self.figures),
        }

    def save(self, out: str | Path) -> list[Path]:
        """Write tables (CSV), figures (PNG), ``claims.csv`` and ``meta.json`` into ``out``.

        Files are written into a temporary folder beside ``out`` and moved in only when all of them
        were written, so an error leaves ``out`` as it was.

        Raises:
            ValueError: the result has no claims table.
            navlab.fileio.OutputPathError: ``out`` cannot be written (one clear sentence).
        """
        if self.claims is None:
            raise ValueError(f"experiment {self.name!r} returned no claims table; every run() must return one")
        out = Path(out)
        names: list[str] = []
        with atomic_dir(out) as tmp_path:
            for name, frame in self.tables.items():
                frame.to_csv(tmp_path / f"{name}.csv", index=False)
                names.append(f"{name}.csv")
            self.claims.to_csv(tmp_path / "claims.csv", index=False)
            names.append("claims.csv")
            for name, fig in self.figures.items():
                fig.savefig(tmp_path / f"{name}.png", dpi=110, bbox_inches="tight")
                names.append(f"{name}.png")
            atomic_write_json(tmp_path / "meta.json", self.meta())
            names.append("meta.json")
        return [out / n for n in names]


def machine_description() -> dict[str, Any]:
    """The machine a result was computed on (recorded in ``meta.json``, shown by the report)."""
    try:
        import torch

        torch_version, threads = torch.__version__, torch.get_num_threads()
    except ImportError:  # pragma: no cover
        torch_version, threads = None, None
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch_version,
        "torch_threads": threads,
    }


@dataclass(frozen=True)
class Experiment:
    """A registered experiment (one per chapter).

    Attributes:
        name: what ``navlab run <name>`` takes (``"ch01"``).
        title: one line for ``navlab list`` and the report.
        study: the folder of its paper tables, ``data/paper_tables/<study>/`` (holds ``citation.json``).
        run: ``run(budget: str, seeds: Sequence[int], progress: bool) -> ExperimentResult``.
        default_seeds: per budget, the seeds used when none are given (``budget -> list[int]``).
        train: optional ``train(budget, seeds, progress, command, ship=False, force=False) -> list[Path]``
            that produces pretrained agents through :mod:`navlab.pretrained` (``navlab train <name>``).
        sweep: optional :class:`navlab.sweep.Sweep` (``navlab sweep <name>``).
        key_figures: the figure names the report shows (all figures when empty).
        agent_quality: optional ``agent_quality(record, episodes) -> float``: the metric of a
            pretrained record's ``extra["quality_floor"]`` measured on the agent's own task
            (a test holds every shipped agent to its floor).
    """

    name: str
    title: str
    study: str
    run: Callable[..., ExperimentResult]
    default_seeds: Callable[[str], list[int]]
    train: Callable[..., list[Path]] | None = None
    sweep: Any = None
    key_figures: tuple[str, ...] = ()
    agent_quality: Callable[[Any, int], float] | None = None


def run_experiment(exp: Experiment, budget: str, seeds: Sequence[int], progress: bool = True,
                   **kwargs: Any) -> ExperimentResult:
    """Run ``exp``, time it, and check that it kept the contract (a claims table)."""
    t0 = time.perf_counter()
    result = exp.run(budget=budget, seeds=list(seeds), progress=progress, **kwargs)
    result.seconds = time.perf_counter() - t0
    if result.claims is None:
        raise ValueError(f"experiment {exp.name!r} returned no claims table; every run() must return one")
    return result


def _discover() -> dict[str, Experiment]:
    import navlab.experiments as pkg

    found: dict[str, Experiment] = {}
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        # chapter modules are named chNN exactly; helpers such as chNN_sweep are not experiments
        if not (len(info.name) == 4 and info.name.startswith("ch") and info.name[2:].isdigit()):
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
