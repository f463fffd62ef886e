"""Workspaces, policy assignments and the validated :class:`Scenario`.

Frames and units: one global planar frame, metres, seconds, metres per second. Points are
rows of ``(n, 2)`` float arrays ``[x, y]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence, Union

import numpy as np

from planners.errors import InvalidScenario, UnknownPlanner

#: Default agent diameter of the thesis' simulations (section 5.3.1.1), metres.
DEFAULT_AGENT_DIAMETER = 0.6
#: Default preferred walking speed, m/s.
DEFAULT_PREFERRED_SPEED = 1.0
#: Slack on "inside the workspace" tests, metres (goals sit exactly on the circumference).
BOUNDARY_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CircleWorkspace:
    """A disc-shaped free space.

    Attributes:
        diameter: metres (thesis default 5 m).
        center: ``(x, y)`` of its centre, metres.
    """

    diameter: float = 5.0
    center: tuple[float, float] = (0.0, 0.0)
    kind: str = field(default="circle", init=False)

    def __post_init__(self) -> None:
        _check_positive("workspace.diameter", self.diameter)
        _check_point("workspace.center", self.center)

    @property
    def radius(self) -> float:
        """Half the diameter, metres."""
        return self.diameter / 2.0

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which points ``(k, 2)`` lie in the closed disc; returns a ``(k,)`` bool array."""
        offsets = np.asarray(points, dtype=float) - np.asarray(self.center)
        return np.hypot(offsets[:, 0], offsets[:, 1]) <= self.radius + BOUNDARY_TOLERANCE

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the bounding box, metres."""
        cx, cy = self.center
        r = self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "circle", "diameter": self.diameter, "center": list(self.center)}


@dataclass(frozen=True)
class RectangleWorkspace:
    """An axis-aligned rectangle, e.g. a hallway of ``width`` (along x) by ``height`` (along y).

    Attributes:
        width: extent along x, metres.
        height: extent along y, metres.
        center: ``(x, y)`` of its centre, metres.
    """

    width: float = 10.0
    height: float = 3.0
    center: tuple[float, float] = (0.0, 0.0)
    kind: str = field(default="rectangle", init=False)

    def __post_init__(self) -> None:
        _check_positive("workspace.width", self.width)
        _check_positive("workspace.height", self.height)
        _check_point("workspace.center", self.center)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which points ``(k, 2)`` lie in the closed rectangle; returns a ``(k,)`` bool array."""
        offsets = np.abs(np.asarray(points, dtype=float) - np.asarray(self.center))
        half = np.array([self.width / 2.0, self.height / 2.0]) + BOUNDARY_TOLERANCE
        return np.all(offsets <= half, axis=1)

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)``, metres."""
        cx, cy = self.center
        return (cx - self.width / 2, cy - self.height / 2, cx + self.width / 2, cy + self.height / 2)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "rectangle", "width": self.width, "height": self.height,
                "center": list(self.center)}


Workspace = Union[CircleWorkspace, RectangleWorkspace]


def workspace_from_dict(data: Mapping[str, Any]) -> Workspace:
    """Inverse of ``Workspace.to_dict``."""
    kind = data.get("kind")
    if kind == "circle":
        return CircleWorkspace(diameter=float(data["diameter"]), center=tuple(data["center"]))
    if kind == "rectangle":
        return RectangleWorkspace(width=float(data["width"]), height=float(data["height"]),
                                  center=tuple(data["center"]))
    raise InvalidScenario("workspace.kind", kind, "expected 'circle' or 'rectangle'")


@dataclass(frozen=True)
class PolicyAssignment:
    """Which planner drives which agents, with which parameters.

    Attributes:
        planner: a name from the planner registry (``planners.policies.available()``).
        agents: indices of the agents it drives.
        params: keyword parameters of that planner (validated by the planner's ``Params``).
    """

    planner: str
    agents: tuple[int, ...]
    params: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"planner": self.planner, "agents": list(self.agents), "params": dict(self.params)}


@dataclass(frozen=True)
class GoalChange:
    """At ``time`` seconds, agent ``agent`` switches to a new ``goal`` ``(x, y)`` (section 7.2.3)."""

    agent: int
    time: float
    goal: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {"agent": self.agent, "time": self.time, "goal": list(self.goal)}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A frozen, validated description of one multi-agent navigation problem.

    Attributes:
        workspace: where the agents move.
        starts: ``(n, 2)`` start positions, metres.
        goals: ``(n, 2)`` goal positions, metres (inside the workspace).
        radii: ``(n,)`` disc radii, metres, > 0.
        preferred_speeds: ``(n,)`` m/s, > 0.
        policies: which planner drives which agents; every agent exactly once.
        dt: simulation step, seconds.
        time_limit: seconds after which the run stops even if agents have not arrived.
        goal_tolerance: an agent within this distance of its goal has arrived, metres.
        goal_changes: goals that change during the run.
        seed: the seed the scenario (and the planners' randomness) derives from.
        name: a free label, e.g. ``"antipodal"``.

    Raises:
        InvalidScenario: naming the field and the value, for NaN/inf, wrong shapes,
            overlapping starts, points outside the workspace, non-positive radii or speeds,
            unknown planners or agents driven by no planner or by two.
    """

    workspace: Workspace
    starts: np.ndarray
    goals: np.ndarray
    radii: np.ndarray
    preferred_speeds: np.ndarray
    policies: tuple[PolicyAssignment, ...]
    dt: float = 0.1
    time_limit: float = 30.0
    goal_tolerance: float = 0.1
    goal_changes: tuple[GoalChange, ...] = ()
    seed: int = 0
    name: str = "custom"

    def __post_init__(self) -> None:
        starts = _as_points("starts", self.starts)
        n = starts.shape[0]
        if n < 1:
            raise InvalidScenario("starts", self.starts, "need at least one agent")
        goals = _as_points("goals", self.goals, n)
        radii = _as_per_agent("radii", self.radii, n)
        speeds = _as_per_agent("preferred_speeds", self.preferred_speeds, n)
        for name, value in (("dt", self.dt), ("time_limit", self.time_limit),
                            ("goal_tolerance", self.goal_tolerance)):
            _check_positive(name, value)
        for name, points in (("starts", starts), ("goals", goals)):
            outside = np.flatnonzero(~self.workspace.contains(points))
            if outside.size:
                i = int(outside[0])
                raise InvalidScenario(f"{name}[{i}]", points[i].tolist(),
                                      f"outside the {self.workspace.kind} workspace")
        overlap = first_overlap(starts, radii)
        if overlap is not None:
            i, j = overlap
            raise InvalidScenario(f"starts[{i}]", starts[i].tolist(),
                                  f"the disc of agent {i} overlaps agent {j} at {starts[j].tolist()}")
        policies = tuple(self.policies)
        _check_policies(policies, n)
        for k, change in enumerate(self.goal_changes):
            if not (0 <= change.agent < n):
                raise InvalidScenario(f"goal_changes[{k}].agent", change.agent, f"no such agent (n={n})")
            _check_point(f"goal_changes[{k}].goal", change.goal)
            if not self.workspace.contains(np.array([change.goal], dtype=float))[0]:
                raise InvalidScenario(f"goal_changes[{k}].goal", change.goal, "outside the workspace")
        for name, array in (("starts", starts), ("goals", goals), ("radii", radii),
                            ("preferred_speeds", speeds)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        object.__setattr__(self, "policies", policies)
        object.__setattr__(self, "goal_changes", tuple(self.goal_changes))

    @property
    def n(self) -> int:
        """Number of agents."""
        return int(self.starts.shape[0])

    def planner_of(self) -> list[str]:
        """The planner name of each agent, a list of length ``n``."""
        names = [""] * self.n
        for assignment in self.policies:
            for i in assignment.agents:
                names[i] = assignment.planner
        return names

    def with_policies(self, policies: Sequence[PolicyAssignment]) -> "Scenario":
        """The same scenario driven by other planners."""
        return Scenario(**{**self._fields(), "policies": tuple(policies)})

    def _fields(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; :meth:`from_dict` restores an equal scenario."""
        return {
            "workspace": self.workspace.to_dict(),
            "starts": self.starts.tolist(),
            "goals": self.goals.tolist(),
            "radii": self.radii.tolist(),
            "preferred_speeds": self.preferred_speeds.tolist(),
            "policies": [p.to_dict() for p in self.policies],
            "dt": self.dt,
            "time_limit": self.time_limit,
            "goal_tolerance": self.goal_tolerance,
            "goal_changes": [g.to_dict() for g in self.goal_changes],
            "seed": self.seed,
            "name": self.name,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Scenario":
        """Build (and validate) a scenario from :meth:`to_dict`'s output."""
        try:
            return cls(
                workspace=workspace_from_dict(data["workspace"]),
                starts=np.asarray(data["starts"], dtype=float),
                goals=np.asarray(data["goals"], dtype=float),
                radii=np.asarray(data["radii"], dtype=float),
                preferred_speeds=np.asarray(data["preferred_speeds"], dtype=float),
                policies=tuple(PolicyAssignment(p["planner"], tuple(int(a) for a in p["agents"]),
                                                dict(p.get("params", {})))
                               for p in data["policies"]),
                dt=float(data.get("dt", 0.1)),
                time_limit=float(data.get("time_limit", 30.0)),
                goal_tolerance=float(data.get("goal_tolerance", 0.1)),
                goal_changes=tuple(GoalChange(int(g["agent"]), float(g["time"]), tuple(g["goal"]))
                                   for g in data.get("goal_changes", [])),
                seed=int(data.get("seed", 0)),
                name=str(data.get("name", "custom")),
            )
        except KeyError as missing:
            raise InvalidScenario(str(missing.args[0]), None, "missing field") from None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]


def homogeneous(planner: str, n: int, **params: Any) -> tuple[PolicyAssignment, ...]:
    """All ``n`` agents driven by one planner."""
    return (PolicyAssignment(planner, tuple(range(n)), params),)


def first_overlap(points: np.ndarray, radii: np.ndarray) -> tuple[int, int] | None:
    """The first pair ``(i, j)``, ``i < j``, of discs that overlap, or ``None``.

    Args:
        points: ``(n, 2)`` centres, metres. radii: ``(n,)`` metres.
    """
    n = points.shape[0]
    if n < 2:
        return None
    diff = points[:, None, :] - points[None, :, :]
    dist = np.hypot(diff[..., 0], diff[..., 1])
    clash = dist < (radii[:, None] + radii[None, :]) - 1e-12
    clash[np.tril_indices(n)] = False
    hits = np.argwhere(clash)
    return (int(hits[0, 0]), int(hits[0, 1])) if hits.size else None


def _as_points(name: str, value: Any, n: int | None = None) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidScenario(name, value, "expected an (n, 2) array of numbers") from None
    if array.ndim != 2 or array.shape[1] != 2 or (n is not None and array.shape[0] != n):
        expected = f"({n}, 2)" if n is not None else "(n, 2)"
        raise InvalidScenario(name, value, f"expected shape {expected}, got {array.shape}")
    _check_finite(name, array)
    return array


def _as_per_agent(name: str, value: Any, n: int) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidScenario(name, value, f"expected {n} numbers") from None
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise InvalidScenario(name, value, f"expected shape ({n},), got {array.shape}")
    _check_finite(name, array)
    bad = np.flatnonzero(array <= 0)
    if bad.size:
        raise InvalidScenario(f"{name}[{int(bad[0])}]", float(array[bad[0]]), "must be > 0")
    return array


def _check_finite(name: str, array: np.ndarray) -> None:
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = bad[0].tolist()
        raise InvalidScenario(f"{name}{index}", float(array[tuple(bad[0])]), "must be finite")


def _check_positive(name: str, value: Any) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value) \
            or value <= 0:
        raise InvalidScenario(name, value, "must be a finite number > 0")


def _check_point(name: str, value: Any) -> None:
    try:
        point = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidScenario(name, value, "expected (x, y)") from None
    if point.shape != (2,) or not np.all(np.isfinite(point)):
        raise InvalidScenario(name, value, "expected two finite numbers (x, y)")


def _check_policies(policies: tuple[PolicyAssignment, ...], n: int) -> None:
    from planners.policies import get_planner  # late import: policies import this module

    owner = [-1] * n
    for k, assignment in enumerate(policies):
        try:
            planner_class = get_planner(assignment.planner)
        except UnknownPlanner as error:
            raise UnknownPlanner(f"policies[{k}].planner", assignment.planner, error.reason) from None
        planner_class.validate_params(assignment.params, field_prefix=f"policies[{k}].params")
        for i in assignment.agents:
            if not isinstance(i, (int, np.integer)) or not (0 <= i < n):
                raise InvalidScenario(f"policies[{k}].agents", list(assignment.agents),
                                      f"agent index {i!r} out of range 0..{n - 1}")
            if owner[i] != -1:
                raise InvalidScenario(f"policies[{k}].agents", list(assignment.agents),
                                      f"agent {i} is already driven by policies[{owner[i]}]")
            owner[i] = k
    missing = [i for i, k in enumerate(owner) if k == -1]
    if missing:
        raise InvalidScenario("policies", [p.planner for p in policies],
                              f"agents {missing} are driven by no planner")
