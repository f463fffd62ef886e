"""``socnav braid``: complexity of braid words and braids of recorded trajectories.

* ``socnav braid complexity --strands N -- W1 W2 ...`` prints the complexity index with four
  decimals (``--reduced`` also prints the freely reduced word).
* ``socnav braid trajectories FILE [--format eth-ucy|npz] [--window SECONDS] [--angle RAD]``
  prints one tab-separated row per window of co-present agents: start and end time
  (seconds), the strands' agent ids in initial order along the projection line, the braid
  word (``e`` for the identity) and its complexity.

Errors are raised as :class:`planners.errors.SocnavError` subclasses; ``socnav.cli.main``
prints them and exits with status 2. Bounds: ``--strands`` 1 .. :data:`~socnav.argtypes.MAX_STRANDS`,
at most :data:`~socnav.argtypes.MAX_WORD_LENGTH` generators, no empty generator (``1,,2``);
``--window`` and ``--angle`` finite and bounded; trajectory coordinates within
:data:`~socnav.argtypes.MAX_COORDINATE_M` metres.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from planners.datasets.eth_ucy import Recording, load_eth_ucy, window_braids
from planners.errors import DatasetError, InvalidBraid
from planners.topology import Braid
from socnav.argtypes import (MAX_COORDINATE_M, MAX_SECONDS, MAX_WORD_LENGTH, float_in,
                             strand_count)

__all__ = ["add_parser", "run_complexity", "run_trajectories", "parse_word"]

#: Window length used for ETH/UCY files when ``--window`` is not given (seconds).
DEFAULT_ETH_UCY_WINDOW = 4.0


def add_parser(subparsers: Any) -> None:
    """Register ``braid`` and its subcommands on the top-level ``subparsers``."""
    braid = subparsers.add_parser(
        "braid",
        help="braid words, complexity index, braids of trajectories",
        description="Braids of multi-agent trajectories and their Dynnikov-Wiest complexity.",
    )
    commands = braid.add_subparsers(dest="braid_command", metavar="SUBCOMMAND", required=True)

    comp = commands.add_parser(
        "complexity",
        help="complexity index of a braid word",
        description="Print the complexity index (log2, as BraidLab's complexity) of a word; "
        "generators are nonzero integers, +i = sigma_i, -i = sigma_i^-1. Put '--' before "
        "the word so negative generators are not read as options.",
    )
    comp.add_argument("--strands", "-n", type=strand_count, required=True, metavar="N",
                      help="number of strands, 1 .. 10000 (generators satisfy 1 <= |g| <= N-1)")
    comp.add_argument("--reduced", action="store_true",
                      help="also print the freely reduced word")
    comp.add_argument("word", nargs="*", metavar="GENERATOR",
                      help="generators, e.g. 1 -2 1 (or comma separated: 1,-2,1)")
    comp.set_defaults(func=run_complexity)

    traj = commands.add_parser(
        "trajectories",
        help="braids of windows of co-present agents in a trajectory file",
        description="For each window of agents present throughout, print start/end time, "
        "strands (agent ids in initial order along the projection line), braid word and "
        "complexity, tab separated.",
    )
    traj.add_argument("file", type=Path, metavar="FILE",
                      help="ETH/UCY text file or .npz with 'positions' (T,n,2) and 'times' (T,)")
    traj.add_argument("--format", choices=("eth-ucy", "npz"), default=None,
                      help="file format (default: npz for *.npz, else eth-ucy)")
    traj.add_argument("--window", type=float_in(1e-6, MAX_SECONDS), default=None, metavar="SECONDS",
                      help=f"window length in seconds (default: {DEFAULT_ETH_UCY_WINDOW:g} for "
                      "eth-ucy, the whole recording for npz)")
    traj.add_argument("--angle", type=float_in(-1000.0, 1000.0), default=0.0, metavar="RAD",
                      help="projection line angle in radians from the x axis (default 0)")
    traj.set_defaults(func=run_trajectories)


def parse_word(tokens: list[str]) -> tuple[int, ...]:
    """Generators from command-line tokens (``"1" "-2"`` or ``"1,-2"``).

    Raises:
        InvalidBraid: a token that is not an integer.
    """
    out: list[int] = []
    for token in tokens:
        for chunk in token.split():
            for part in chunk.split(","):
                if not part:
                    raise InvalidBraid(f"empty generator in {token!r} (write e.g. 1,-2,1)")
                if len(part) > 12:
                    raise InvalidBraid(f"generator {part[:16]!r}... is too long")
                try:
                    out.append(int(part))
                except ValueError:
                    raise InvalidBraid(f"generator {part!r} is not an integer") from None
                if len(out) > MAX_WORD_LENGTH:
                    raise InvalidBraid(f"the word has more than {MAX_WORD_LENGTH} generators")
    return tuple(out)


def run_complexity(args: argparse.Namespace) -> int:
    """Handler of ``socnav braid complexity``; prints e.g. ``1.5850``."""
    braid = Braid(args.strands, parse_word(list(args.word)))
    print(f"{braid.complexity():.4f}")
    if getattr(args, "reduced", False):
        print(f"reduced: {_word_text(braid.reduced())}")
    return 0


def _word_text(braid: Braid) -> str:
    return " ".join(str(g) for g in braid.word) if braid.word else "e"


def _load_npz(path: Path) -> Recording:
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("positions", "times") if k not in data.files]
            if missing:
                raise DatasetError(
                    f"{path}: npz file lacks the array(s) {', '.join(missing)} "
                    f"(has: {', '.join(data.files) or 'none'})"
                )
            positions = np.asarray(data["positions"], dtype=float)
            times = np.asarray(data["times"], dtype=float)
            ids = np.asarray(data["ids"]) if "ids" in data.files else None
            finite = positions[np.isfinite(positions)]
            if finite.size and float(np.max(np.abs(finite))) > MAX_COORDINATE_M:
                raise DatasetError(f"{path}: a coordinate of {float(np.max(np.abs(finite))):g} m "
                                   f"is beyond the {MAX_COORDINATE_M:g} m any workspace may span")
    except FileNotFoundError:
        raise DatasetError(f"{path}: file not found") from None
    except DatasetError:
        raise
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{path}: not a readable npz file ({exc})") from None
    return Recording.from_arrays(positions, times, ids=ids, source=str(path))


def _check_coordinates(recording: Recording, path: Path) -> None:
    positions = np.asarray(recording.positions, dtype=float)
    finite = positions[np.isfinite(positions)]
    if finite.size and float(np.max(np.abs(finite))) > MAX_COORDINATE_M:
        raise DatasetError(f"{path}: a coordinate of {float(np.max(np.abs(finite))):g} m is beyond "
                           f"the {MAX_COORDINATE_M:g} m any workspace may span")


def run_trajectories(args: argparse.Namespace) -> int:
    """Handler of ``socnav braid trajectories``; prints one row per window."""
    path: Path = args.file
    fmt = args.format or ("npz" if path.suffix.lower() == ".npz" else "eth-ucy")
    if not path.exists():
        raise DatasetError(f"{path}: file not found")
    angle = float(args.angle)
    if not math.isfinite(angle):
        raise InvalidBraid(f"--angle must be a finite number of radians, got {args.angle!r}")
    if fmt == "npz":
        recording = _load_npz(path)
    elif fmt == "eth-ucy":
        recording = load_eth_ucy(path)
    else:  # pragma: no cover - argparse restricts the choices
        raise DatasetError(f"unknown --format {fmt!r}")
    seconds = args.window
    if seconds is None:
        seconds = DEFAULT_ETH_UCY_WINDOW if fmt == "eth-ucy" else max(recording.duration, recording.dt)
    _check_coordinates(recording, path)
    rows = window_braids(recording, float(seconds), angle)
    out = sys.stdout
    out.write("# start_s\tend_s\tstrands\tword\tcomplexity\n")
    for row in rows:
        w = row.window
        strands = ",".join(str(i) for i in row.ids)
        out.write(
            f"{w.times[0]:.2f}\t{w.times[-1]:.2f}\t{strands}\t{_word_text(row.braid)}\t"
            f"{row.complexity:.4f}\n"
        )
    return 0
