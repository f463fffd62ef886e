"""The planner registry: every planner by name, with documented parameters.

    >>> from planners.policies import available, get_planner
    >>> sorted(available())[:2]
    ['orca', 'sf']

Planner modules register themselves with :func:`register` when imported; this package imports
them all, so the registry is complete once ``planners.policies`` is imported.
"""

from __future__ import annotations

from planners.errors import UnknownPlanner
from planners.policies.base import Planner, param

_REGISTRY: dict[str, type[Planner]] = {}


def register(cls: type[Planner]) -> type[Planner]:
    """Class decorator adding a planner to the registry under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"two planners are named {cls.name!r}")
    _REGISTRY[cls.name] = cls
    return cls


def get_planner(name: str) -> type[Planner]:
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
    """Planner names and one-line summaries."""
    return {name: cls.summary for name, cls in sorted(_REGISTRY.items())}


# Importing the modules registers the planners.
from planners.policies import orca as _orca  # noqa: E402,F401
from planners.policies import social_force as _social_force  # noqa: E402,F401
from planners.policies import social_momentum as _social_momentum  # noqa: E402,F401
from planners.policies import straight as _straight  # noqa: E402,F401

__all__ = ["Planner", "param", "register", "get_planner", "available"]
