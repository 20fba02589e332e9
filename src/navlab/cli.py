"""``navlab`` command line (also ``python -m navlab``): list, run, train, sweep and report.

    navlab list
    navlab run ch01 --budget quick --seed 0-9 --out results/ch01/quick
    navlab train ch03 --budget quick --seed 0-2            # into results/pretrained/ch03 (yours)
    navlab train ch03 --budget quick --seed 0-2 --ship     # into data/pretrained/ch03 (the kit's)
    navlab sweep ch04 --budget full --seeds 0-2 --n-jobs 2 [--backend ray --address auto] [--set key=value]
    navlab report --budget smoke --out results/report
    navlab report --budget full --no-train --out docs/report   # shipped agents only (make report)
    navlab course build --out course/_build
    navlab course release --out ../navlab-student       # the tree a class clones (no masters, no solutions)

Errors (unknown experiment, unknown budget, bad seeds, an output path that cannot be written)
exit with status 2 and one clear line.
"""

from __future__ import annotations

import argparse
import inspect
import shlex
import sys
from pathlib import Path
from typing import Sequence

from navlab.budget import BUDGETS, BudgetError, resolve_budget
from navlab.experiments.base import Experiment, available, get, parse_seed_list, parse_seeds, run_experiment
from navlab.fileio import OutputPathError, ensure_writable_dir
from navlab.pretrained import PretrainedBudgetError


def default_out(exp_name: str, budget: str) -> Path:
    """Where ``navlab run`` writes by default, and where ``navlab report`` looks: ``results/<name>/<budget>``."""
    return Path("results") / exp_name / budget


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="navlab", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the experiments")
    budget_help = f"one of {', '.join(BUDGETS)} (default: $NAVLAB_BUDGET or quick)"
    for name, help_ in (("run", "run an experiment, write its CSV tables, PNG figures and claims.csv"),
                        ("train", "train an experiment's pretrained agents")):
        s = sub.add_parser(name, help=help_)
        s.add_argument("experiment", help="experiment name, see `navlab list`")
        s.add_argument("--budget", default=None, help=budget_help)
        s.add_argument("--seed", "--seeds", dest="seeds", default=None,
                       help="seeds: '0', '0,1,2' or '0-9' (default: the experiment's own)")
        s.add_argument("--no-progress", action="store_true", help="hide progress bars")
        if name == "run":
            s.add_argument("--out", default=None, help="output folder (default: results/<experiment>/<budget>)")
            s.add_argument("--n-jobs", type=int, default=None,
                           help="worker processes, for experiments that support them (ch04)")
        else:
            s.add_argument("--ship", action="store_true",
                           help="write into the kit's shipped agents, data/pretrained/<experiment>/ "
                                "(default: your own folder, results/pretrained/<experiment>/)")
            s.add_argument("--force", action="store_true",
                           help="allow replacing an agent trained at a larger budget")
            s.add_argument("--set", dest="options", action="append", default=[], metavar="KEY=VALUE",
                           help="a chapter-specific training option (repeatable), e.g. ch02's observation=rgb")
    sw = sub.add_parser("sweep", help="run an experiment's resumable sweep (one result file per run)")
    sw.add_argument("experiment", help="an experiment with a sweep (see `navlab list`: marked [sweep])")
    sw.add_argument("--budget", default=None, help=budget_help)
    sw.add_argument("--seed", "--seeds", dest="seeds", default="0", help="'0', '0,1,2' or '0-4'")
    sw.add_argument("--out", default=None, help="folder of result files (default: results/<experiment>_sweep/<budget>)")
    sw.add_argument("--backend", default="joblib", choices=("joblib", "ray"))
    sw.add_argument("--address", default=None, help="ray cluster address, e.g. 'auto' or 'ray://host:10001'")
    sw.add_argument("--n-jobs", type=int, default=1, help="joblib worker processes")
    sw.add_argument("--set", dest="options", action="append", default=[], metavar="KEY=VALUE",
                    help="a chapter-specific sweep option (repeatable); `navlab list` shows them")
    sw.add_argument("--no-progress", action="store_true")
    rp = sub.add_parser("report", help="one HTML + Markdown page: what reproduces, chapter by chapter")
    rp.add_argument("--budget", default=None, help=budget_help)
    rp.add_argument("--out", default="results/report", help="output folder (default: results/report)")
    rp.add_argument("--results", default="results", help="where run results are reused from (default: results)")
    rp.add_argument("--only", default=None, help="comma-separated chapters (default: all registered)")
    rp.add_argument("--no-train", action="store_true",
                    help="fly the kit's shipped agents only; a chapter that would have to train is marked "
                         "'not run at <budget>' (what docs/report/ is built with: make report)")
    rp.add_argument("--no-progress", action="store_true")
    nb = sub.add_parser("notebook", help="run a notebook headless at a budget and write the executed copy "
                        "(nbclient with the kit's fix for a widget hang, navlab.nbexec)")
    nb.add_argument("notebook", help="the notebook, e.g. notebooks/01_q_learning_vs_sarsa.ipynb")
    nb.add_argument("--out", required=True, help="where the executed copy goes (never the notebook itself)")
    nb.add_argument("--budget", default=None, help=budget_help)
    nb.add_argument("--cell-timeout", type=int, default=None, help="seconds per cell (default: none)")
    co = sub.add_parser("course", help="build, grade or check the course's assignments, or write the student release "
                        "(needs navlab[course])",
                        description="Passed on to `python -m navlab.course`: build [names] [--out DIR], "
                                    "grade SUBMISSION --assignment NAME, check NAME, release --out DIR.")
    co.add_argument("rest", nargs=argparse.REMAINDER, help="build | grade | check | release and their options")
    return p


