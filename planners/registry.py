"""The planner registry: every planner class by name, and the check of a planner assignment.

Planner modules (``planners/policies/*.py``) add their class with the :func:`register`
decorator; ``planners.policies`` imports every planner module, and ``planners`` imports
``planners.policies``, so the registry is complete whenever any kernel module is in use.
This module imports nothing of the kernel but its errors: planner modules and
:mod:`planners.world` (which checks a scenario's planner names here) both depend on it, and it
on neither.

    >>> from planners.registry import available
    >>> sorted(available())[:2]
    ['orca', 'sf']
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol, TypeVar

from planners.errors import UnknownPlanner


class PlannerClass(Protocol):
    """What the registry needs of a planner class (``planners.policies.base.Planner`` has it)."""

    name: str
    summary: str

    @classmethod
    def validate_params(cls, params: Mapping[str, Any], *, field_prefix: str = "params") -> Any:
        ...


_REGISTRY: dict[str, Any] = {}
PlannerT = TypeVar("PlannerT")


def register(cls: PlannerT) -> PlannerT:
    """Class decorator adding a planner to the registry under ``cls.name``.

    Raises:
        ValueError: for a class without a name, or a second class with a taken name.
    """
    name = getattr(cls, "name", "")
    if not name:
        raise ValueError(f"{getattr(cls, '__name__', cls)!r} has no name")
    if name in _REGISTRY and _REGISTRY[name] is not cls:
        raise ValueError(f"two planners are named {name!r}")
    _REGISTRY[name] = cls
    return cls


def get_planner(name: str) -> Any:
    """The planner class registered as ``name``.

    Raises:
        UnknownPlanner: naming the planners that exist.
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise UnknownPlanner("planner", name,
                             f"unknown planner (available: {', '.join(sorted(_REGISTRY))})") from None


def available() -> dict[str, str]:
    """Planner names and one-line summaries, sorted by name."""
    return {name: cls.summary for name, cls in sorted(_REGISTRY.items())}


def validate_assignment(planner: str, params: Mapping[str, Any], *, field_prefix: str) -> Any:
    """Check a planner name and its parameters; returns the planner's validated ``Params``.

    Args:
        planner: a registered name.
        params: keyword parameters of that planner.
        field_prefix: the field the assignment sits at, e.g. ``"policies[0]"``; errors name
            ``{field_prefix}.planner`` or ``{field_prefix}.params.<key>``.

    Raises:
        UnknownPlanner, InvalidScenario: naming the field and the value.
    """
    try:
        planner_class = get_planner(planner)
    except UnknownPlanner as error:
        raise UnknownPlanner(f"{field_prefix}.planner", planner, error.reason) from None
    return planner_class.validate_params(params, field_prefix=f"{field_prefix}.params")
