"""``socnav bench francis2023`` and ``socnav bench suite DIR``: the Francis et al. 2023
scenario matrix (robot_sf's 25 scenarios, ``../shared/data/benchmarks/francis2023``), or any
folder of such scenario files, for any registered planners as the robot.

Prints a table per scenario and planner (success, collisions with people and with walls,
time-outs, SPL, time, minimum distance, space compliance) and the suite's means, and writes
``results.json`` and a figure per scenario with the robot's paths into ``--out``. Scenarios
this installation cannot run (interior walls before the workspace has them) are listed as
not run, with the reason.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from socnav.argtypes import positive_float
from socnav.bench_options import add_run_options, planner_spec
from socnav.written import print_written

#: Where the benchmarks write by default (relative to the working directory).
DEFAULT_OUT = {"francis2023": Path("var/bench-francis2023"), "suite": Path("var/bench-suite")}



def _seeds(text: str) -> list[int]:
    """``--seeds``: ``"201"`` or ``"201,202,203"``: at most 100 integers >= 0."""
    parts = [part.strip() for part in text.split(",")]
    if not text.strip() or len(parts) > 100 or not all(p.isdigit() and len(p) < 19 for p in parts):
        raise argparse.ArgumentTypeError(f"expected seeds such as 201 or 201,202 (integers >= 0),"
                                         f" got {text[:40]!r}")
    return [int(p) for p in parts]


def _options(parser: argparse.ArgumentParser, name: str) -> None:
    parser.add_argument("--seeds", type=_seeds, default=None, metavar="S[,S...]",
                        help="seeds for every scenario (default: each file's own three)")
    parser.add_argument("--planner", type=planner_spec, action="append", default=None,
                        metavar="LABEL=NAME[:key=value,...]", dest="planners",
                        help="a robot planner, repeatable, replacing the default set (SM, SCN, "
                             "TANP, SF, ORCA, STRAIGHT and the wall variants SM/SCN "
                             "walls=disc, ORCA/SF route=roadmap); e.g. --planner "
                             "ORCA=orca:time_horizon=3")
    parser.add_argument("--quick", action="store_true", help="the first seed of each scenario")
    seen = parser.add_mutually_exclusive_group()
    seen.add_argument("--invisible", action="store_true",
                      help="the pedestrians do not react to the robot (default: they do, "
                           "as robot_sf's)")
    seen.add_argument("--both", action="store_true",
                      help="run every planner with the robot visible and invisible (a row "
                           "each; results.json keyed by visibility)")
    parser.add_argument("--budget", type=positive_float, default=None, metavar="SECONDS",
                        help="planner CPU time per episode before it is aborted and left "
                             "out of the scores (default 20)")
    add_run_options(parser, DEFAULT_OUT[name])


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``francis2023`` and ``suite`` under ``socnav bench``."""
    francis = subparsers.add_parser(
        "francis2023", help="the Francis et al. 2023 scenario matrix (25 scenarios), any planners",
        description="Run robot_sf's 25 Francis et al. 2023 scenarios x their seeds for each "
                    "planner; print the tables and write results.json and the figures.")
    _options(francis, "francis2023")
    francis.set_defaults(func=handle, folder=None, suite="francis2023")
    suite = subparsers.add_parser(
        "suite", help="any folder of Francis-style scenario files, any planners",
        description="Run every scenario file (*.json but index.json) of DIR for each planner.")
    suite.add_argument("folder", type=Path, metavar="DIR", help="a folder of scenario files")
    _options(suite, "suite")
    suite.set_defaults(func=handle, suite=None)


def handle(args: argparse.Namespace) -> int:
    """Run the suite, print the tables and the files written; 0, or 2 for bad arguments."""
    from studies.benchmarks.crowdnav import BenchmarkError
    from studies.benchmarks.francis import DEFAULT_PLANNERS, FRANCIS_DIR, run_francis
    from studies.benchmarks.francis_episode import BUDGET_S
    from studies.benchmarks.francis_both import format_both, run_francis_both
    from studies.benchmarks.francis_report import format_table

    folder = args.folder if args.folder is not None else FRANCIS_DIR
    name = args.suite or f"suite {folder}"
    command = "francis2023" if args.suite else "suite"
    options = dict(planners=args.planners or DEFAULT_PLANNERS, seeds=args.seeds,
                   quick=args.quick, workers=args.workers, out=args.out,
                   progress=not args.no_progress, suite=name, budget=args.budget or BUDGET_S)
    try:
        if args.both:
            both = run_francis_both(folder, **options)
            text, files = format_both(both), both.files
        else:
            results = run_francis(folder, robot_visible=not args.invisible, **options)
            text, files = format_table(results), results.files
    except BenchmarkError as error:
        print(f"socnav bench {command}: error: {error}", file=sys.stderr)
        return 2
    print(text)
    print_written(files)
    return 0
