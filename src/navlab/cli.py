"""``navlab`` command line: list, run and train experiments headless.

    navlab list
    navlab run ch01 --budget quick --seed 0-9 --out results/ch01
    navlab train ch03 --budget quick --seed 0
    navlab sweep ch04 --budget quick --seeds 0-2 --backend ray --address auto
    navlab course build --out course/_build

Errors (unknown experiment, unknown budget, bad seeds) exit with status 2 and one clear line.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import shlex
import sys
from pathlib import Path
from typing import Sequence

from navlab.budget import BUDGETS, BudgetError, resolve_budget
from navlab.experiments.base import available, get, parse_seeds


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="navlab", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the experiments")
    for name, help_ in (("run", "run an experiment, write its CSV tables and PNG figures"),
                        ("train", "train an experiment's pretrained agents")):
        s = sub.add_parser(name, help=help_)
        s.add_argument("experiment", help="experiment name, see `navlab list`")
        s.add_argument("--budget", default=None,
                       help=f"one of {', '.join(BUDGETS)} (default: $NAVLAB_BUDGET or quick)")
        s.add_argument("--seed", "--seeds", dest="seeds", default=None,
                       help="seeds: '0', '0,1,2' or '0-9' (default: the experiment's own)")
        s.add_argument("--out", default=None, help="output folder")
        s.add_argument("--no-progress", action="store_true", help="hide progress bars")
        if name == "run":
            s.add_argument("--n-jobs", type=int, default=None,
                           help="worker processes, for experiments that support them (ch04)")
    sw = sub.add_parser("sweep", help="run an experiment's resumable sweep (one result file per run)",
                        description="Options after the experiment name go to its sweep module, e.g. "
                                    "--budget full --seeds 0-2 --backend ray --address auto --n-jobs 2 "
                                    "(see `navlab sweep ch04 --help`).")
    sw.add_argument("experiment", help="an experiment with a sweep module (ch04)")
    sw.add_argument("rest", nargs=argparse.REMAINDER, help="passed on to the sweep")
    co = sub.add_parser("course", help="build, grade or check the course's assignments (needs navlab[course])",
                        description="Passed on to `python -m navlab.course`: build [names] [--out DIR], "
                                    "grade SUBMISSION --assignment NAME, check NAME.")
    co.add_argument("rest", nargs=argparse.REMAINDER, help="build | grade | check and their options")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for name, exp in available().items():
                extra = "  [train]" if exp.train else ""
                print(f"{name}  {exp.title}{extra}")
            return 0
        if args.command == "sweep":
            return _sweep(args.experiment, args.rest)
        if args.command == "course":
            from navlab.course import main as course_main

            return int(course_main(list(args.rest)) or 0)
        exp = get(args.experiment)
        budget = resolve_budget(args.budget)
        seeds = parse_seeds(args.seeds, budget, exp)
    except (KeyError, BudgetError, ValueError) as err:
        msg = err.args[0] if isinstance(err, KeyError) else str(err)
        print(f"navlab: error: {msg}", file=sys.stderr)
        return 2
    progress = not args.no_progress
    if args.command == "run":
        out = Path(args.out or f"results/{exp.name}")
        print(f"navlab: running {exp.name} at budget {budget!r} over seeds {seeds}")
        kwargs = {}
        if args.n_jobs is not None:
            if "n_jobs" not in inspect.signature(exp.run).parameters:
                print(f"navlab: error: experiment {exp.name!r} does not take --n-jobs", file=sys.stderr)
                return 2
            kwargs["n_jobs"] = args.n_jobs
        result = exp.run(budget=budget, seeds=seeds, progress=progress, **kwargs)
        for path in result.save(out):
            print(f"wrote {path}")
        return 0
    # train
    if exp.train is None:
        print(f"navlab: error: experiment {exp.name!r} has no pretrained agents to train", file=sys.stderr)
        return 2
    command = "navlab " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    out_dir = Path(args.out) if args.out else None
    print(f"navlab: training {exp.name} at budget {budget!r}, seeds {seeds}")
    for path in exp.train(budget=budget, seeds=seeds, out_dir=out_dir, progress=progress, command=command):
        print(f"wrote {path}")
    return 0


def _sweep(experiment: str, rest: Sequence[str]) -> int:
    """Hand over to ``navlab.experiments.<experiment>_sweep.main(rest)``."""
    get(experiment)  # a clear error for an unknown experiment
    try:
        module = importlib.import_module(f"navlab.experiments.{experiment}_sweep")
    except ModuleNotFoundError:
        raise KeyError(f"experiment {experiment!r} has no sweep") from None
    return int(module.main(list(rest)) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
