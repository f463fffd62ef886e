"""The planner interface and parameter validation shared by every planner.

A planner drives a *group* of agents: one :meth:`Planner.compute` call returns the commanded
velocities of all its agents from one :class:`~planners.snapshot.WorldSnapshot`, so the
implementation vectorises over its agents (and candidate actions) with numpy.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar, Mapping

import numpy as np

from planners.errors import InvalidScenario
from planners.snapshot import WorldSnapshot
from planners.world import Scenario


def param(default: Any, doc: str, *, low: float | None = None, high: float | None = None,
          choices: tuple[Any, ...] | None = None) -> Any:
    """A documented planner parameter for a ``Params`` dataclass.

    Args:
        default: the value used when none is given.
        doc: what it means, with its unit.
        low, high: inclusive bounds for numeric parameters.
        choices: the allowed values for an enumerated parameter.
    """
    return dataclasses.field(default=default,
                             metadata={"doc": doc, "low": low, "high": high, "choices": choices})


@dataclasses.dataclass(frozen=True)
class NoParams:
    """A planner without parameters."""


class Planner(abc.ABC):
    """Base class of every planner.

    Subclasses set ``name``, ``summary`` and ``Params`` (a frozen dataclass whose fields are made
    with :func:`param`) and implement :meth:`compute`.

    Args:
        params: validated parameters.
        agents: ``(k,)`` indices of the agents this planner drives.
        scenario: the scenario being run (read-only).
        rng: the run's random generator; the only source of randomness.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams

    def __init__(self, params: Any, agents: np.ndarray, scenario: Scenario,
                 rng: np.random.Generator) -> None:
        self.params = params
        self.agents = np.asarray(agents, dtype=int)
        self.scenario = scenario
        self.rng = rng

    @abc.abstractmethod
    def compute(self, snapshot: WorldSnapshot) -> np.ndarray:
        """Commanded velocities ``(k, 2)`` m/s, global frame, for ``self.agents``."""

    def diagnostics(self) -> dict[str, Any]:
        """What the planner reasoned about in its last decision (for the sandbox); JSON-ready."""
        return {}

    @classmethod
    def validate_params(cls, params: Mapping[str, Any], *, field_prefix: str = "params") -> Any:
        """Check ``params`` against ``cls.Params`` and return a ``Params`` instance.

        Raises:
            InvalidScenario: for an unknown name, a wrong type or a value out of range.
        """
        if not isinstance(params, Mapping):
            raise InvalidScenario(field_prefix, params, "expected a mapping of parameter names")
        fields = {f.name: f for f in dataclasses.fields(cls.Params)}
        values: dict[str, Any] = {}
        for key, value in params.items():
            if key not in fields:
                known = ", ".join(sorted(fields)) or "none"
                raise InvalidScenario(f"{field_prefix}.{key}", value,
                                      f"unknown parameter of planner {cls.name!r} (known: {known})")
            values[key] = _coerce(f"{field_prefix}.{key}", value, fields[key])
        return cls.Params(**values)

    @classmethod
    def speed_limit(cls, params: Any, preferred_speeds: np.ndarray) -> np.ndarray:
        """The fastest speed ``(n,)`` m/s the planner may command each agent, given its
        ``Params`` and the agents' preferred speeds: the preferred speed, unless the planner
        says otherwise (its own cap). :func:`planners.conformance.check_planner` holds it to it."""
        return np.asarray(preferred_speeds, dtype=float)

    @classmethod
    def describe(cls) -> dict[str, Any]:
        """The planner's name, summary and documented parameters, JSON-ready."""
        return {
            "name": cls.name,
            "summary": cls.summary,
            "params": [
                {"name": f.name, "default": f.default, "doc": f.metadata.get("doc", ""),
                 "low": f.metadata.get("low"), "high": f.metadata.get("high"),
                 "choices": f.metadata.get("choices")}
                for f in dataclasses.fields(cls.Params)
            ],
        }


def _coerce(name: str, value: Any, spec: dataclasses.Field) -> Any:
    default = spec.default
    meta = spec.metadata
    if meta.get("choices"):
        if value not in meta["choices"]:
            raise InvalidScenario(name, value, f"expected one of {list(meta['choices'])}")
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InvalidScenario(name, value, "expected true or false")
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidScenario(name, value, "expected a number")
        number = float(value)
        if not np.isfinite(number):
            raise InvalidScenario(name, value, "must be finite")
        if isinstance(default, int):
            if number != int(number):
                raise InvalidScenario(name, value, "expected an integer")
            number = int(number)
        low, high = meta.get("low"), meta.get("high")
        if (low is not None and number < low) or (high is not None and number > high):
            raise InvalidScenario(name, value, f"must lie in [{low}, {high}]")
        return number
    return value
