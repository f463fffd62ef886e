"""``socnav bench crowdnav``: CrowdNav's circle-crossing test (Chen et al. 2019) for any
registered planners as the robot.

Runs CrowdNav's test cases (500 as published; ``--quick``: 50) for every ``--planner``, the
robot invisible to the humans (CrowdNav's published setting), ``--visible`` or ``--both``;
prints the table (success, collision and time-out rates, navigation time, discomfort frequency
and mean gap in discomfort) beside the published ORCA lines, and writes ``results.json`` into
``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from socnav.argtypes import int_in
from socnav.bench_options import add_run_options, planner_spec
from socnav.written import print_written

#: Where the benchmark writes by default (relative to the working directory).
DEFAULT_OUT = Path("var/bench-crowdnav")



def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``crowdnav`` under ``socnav bench``."""
    parser = subparsers.add_parser(
        "crowdnav", help="CrowdNav's circle crossing: 500 cases, 5 ORCA humans, any planners",
        description="Run CrowdNav's circle-crossing test cases (Chen et al. 2019) with each "
                    "planner as the robot; print the table beside the published ORCA lines "
                    "and write results.json.")
    parser.add_argument("--planner", type=planner_spec, action="append", default=None,
                        metavar="LABEL=NAME[:key=value,...]", dest="planners",
                        help="a robot planner, repeatable (default: STRAIGHT=straight, ORCA "
                             "with CrowdNav's robot settings, SF=sf, SM=sm); e.g. "
                             "--planner SCN=scn, --planner ORCA=orca")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--cases", type=int_in(1, 1000), default=None, metavar="N",
                      help="test cases 0..N-1 (default 500, as CrowdNav; at most 1000)")
    size.add_argument("--quick", action="store_true", help="50 cases: a smoke run")
    seen = parser.add_mutually_exclusive_group()
    seen.add_argument("--visible", action="store_true",
                      help="the humans see the robot (an agent in their ORCA simulators)")
    seen.add_argument("--both", action="store_true",
                      help="run every planner with the robot invisible and visible")
    add_run_options(parser, DEFAULT_OUT)
    parser.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    """Run the benchmark, print the table and the file written; returns 0 (2 for bad
    planners)."""
    from studies.benchmarks.crowdnav import (DEFAULT_PLANNERS, QUICK_CASES, BenchmarkError,
                                             run_crowdnav)
    from studies.benchmarks.crowdnav_protocol import CROWDNAV
    from studies.benchmarks.crowdnav_report import format_table

    cases = (args.cases if args.cases is not None
             else QUICK_CASES if args.quick else CROWDNAV.cases)
    visibilities = (("invisible", "visible") if args.both
                    else ("visible",) if args.visible else ("invisible",))
    try:
        results = run_crowdnav(planners=args.planners or DEFAULT_PLANNERS, cases=cases,
                               visibilities=visibilities, workers=args.workers, out=args.out,
                               progress=not args.no_progress)
    except BenchmarkError as error:
        print(f"socnav bench crowdnav: error: {error}", file=sys.stderr)
        return 2
    print(format_table(results))
    print_written(results.files)
    return 0
