"""The kernel's exception hierarchy.

Every error a user can cause derives from :class:`SocnavError`; the command line catches it,
prints its message and exits with status 2. Errors about bad input also derive from
``ValueError`` so generic callers can handle them the usual way.
"""

from __future__ import annotations

from typing import Any


class SocnavError(Exception):
    """Base class of every error the kernel raises on purpose."""


class InvalidScenario(SocnavError, ValueError):
    """A scenario (or a planner's parameters) failed validation.

    Attributes:
        field: the name of the offending field, e.g. ``"starts"`` or ``"policies[0].params.lam"``.
        value: the offending value (or a short description of it).
    """

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"invalid {field}={_short(value)}: {reason}")


class UnknownPlanner(InvalidScenario):
    """A planner name that is not in the registry."""


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class InvalidBraid(SocnavError, ValueError):
    """A braid word, generator or trajectory array that does not define a braid."""


class CoincidentProjection(SocnavError, ValueError):
    """Two strands have equal projected coordinates at a sample (the crossing sign is undefined)."""


class DatasetError(SocnavError, ValueError):
    """A trajectory data file is missing, malformed or unusable."""
