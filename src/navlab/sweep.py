"""The resumable sweep engine every chapter uses: one result file per run, joblib or Ray.

A sweep is a list of :class:`SweepRun` (an id and JSON parameters) and one top-level function
``run_one(params) -> dict`` that trains/evaluates one run and returns a JSON-able payload. Each
finished run is written as ``<out>/<run_id>.json`` (temporary name, then rename), holding
``{"run_id", "params", "result", "seconds"}``; a rerun skips every run whose file exists, so an
interrupted sweep — a closed laptop, a session that ends — loses nothing finished.

Backends:

* ``joblib`` (default): local processes, one torch thread per worker;
* ``ray``: a Ray cluster (``pip install navlab[ray]``); ``address="auto"`` joins a running one,
  ``None`` starts a local instance.

An experiment offers a sweep through ``Experiment(sweep=Sweep(runs=..., run_one=...))`` and gets
``navlab sweep <chapter> --budget full --seeds 0-2 --n-jobs 2 [--backend ray --address auto]``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from navlab.fileio import atomic_write_json, ensure_writable_dir, to_jsonable

BACKENDS = ("joblib", "ray")


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: a file-name-safe id and its JSON parameters."""

    run_id: str
    params: Mapping[str, Any]

    def __post_init__(self) -> None:
        if not self.run_id or any(c in self.run_id for c in "/\\ \t\n"):
            raise ValueError(f"a sweep run id must be a non-empty file name without spaces, got {self.run_id!r}")


@dataclass(frozen=True)
class Sweep:
    """What an experiment hands the engine.

    Attributes:
        runs: ``runs(budget, seeds, options) -> list[SweepRun]``; ``options`` are the strings given
            as ``--set key=value`` on the command line (validated by the chapter).
        run_one: a top-level (picklable) function ``run_one(params) -> dict``.
        options: the ``--set`` keys the chapter understands, each with a one-line help.
        summarise: optional ``summarise(results) -> DataFrame`` over :func:`load_results`.
    """

    runs: Callable[[str, Sequence[int], Mapping[str, str]], list[SweepRun]]
    run_one: Callable[[Mapping[str, Any]], Mapping[str, Any]]
    options: Mapping[str, str] = field(default_factory=dict)
    summarise: Callable[[list[dict]], Any] | None = None


def result_path(out_dir: str | Path, run: SweepRun) -> Path:
    return Path(out_dir) / f"{run.run_id}.json"


def execute(run: SweepRun, run_one: Callable[[Mapping[str, Any]], Mapping[str, Any]], out_dir: str | Path) -> Path:
    """Run one sweep run and write its result file; skip when the file exists. Returns the file's path."""
    path = result_path(out_dir, run)
    if path.exists():
        return path
    try:
        import torch

        torch.set_num_threads(1)  # workers share the machine
    except ImportError:  # pragma: no cover
        pass
    t0 = time.perf_counter()
    result = run_one(dict(run.params))
    atomic_write_json(path, {
        "run_id": run.run_id,
        "params": to_jsonable(dict(run.params)),
        "result": to_jsonable(dict(result)),
        "seconds": time.perf_counter() - t0,
    })
    return path


def run_sweep(runs: Sequence[SweepRun], run_one: Callable[[Mapping[str, Any]], Mapping[str, Any]],
              out_dir: str | Path, *, backend: str = "joblib", n_jobs: int = 1, address: str | None = None,
              progress: bool = True, desc: str = "sweep") -> list[Path]:
    """Run every run whose result file is missing; return all result paths (in run order).

    Args:
        runs: the runs (ids must be unique).
        run_one: top-level function ``params -> dict``.
        out_dir: folder of result files (created).
        backend: ``"joblib"`` (local processes) or ``"ray"``.
        n_jobs: joblib workers (ray schedules on its cluster's CPUs).
        address: ray cluster address (``"auto"`` joins a running cluster; ``None`` starts a local one
            unless ray is already initialised).
    """
    from tqdm.auto import tqdm

    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be at least 1, got {n_jobs}")
    ids = [r.run_id for r in runs]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise ValueError(f"sweep run ids must be unique; repeated: {', '.join(dupes)}")
    out = ensure_writable_dir(out_dir)
    todo = [r for r in runs if not result_path(out, r).exists()]
    bar = tqdm(total=len(runs), initial=len(runs) - len(todo), desc=desc, disable=not progress)
    if backend == "joblib":
        if n_jobs == 1 or len(todo) <= 1:
            for r in todo:
                execute(r, run_one, out)
                bar.update(1)
        else:
            from joblib import Parallel, delayed

            for _ in Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
                    delayed(execute)(r, run_one, out) for r in todo):
                bar.update(1)
    else:
        try:
            import ray
        except ImportError as err:  # pragma: no cover - depends on the optional extra
            raise ImportError("the ray backend needs the optional extra: pip install 'navlab[ray]'") from err
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, ignore_reinit_error=True)
        remote = ray.remote(num_cpus=1)(execute)
        pending = [remote.remote(r, run_one, str(out.resolve())) for r in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            ray.get(done)
            bar.update(len(done))
    bar.close()
    return [result_path(out, r) for r in runs]


def load_results(out_dir: str | Path) -> list[dict]:
    """Every finished run in ``out_dir``: dicts with ``run_id, params, result, seconds``, sorted by id."""
    folder = Path(out_dir)
    if not folder.is_dir():
        return []
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def parse_options(pairs: Sequence[str], known: Mapping[str, str]) -> dict[str, str]:
    """``["agents=C_1_1,C_2_2", ...]`` → dict; unknown keys or missing ``=`` raise a ValueError naming them."""
    options: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise ValueError(f"sweep option {pair!r} must look like key=value")
        if key not in known:
            valid = ", ".join(known) or "none"
            raise ValueError(f"unknown sweep option {key!r}; this sweep takes: {valid}")
        options[key] = value
    return options
