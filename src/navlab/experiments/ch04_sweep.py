"""The ch04 sweep engine: the 3x3 reward grid x scenarios x seeds, one function per run.

Each run (:class:`RunSpec`) trains one PPO agent, evaluates it on the scenario's fixed evaluation
variations and writes **one result file** ``<out>/<run_id>.json`` (temporary name, then rename).
A rerun skips every run whose file exists, so an interrupted sweep loses nothing finished.

Backends:
* ``joblib`` (default): local processes, one torch thread per worker;
* ``ray``: a Ray cluster (``pip install navlab[ray]``); ``address="auto"`` joins a running one,
  ``None`` starts a local instance.

Command line::

    python -m navlab.experiments.ch04_sweep --budget quick --seeds 0-2 --out results/ch04_sweep
    python -m navlab.experiments.ch04_sweep --backend ray --address auto
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Sequence

BACKENDS = ("joblib", "ray")


@dataclass(frozen=True)
class RunSpec:
    """One training + evaluation run of the sweep."""

    agent: str  # "C_i_j" (Table 1)
    scenario: str  # "CA1" | "CA2" | "CA3"
    seed: int
    budget: str

    @property
    def run_id(self) -> str:
        return f"{self.scenario}_{self.agent}_s{self.seed}_{self.budget}"


def grid_specs(budget: str, seeds: Iterable[int], scenarios: Sequence[str] = ("CA1", "CA2", "CA3"),
               agents: Sequence[str] | None = None) -> list[RunSpec]:
    """All runs of the grid (Table 1 agents x scenarios x seeds)."""
    from navlab.budget import resolve_budget
    from navlab.envs.usv import grid_names, scenario_config

    budget = resolve_budget(budget)
    for s in scenarios:
        scenario_config(s)
    agents = list(agents) if agents is not None else grid_names()
    return [RunSpec(a, s, int(seed), budget) for s in scenarios for a in agents for seed in seeds]


def _write_json_atomic(path: Path, payload: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(payload, fh, indent=1, sort_keys=True)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def run_one(spec: RunSpec, out_dir: str | Path) -> Path:
    """Train and evaluate one run and write its result file; skip when the file exists.

    Returns the result file's path. Sets one torch thread (sweep workers share the machine).
    """
    import torch

    torch.set_num_threads(1)
    from navlab.experiments import ch04

    path = Path(out_dir) / f"{spec.run_id}.json"
    if path.exists():
        return path
    t0 = time.perf_counter()
    model = ch04.train_agent(spec.scenario, spec.agent, spec.seed, spec.budget)
    train_s = time.perf_counter() - t0
    episodes = ch04.evaluate(model, spec.scenario, ch04.reward_for(spec.agent),
                             n_episodes=ch04.CONFIG.eval_episodes(spec.budget))
    _write_json_atomic(path, {
        "spec": asdict(spec),
        "train_seconds": train_s,
        "episodes": episodes.to_dict(orient="list"),
    })
    return path


def load_results(out_dir: str | Path):
    """All finished runs in ``out_dir`` as one per-episode DataFrame (columns of :func:`ch04.evaluate`
    plus ``agent, scenario, seed, budget``)."""
    import pandas as pd

    frames = []
    for p in sorted(Path(out_dir).glob("*.json")):
        data = json.loads(p.read_text())
        frame = pd.DataFrame(data["episodes"])
        for k, v in data["spec"].items():
            frame[k] = v
        frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def run_sweep(specs: Sequence[RunSpec], out_dir: str | Path, backend: str = "joblib", n_jobs: int = 1,
              address: str | None = None, progress: bool = True) -> list[Path]:
    """Run every spec whose result file is missing; return all result paths (in spec order).

    Args:
        specs: the runs (see :func:`grid_specs`).
        out_dir: folder of result files.
        backend: ``"joblib"`` (local processes) or ``"ray"``.
        n_jobs: joblib workers (ignored by ray, which schedules on its cluster's CPUs).
        address: ray cluster address (``"auto"`` joins a running cluster; ``None`` starts a local
            instance unless ray is already initialised).
    """
    from tqdm.auto import tqdm

    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    todo = [s for s in specs if not (out / f"{s.run_id}.json").exists()]
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), desc="ch04 sweep", disable=not progress)
    if backend == "joblib":
        from joblib import Parallel, delayed

        if n_jobs == 1:
            for s in todo:
                run_one(s, out)
                bar.update(1)
        else:
            for _ in Parallel(n_jobs=n_jobs, return_as="generator_unordered")(delayed(run_one)(s, out) for s in todo):
                bar.update(1)
    else:
        try:
            import ray
        except ImportError as err:  # pragma: no cover - depends on the optional extra
            raise ImportError("the ray backend needs the optional extra: pip install 'navlab[ray]'") from err
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, ignore_reinit_error=True)
        remote = ray.remote(num_cpus=1)(run_one)
        pending = [remote.remote(s, str(out.resolve())) for s in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            ray.get(done)
            bar.update(len(done))
    bar.close()
    return [out / f"{s.run_id}.json" for s in specs]


def main(argv: Sequence[str] | None = None) -> int:
    from navlab.budget import BudgetError, resolve_budget
    from navlab.experiments.base import parse_seed_list

    p = argparse.ArgumentParser(prog="python -m navlab.experiments.ch04_sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--budget", default=None, help="smoke | quick | full (default: $NAVLAB_BUDGET or quick)")
    p.add_argument("--seeds", default="0", help="'0', '0,1,2' or '0-4'")
    p.add_argument("--scenarios", default="CA1,CA2,CA3")
    p.add_argument("--agents", default=None, help="comma-separated C_i_j names (default: the 3x3 grid)")
    p.add_argument("--out", default="results/ch04_sweep")
    p.add_argument("--backend", default="joblib", choices=BACKENDS)
    p.add_argument("--address", default=None, help="ray cluster address, e.g. 'auto' or 'ray://host:10001'")
    p.add_argument("--n-jobs", type=int, default=1, help="joblib worker processes")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    try:
        budget = resolve_budget(args.budget)
        seeds = parse_seed_list(args.seeds)
        agents = args.agents.split(",") if args.agents else None
        specs = grid_specs(budget, seeds, scenarios=args.scenarios.split(","), agents=agents)
    except (BudgetError, ValueError) as err:
        print(f"ch04_sweep: error: {err}", file=sys.stderr)
        return 2
    paths = run_sweep(specs, args.out, backend=args.backend, n_jobs=args.n_jobs, address=args.address,
                      progress=not args.no_progress)
    print(f"ch04_sweep: {len(paths)} result files in {args.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
