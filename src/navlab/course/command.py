"""``python -m navlab.course`` (and ``navlab course``): build, grade or leak-check the assignments, and write the
student release."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from navlab.course.leaks import check_student_copy
from navlab.course.otter_tools import (
    BUILD_DIR,
    CourseError,
    build_assignments,
    grade,
    list_assignments,
    locate_build,
)

DESCRIPTION = "The course: build and grade the autograded assignments, and check their student copies."


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 leaks found, 2 an error, printed in one line)."""
    p = argparse.ArgumentParser(prog="python -m navlab.course", description=DESCRIPTION)
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="otter assign every assignment (or the named ones)")
    b.add_argument("names", nargs="*", help=f"assignments (default: all of {', '.join(list_assignments())})")
    b.add_argument("--out", default=str(BUILD_DIR), help="build folder (default course/_build)")
    b.add_argument("--run-tests", action="store_true", help="also let otter assign run the tests on the solution")
    g = sub.add_parser("grade", help="grade one submission offline with otter run")
    g.add_argument("submission")
    g.add_argument("--assignment", required=True)
    g.add_argument("--build", default=str(BUILD_DIR))
    g.add_argument("--out", default=".", help="where results.json goes (default: here)")
    c = sub.add_parser("check", help="check that a built student copy leaks no hidden test or solution")
    c.add_argument("name")
    c.add_argument("--build", default=str(BUILD_DIR))
    r = sub.add_parser("release", help="write the student release: the tree a class clones (no masters, hidden "
                       "tests or solutions), leak-checked")
    r.add_argument("--out", required=True, help="a new or empty folder")
    r.add_argument("--build", default=None, help="use assignments already built there (default: build afresh)")
    s = sub.add_parser("solutions", help="build the chapter notebooks' worked solutions and leak-check notebooks/")
    s.add_argument("--out", default=str(BUILD_DIR / "solutions"), help="folder (default course/_build/solutions)")
    sub.add_parser("cache", help="evaluate the pretrained agents the assignments read (A2's grid) into chapter 04's "
                   "shipped evaluation cache")
    args = p.parse_args(argv)
    try:
        if args.command == "build":
            build_assignments(args.out, args.names, run_tests=args.run_tests)
            return 0
        if args.command == "grade":
            built = locate_build(args.assignment, args.build)
            report = grade(args.submission, built.autograder, out_dir=args.out)
            print(report.summary())
            print(f"graded in {report.seconds:.1f} s; results.json in {Path(args.out).resolve()}")
            return 0
        if args.command == "cache":
            from navlab.course.a2_reward_design import fill_evaluation_cache

            print(f"{len(fill_evaluation_cache())} evaluations cached")
            return 0
        if args.command == "release":
            from navlab.course.release import release

            print(release(args.out, build=args.build).summary())
            return 0
        if args.command == "solutions":
            from navlab.course.solutions import build_all

            paths, leaks = build_all(args.out)
            for path in paths:
                print(f"wrote {path}")
            for line in leaks:
                print(line)
            return 1 if leaks else 0
        problems = check_student_copy(locate_build(args.name, args.build))
        for line in problems:
            print(line)
        print("clean" if not problems else f"{len(problems)} leak(s)")
        return 1 if problems else 0
    except CourseError as err:
        print(f"navlab.course: error: {err}", file=sys.stderr)
        return 2
