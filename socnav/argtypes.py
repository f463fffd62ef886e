"""Argument types shared by the ``socnav`` commands: each parses one string or raises
``argparse.ArgumentTypeError`` with a message argparse prints (exit status 2)."""

from __future__ import annotations

import argparse
from typing import Callable


def integer(text: str) -> int:
    """Any integer."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def int_at_least(low: int) -> Callable[[str], int]:
    """An integer >= ``low``."""

    def parse(text: str) -> int:
        value = integer(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


#: An integer >= 1.
positive_int = int_at_least(1)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def fraction(text: str) -> float:
    """A number in [0, 1]."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {value}")
    return value


# ----------------------------------------------------------------------------- bounded values
#
# The documented maxima of the command line: a count or size past them is refused by argparse
# (exit 2, a message) before anything is allocated.

#: The most agents a scene may have (``socnav sim --agents``); the generators refuse far fewer
#: when they cannot fit the workspace (:mod:`planners.scenarios`' capacity check).
MAX_AGENTS = 10_000
#: The most strands of a braid (``socnav braid complexity --strands``).
MAX_STRANDS = 10_000
#: The most generators of a braid word given on the command line.
MAX_WORD_LENGTH = 100_000
#: The largest seed (seeds are 0 .. 2**63 - 1, what ``numpy.random.default_rng`` takes).
MAX_SEED = 2**63 - 1
#: The largest coordinate (metres) of a trajectory read from a file; beyond it arithmetic on
#: positions overflows long before any workspace could hold them.
MAX_COORDINATE_M = 1e6
#: The longest time (seconds) a window or recording option may name.
MAX_SECONDS = 1e7


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An integer in ``[low, high]`` (digits beyond ``high``'s are refused unparsed)."""

    def parse(text: str) -> int:
        if len(text.strip().lstrip("+-")) > len(str(high)) + 1:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {text!r}")
        value = integer(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {value}")
        return value

    parse.__name__ = f"integer in [{low}, {high}]"
    return parse


def float_in(low: float, high: float) -> Callable[[str], float]:
    """A finite number in ``[low, high]``."""

    def parse(text: str) -> float:
        value = _number(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low:g}, {high:g}], got {value:g}")
        return value

    parse.__name__ = f"number in [{low:g}, {high:g}]"
    return parse


#: A seed: an integer in [0, 2**63 - 1].
seed = int_in(0, MAX_SEED)
#: A number of agents: 1 .. :data:`MAX_AGENTS`.
agent_count = int_in(1, MAX_AGENTS)
#: A number of strands: 1 .. :data:`MAX_STRANDS`.
strand_count = int_in(1, MAX_STRANDS)
