"""Workspaces, policy assignments and the validated :class:`Scenario`.

Frames and units: one global planar frame, metres, seconds, metres per second. Points are
rows of ``(n, 2)`` float arrays ``[x, y]``.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from planners.errors import InvalidScenario
from planners.registry import validate_assignment

#: Default agent diameter of the thesis' simulations (section 5.3.1.1), metres.
DEFAULT_AGENT_DIAMETER = 0.6
#: Default preferred walking speed, m/s.
DEFAULT_PREFERRED_SPEED = 1.0
#: Slack on "inside the workspace" tests, metres (goals sit exactly on the circumference).
BOUNDARY_TOLERANCE = 1e-9


class Workspace(abc.ABC):
    """The free space agents move in: it owns every geometric question about itself.

    Planners, the simulation, the renderer, the sandbox and the 3D view ask a workspace these
    questions and never branch on its class, so a new workspace is one subclass here (plus its
    entry in :data:`WORKSPACE_KINDS`).

    Every method takes points as ``(..., 2)`` float arrays ``[x, y]`` in metres (global frame)
    and vectorises over the leading axes.
    """

    #: The name of the workspace's kind in ``to_dict()`` and messages.
    kind: ClassVar[str] = ""

    @abc.abstractmethod
    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance ``(...,)`` from each point to the boundary, metres: > 0 inside, < 0 outside."""

    @abc.abstractmethod
    def contains(self, points: np.ndarray, slack: float = BOUNDARY_TOLERANCE) -> np.ndarray:
        """Which points lie in the closed workspace grown by ``slack`` metres; ``(...,)`` bool."""

    @abc.abstractmethod
    def clamp(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Points ``(..., 2)`` moved to the nearest point of the workspace shrunk by ``margin``
        metres; points already there are returned unchanged."""

    @abc.abstractmethod
    def walls(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each point's distance to every wall and that wall's outward normal there.

        A wall is one smooth piece of the boundary (the circle has one, a rectangle four).

        Returns:
            ``(distance, outward)``: ``(..., m)`` metres, clipped at 0 for points beyond a
            wall, and ``(..., m, 2)`` unit outward normals at each wall's nearest point (at the
            centre of a circle, where every direction is nearest, +x).
        """

    @abc.abstractmethod
    def outline(self, samples: int = 72) -> np.ndarray:
        """The boundary as a closed polyline ``(k, 2)``, first point repeated last, metres;
        curved boundaries use ``samples`` segments."""

    @abc.abstractmethod
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the bounding box, metres."""

    @abc.abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict with ``kind``; :func:`workspace_from_dict` inverts it."""

    @classmethod
    @abc.abstractmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Workspace":
        """Build (and validate) the workspace from :meth:`to_dict`'s output."""

    def nearest_boundary(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest boundary point ``(..., 2)`` and the outward normal there ``(..., 2)``.

        For points inside, the nearest wall of :meth:`walls`; for points outside, the point
        :meth:`clamp` returns.
        """
        p = np.asarray(points, dtype=float)
        distance, outward = self.walls(p)
        nearest = np.argmin(distance, axis=-1)
        normal = np.take_along_axis(outward, nearest[..., None, None], axis=-2)[..., 0, :]
        gap = np.take_along_axis(distance, nearest[..., None], axis=-1)[..., 0]
        return np.where(self.contains(p, 0.0)[..., None], p + gap[..., None] * normal,
                        self.clamp(p)), normal

    @property
    def extent(self) -> float:
        """The longer side of the bounding box, metres."""
        xmin, ymin, xmax, ymax = self.bounds()
        return max(xmax - xmin, ymax - ymin)


@dataclass(frozen=True)
class CircleWorkspace(Workspace):
    """A disc-shaped free space.

    Attributes:
        diameter: metres (thesis default 5 m).
        center: ``(x, y)`` of its centre, metres.
    """

    diameter: float = 5.0
    center: tuple[float, float] = (0.0, 0.0)
    kind: ClassVar[str] = "circle"

    def __post_init__(self) -> None:
        _check_positive("workspace.diameter", self.diameter)
        _check_point("workspace.center", self.center)

    @property
    def radius(self) -> float:
        """Half the diameter, metres."""
        return self.diameter / 2.0

    def _offsets(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float) - np.asarray(self.center, dtype=float)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        offset = self._offsets(points)
        return self.radius - np.hypot(offset[..., 0], offset[..., 1])

    def contains(self, points: np.ndarray, slack: float = BOUNDARY_TOLERANCE) -> np.ndarray:
        offset = self._offsets(points)
        return np.einsum("...c,...c->...", offset, offset) <= (self.radius + slack) ** 2

    def clamp(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        offset = self._offsets(points)
        distance = np.hypot(offset[..., 0], offset[..., 1])
        limit = self.radius - margin
        scale = np.where(distance > limit, limit / np.maximum(distance, 1e-300), 1.0)
        return np.asarray(self.center, dtype=float) + offset * scale[..., None]

    def walls(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        offset = self._offsets(points)
        distance = np.sqrt(np.einsum("...c,...c->...", offset, offset))
        outward = offset / np.maximum(distance, _TINY)[..., None]
        # at the centre every boundary point is nearest: take the +x one
        outward[distance < _TINY] = (1.0, 0.0)
        return np.maximum(self.radius - distance, 0.0)[..., None], outward[..., None, :]

    def outline(self, samples: int = 72) -> np.ndarray:
        angle = np.linspace(0.0, 2.0 * math.pi, samples + 1)
        cx, cy = self.center
        ring = np.column_stack([cx + self.radius * np.cos(angle), cy + self.radius * np.sin(angle)])
        ring[-1] = ring[0]  # closed exactly (sin 2 pi is not 0 in floating point)
        return ring

    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = self.center
        r = self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "circle", "diameter": self.diameter, "center": list(self.center)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "CircleWorkspace":
        return cls(diameter=_number(data, "diameter"), center=_center(data))


@dataclass(frozen=True)
class RectangleWorkspace(Workspace):
    """An axis-aligned rectangle, e.g. a hallway of ``width`` (along x) by ``height`` (along y).

    Attributes:
        width: extent along x, metres.
        height: extent along y, metres.
        center: ``(x, y)`` of its centre, metres.
    """

    width: float = 10.0
    height: float = 3.0
    center: tuple[float, float] = (0.0, 0.0)
    kind: ClassVar[str] = "rectangle"

    def __post_init__(self) -> None:
        _check_positive("workspace.width", self.width)
        _check_positive("workspace.height", self.height)
        _check_point("workspace.center", self.center)

    @property
    def _half(self) -> np.ndarray:
        return np.array([self.width / 2.0, self.height / 2.0])

    def _offsets(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float) - np.asarray(self.center, dtype=float)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        gap = self._half - np.abs(self._offsets(points))  # per axis, > 0 inside
        outside = np.minimum(gap, 0.0)
        return np.where(np.all(gap >= 0, axis=-1), np.min(gap, axis=-1),
                        -np.hypot(outside[..., 0], outside[..., 1]))

    def contains(self, points: np.ndarray, slack: float = BOUNDARY_TOLERANCE) -> np.ndarray:
        return np.all(np.abs(self._offsets(points)) <= self._half + slack, axis=-1)

    def clamp(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        center = np.asarray(self.center, dtype=float)
        half = self._half - margin
        return np.clip(np.asarray(points, dtype=float), center - half, center + half)

    def walls(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        offset = self._offsets(points)
        half = self._half
        # walls in the order left, bottom, right, top
        distance = np.concatenate([np.maximum(offset + half, 0.0),
                                   np.maximum(half - offset, 0.0)], axis=-1)
        outward = np.broadcast_to(_RECTANGLE_NORMALS, distance.shape + (2,))
        return distance, outward

    def outline(self, samples: int = 72) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.bounds()
        return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax], [xmin, ymin]],
                        dtype=float)

    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = self.center
        return (cx - self.width / 2, cy - self.height / 2, cx + self.width / 2, cy + self.height / 2)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "rectangle", "width": self.width, "height": self.height,
                "center": list(self.center)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RectangleWorkspace":
        return cls(width=_number(data, "width"), height=_number(data, "height"),
                   center=_center(data))


#: Outward normals of a rectangle's walls: left, bottom, right, top.
_RECTANGLE_NORMALS = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
_RECTANGLE_NORMALS.setflags(write=False)
#: Below this a vector has no direction, metres.
_TINY = 1e-9

#: Every workspace class by its ``kind``; :func:`workspace_from_dict` dispatches on it.
WORKSPACE_KINDS: dict[str, type[Workspace]] = {
    cls.kind: cls for cls in (CircleWorkspace, RectangleWorkspace)}


def workspace_from_dict(data: Mapping[str, Any]) -> Workspace:
    """Inverse of ``Workspace.to_dict``.

    Raises:
        InvalidScenario: for an unknown kind, a missing or malformed field.
    """
    if not isinstance(data, Mapping):
        raise InvalidScenario("workspace", data, "expected a mapping with a 'kind'")
    kind = data.get("kind")
    cls = WORKSPACE_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        known = " or ".join(repr(k) for k in WORKSPACE_KINDS)
        raise InvalidScenario("workspace.kind", kind, f"expected {known}")
    return cls.from_dict(data)


def _number(data: Mapping[str, Any], key: str) -> float:
    if key not in data:
        raise InvalidScenario(f"workspace.{key}", None, "missing field")
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidScenario(f"workspace.{key}", value, "expected a number")
    return float(value)


def _center(data: Mapping[str, Any]) -> tuple[float, float]:
    value = data.get("center", (0.0, 0.0))
    _check_point("workspace.center", value)
    return (float(value[0]), float(value[1]))


@dataclass(frozen=True)
class PolicyAssignment:
    """Which planner drives which agents, with which parameters.

    Attributes:
        planner: a name from the planner registry (``planners.registry.available()``).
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
        if not isinstance(self.workspace, Workspace):
            raise InvalidScenario("workspace", self.workspace, "expected a Workspace")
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
    owner = [-1] * n
    for k, assignment in enumerate(policies):
        validate_assignment(assignment.planner, assignment.params, field_prefix=f"policies[{k}]")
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
