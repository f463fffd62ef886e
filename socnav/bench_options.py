"""Options shared by the benchmark commands that run planners as a robot (``socnav bench
crowdnav``, ``socnavbench``, ``francis2023`` and ``suite``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from socnav.argtypes import int_at_least

__all__ = ["add_run_options", "planner_spec"]


def planner_spec(text: str):
    """``"LABEL=NAME[:key=value,...]"`` -> a planner spec (as ``socnav bench social-momentum``
    parses it; the registry name and parameters are checked when the benchmark starts). The
    parser is imported on first use, so that building the command line imports no study."""
    from socnav.bench_study_cli import parse_planner

    return parse_planner(text)


planner_spec.__name__ = "planner"


def add_run_options(parser: argparse.ArgumentParser, default_out: Path) -> None:
    """``--workers``, ``--out`` (default ``default_out``) and ``--no-progress``."""
    parser.add_argument("--workers", type=int_at_least(1), default=None, metavar="W",
                        help="worker processes (default: the CPU count)")
    parser.add_argument("--out", type=Path, default=default_out, metavar="DIR",
                        help=f"output folder (default {default_out})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
