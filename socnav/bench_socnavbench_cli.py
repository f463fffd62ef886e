"""``socnav bench socnavbench``: SocNavBench's episodes (Biswas et al. 2021) for any registered
planners as a free robot crossing a recorded ETH/UCY crowd, the people non-reactive
(:mod:`studies.benchmarks.socnavbench`; the episodes: :mod:`studies.benchmarks.
socnavbench_episodes`, SocNavBench's four hotel episodes and a documented zara01 set).

Prints a table per planner under SocNavBench's metric definitions (the ``socnavbench``
profile) and writes ``results.json`` and a figure per episode into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from socnav.argtypes import int_at_least, positive_float
from socnav.bench_options import add_run_options, planner_spec
from socnav.written import print_written

#: Where the benchmark writes by default (relative to the working directory).
DEFAULT_OUT = Path("var/bench-socnavbench")



def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``socnavbench`` under ``socnav bench``."""
    parser = subparsers.add_parser(
        "socnavbench", help="SocNavBench's episodes: a free robot in a recorded ETH/UCY crowd",
        description="Run the SocNavBench episodes (SocNavBench's hotel episodes and a "
                    "documented zara01 set) with each planner as a free robot among the "
                    "replayed, non-reactive people; print the table under SocNavBench's "
                    "metrics and write results.json and a figure per episode.")
    parser.add_argument("--planner", type=planner_spec, action="append", default=None,
                        metavar="LABEL=NAME[:key=value,...]", dest="planners",
                        help="a robot planner, repeatable (default: SM, SCN, TANP, SF, ORCA, "
                             "STRAIGHT); e.g. --planner ORCA=orca:time_horizon=3")
    parser.add_argument("--episodes", type=int_at_least(1), default=None, metavar="N",
                        help="the first N episodes (default: all 12)")
    parser.add_argument("--budget", type=positive_float, default=None, metavar="SECONDS",
                        help="wall time per episode before it is aborted and left out of "
                             "the scores (default 60)")
    add_run_options(parser, DEFAULT_OUT)
    parser.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    """Run the suite, print the table and the files written; 0, or 2 for bad arguments."""
    from studies.benchmarks.crowdnav import BenchmarkError
    from studies.benchmarks.socnavbench import BUDGET_S, DEFAULT_PLANNERS, run_socnavbench
    from studies.benchmarks.socnavbench_report import format_table

    try:
        results = run_socnavbench(planners=args.planners or DEFAULT_PLANNERS,
                                  episodes=args.episodes, workers=args.workers, out=args.out,
                                  progress=not args.no_progress,
                                  budget=args.budget or BUDGET_S)
    except BenchmarkError as error:
        print(f"socnav bench socnavbench: error: {error}", file=sys.stderr)
        return 2
    print(format_table(results))
    print_written(results.files)
    return 0