def _error(msg: str) -> int:
    print(f"navlab: error: {msg}", file=sys.stderr)
    return 2


def _list() -> int:
    for name, exp in available().items():
        marks = "".join(f"  [{m}]" for m, on in (("train", exp.train), ("sweep", exp.sweep)) if on)
        print(f"{name}  {exp.title}{marks}")
        if exp.sweep is not None and exp.sweep.options:
            for key, help_ in exp.sweep.options.items():
                print(f"      --set {key}=...  {help_}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            return _list()
        if args.command == "course":
            from navlab.course import main as course_main

            return int(course_main(list(args.rest)) or 0)
        if args.command == "report":
            return _report(args)
        if args.command == "notebook":
            return _notebook(args)
        exp = get(args.experiment)
        budget = resolve_budget(args.budget)
        if args.command == "sweep":
            return _sweep(exp, budget, args)
        seeds = parse_seeds(args.seeds, budget, exp)
        if args.command == "run":
            return _run(exp, budget, seeds, args)
        return _train(exp, budget, seeds, args, argv)
    except (KeyError, BudgetError, ValueError, OutputPathError, PretrainedBudgetError) as err:
        return _error(err.args[0] if isinstance(err, KeyError) else str(err))


def _notebook(args: argparse.Namespace) -> int:
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    from navlab.nbexec import execute_notebook

    budget = resolve_budget(args.budget)  # $NAVLAB_BUDGET or quick, as every other command
    print(f"navlab: running {args.notebook} at budget {budget!r}")
    try:
        out = execute_notebook(args.notebook, args.out, budget=budget, cell_timeout=args.cell_timeout)
    except (CellExecutionError, CellTimeoutError) as err:
        return _error(f"a cell of {args.notebook} failed; nothing written\n{err}")
    print(f"wrote {out}")
    return 0


def _run(exp: Experiment, budget: str, seeds: list[int], args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else default_out(exp.name, budget)
    ensure_writable_dir(out)  # a bad --out fails before any training, in one line
    kwargs = {}
    if args.n_jobs is not None:
        if "n_jobs" not in inspect.signature(exp.run).parameters:
            return _error(f"experiment {exp.name!r} does not take --n-jobs")
        kwargs["n_jobs"] = args.n_jobs
    print(f"navlab: running {exp.name} at budget {budget!r} over seeds {seeds}")
    result = run_experiment(exp, budget, seeds, progress=not args.no_progress, **kwargs)
    for path in result.save(out):
        print(f"wrote {path}")
    print(f"navlab: {exp.name} took {result.seconds:.1f} s")
    return 0


def _train(exp: Experiment, budget: str, seeds: list[int], args: argparse.Namespace,
           argv: Sequence[str] | None) -> int:
    if exp.train is None:
        return _error(f"experiment {exp.name!r} has no pretrained agents to train")
    command = "navlab " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    where = "data/pretrained" if args.ship else "results/pretrained"
    print(f"navlab: training {exp.name} at budget {budget!r}, seeds {seeds}, into {where}/{exp.name}")
    kwargs = {}
    if args.options:
        bad = [o for o in args.options if "=" not in o]
        if bad:
            return _error(f"--set takes KEY=VALUE, got {bad[0]!r}")
        if "options" not in inspect.signature(exp.train).parameters:
            return _error(f"experiment {exp.name!r} takes no --set options for training")
        kwargs["options"] = dict(o.split("=", 1) for o in args.options)
    try:
        paths = exp.train(budget=budget, seeds=seeds, progress=not args.no_progress, command=command,
                          ship=args.ship, force=args.force, **kwargs)
    except ValueError as err:
        return _error(str(err))
    for path in paths:
        print(f"wrote {path}")
    return 0


def _sweep(exp: Experiment, budget: str, args: argparse.Namespace) -> int:
    from navlab.sweep import parse_options, run_sweep

    if exp.sweep is None:
        return _error(f"experiment {exp.name!r} has no sweep")
    seeds = parse_seed_list(args.seeds)
    options = parse_options(args.options, exp.sweep.options)
    runs = exp.sweep.runs(budget, seeds, options)
    out = Path(args.out) if args.out else Path("results") / f"{exp.name}_sweep" / budget
    ensure_writable_dir(out)
    paths = run_sweep(runs, exp.sweep.run_one, out, backend=args.backend, n_jobs=args.n_jobs,
                      address=args.address, progress=not args.no_progress, desc=f"{exp.name} sweep")
    print(f"navlab: {len(paths)} result files in {out}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from navlab.report import build_report

    budget = resolve_budget(args.budget)
    only = [s.strip() for s in args.only.split(",")] if args.only else None
    if only:
        for name in only:
            get(name)
    ensure_writable_dir(args.out)
    paths = build_report(budget=budget, out=args.out, results=args.results, only=only,
                         progress=not args.no_progress, train=not args.no_train)
    for path in paths:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
