"""The community's metric set for one robot in an episode (Francis et al., "Principles and
Guidelines for Evaluating Social Robot Navigation Algorithms", 2023, section on metrics).

Every function is vectorised numpy over samples and agents; units are metres, seconds, m/s,
m/s^2, m/s^3. Shapes: ``T`` samples, ``n`` agents; ``positions`` ``(T, n, 2)``, ``times``
``(T,)``. The *robot* is one agent, given by its index ``robot``; the *people* are the other
agents (or the indices ``others``).

**Which part of the run counts.** The robot's path metrics count the segments that end no
later than its arrival time (all segments if it never arrived), as
:func:`planners.metrics.counted_segments` does: time parked at the goal dilutes nothing.
Its *horizon* is the samples ``0 .. K`` with ``K`` the last counted sample.

**Kinematics by finite differences.** The velocity of segment ``k`` (samples ``k-1 -> k``) is
``v_k = (p_k - p_{k-1}) / (t_k - t_{k-1})``; the acceleration at sample ``k`` between segments
``k`` and ``k+1`` is ``a_k = (v_{k+1} - v_k) / ((t_{k+1} - t_{k-1}) / 2)``; the jerk between two
consecutive accelerations is ``j_k = (a_{k+1} - a_k) / (t_{k+1} - t_k)``. Min/avg/max are over
the magnitudes of the counted ones (the start from rest is the first velocity, never an
acceleration: an acceleration needs two counted segments, a jerk three).

**Distances to people** are between disc surfaces: centre distance minus both radii (negative
when the discs overlap). Distances to walls are from the robot's disc to the boundary:
``workspace.signed_distance(centre) - radius``.

The module imports nothing of the kernel (it is re-exported by :mod:`planners.metrics`);
workspaces and episodes are used through their public attributes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np

__all__ = [
    "PERSONAL_SPACE",
    "STALL_SPEED",
    "PROGRESS_WINDOW",
    "PROGRESS_MIN",
    "robot_horizon",
    "surface_gaps",
    "agent_collisions",
    "wall_collisions",
    "kinematics",
    "stalled_time",
    "failed_to_progress",
    "clearing_distances",
    "personal_space_fraction",
    "minimum_time_to_collision",
    "success_weighted_path_length",
    "SocialNavigationMetrics",
    "SOCIAL_METRIC_TABLE",
    "social_navigation_metrics",
    "CROWD_METRICS",
    "crowd_navigation_metrics",
]

#: Personal-space threshold of space compliance, metres between disc surfaces (Francis et al.).
PERSONAL_SPACE = 0.5
#: Below this speed (m/s) a robot that has not arrived is stalled.
STALL_SPEED = 0.05
#: Failure to progress: over any window of this many seconds before arrival ...
PROGRESS_WINDOW = 5.0
#: ... the robot got less than this many metres closer to its goal.
PROGRESS_MIN = 0.1
_SLACK = 1e-9


def check_positions(positions: np.ndarray) -> np.ndarray:
    """``positions`` as a float array ``(T, n, 2)`` (m); ``ValueError`` for another shape.
    Shared with :mod:`planners.metrics`."""
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise ValueError(f"positions must have shape (T, n, 2), got {pos.shape}")
    return pos


def _others(n: int, robot: int, others: Sequence[int] | None) -> np.ndarray:
    if not 0 <= robot < n:
        raise ValueError(f"robot index {robot} out of range (n={n})")
    if others is None:
        return np.array([j for j in range(n) if j != robot], dtype=int)
    out = np.asarray(list(others), dtype=int)
    if np.any(out == robot) or np.any((out < 0) | (out >= n)):
        raise ValueError(f"others {out.tolist()} must be agents other than the robot {robot}")
    return out


def robot_horizon(times: np.ndarray, arrival_time: float) -> int:
    """The last counted sample ``K``: the last sample no later than ``arrival_time`` (s), or
    ``T - 1`` when the robot never arrived (``arrival_time`` NaN)."""
    times = np.asarray(times, dtype=float)
    if not np.isfinite(arrival_time):
        return int(times.size - 1)
    return int(np.searchsorted(times, arrival_time + _SLACK, side="right") - 1)


def surface_gaps(positions: np.ndarray, radii: np.ndarray, robot: int,
                 others: Sequence[int] | None = None) -> np.ndarray:
    """Gap between the robot's disc and each person's, ``(T, m)`` metres (centre distance
    minus both radii; negative when overlapping), for the ``m`` people in ``others`` order."""
    pos = check_positions(positions)
    people = _others(pos.shape[1], robot, others)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (pos.shape[1],))
    offset = pos[:, people] - pos[:, robot:robot + 1]
    return np.hypot(offset[..., 0], offset[..., 1]) - (radii[robot] + radii[people])[None, :]


def agent_collisions(positions: np.ndarray, radii: np.ndarray, robot: int,
                     others: Sequence[int] | None = None) -> int:
    """Collisions of the robot with people: onsets of an overlap (gap < 0 at sample ``k`` and
    not at ``k - 1``, as :func:`planners.metrics.collision_onsets`), counted per person.
    A count, dimensionless."""
    overlap = surface_gaps(positions, radii, robot, others) < 0.0
    return int(np.count_nonzero(overlap[1:] & ~overlap[:-1]))


def wall_collisions(positions: np.ndarray, radius: float, workspace: Any, robot: int) -> int:
    """Collisions of the robot with the walls: onsets of its disc crossing the boundary
    (``workspace.signed_distance(centre) < radius`` at sample ``k`` and not at ``k - 1``).
    A count, dimensionless."""
    pos = check_positions(positions)
    inside = np.asarray(workspace.signed_distance(pos[:, robot]), dtype=float)
    touching = inside < float(radius)
    return int(np.count_nonzero(touching[1:] & ~touching[:-1]))


def kinematics(positions: np.ndarray, times: np.ndarray, robot: int,
               horizon: int | None = None) -> dict[str, np.ndarray]:
    """Magnitudes of the robot's velocity, acceleration and jerk over samples ``0 .. horizon``.

    Returns:
        ``{"speed": (K,) m/s, "acceleration": (K-1,) m/s^2, "jerk": (K-2,) m/s^3}`` (finite
        differences as in the module docstring; empty arrays where there are too few samples).
    """
    pos = check_positions(positions)[:, robot]
    times = np.asarray(times, dtype=float)
    end = pos.shape[0] - 1 if horizon is None else int(horizon)
    p, t = pos[:end + 1], times[:end + 1]
    dt = np.diff(t)
    v = np.diff(p, axis=0) / dt[:, None] if dt.size else np.zeros((0, 2))
    mid = (t[2:] - t[:-2]) / 2.0
    a = np.diff(v, axis=0) / mid[:, None] if v.shape[0] > 1 else np.zeros((0, 2))
    j = np.diff(a, axis=0) / dt[1:-1][:, None] if a.shape[0] > 1 else np.zeros((0, 2))
    return {"speed": np.hypot(v[:, 0], v[:, 1]), "acceleration": np.hypot(a[:, 0], a[:, 1]),
            "jerk": np.hypot(j[:, 0], j[:, 1])}


def stalled_time(positions: np.ndarray, times: np.ndarray, robot: int,
                 horizon: int | None = None, *, stall_speed: float = STALL_SPEED) -> float:
    """Seconds the robot moved slower than ``stall_speed`` (m/s) before its arrival: the sum of
    the durations of its counted segments whose speed is below the threshold."""
    speed = kinematics(positions, times, robot, horizon)["speed"]
    dt = np.diff(np.asarray(times, dtype=float))[:speed.size]
    return float(dt[speed < stall_speed].sum())


def failed_to_progress(positions: np.ndarray, times: np.ndarray, goals: np.ndarray, robot: int,
                       horizon: int | None = None, *, window: float = PROGRESS_WINDOW,
                       minimum: float = PROGRESS_MIN) -> bool:
    """Whether the robot, over some window of ``window`` seconds before its arrival, got less
    than ``minimum`` metres closer to its goal.

    Progress along segment ``k`` is ``|g - p_{k-1}| - |g - p_k|`` with ``g`` the goal pursued at
    sample ``k - 1`` (``goals`` ``(T, n, 2)``, or ``(n, 2)`` fixed), so a goal change is no
    progress and no regress. Windows run from sample ``i`` to the first sample ``k`` with
    ``t_k - t_i >= window``, ``k <= horizon``; a run shorter than one window never fails.
    """
    pos = check_positions(positions)[:, robot]
    times = np.asarray(times, dtype=float)
    goals = np.asarray(goals, dtype=float)
    goal = np.broadcast_to(goals[robot], pos.shape) if goals.ndim == 2 else goals[:, robot]
    end = pos.shape[0] - 1 if horizon is None else int(horizon)
    if end < 1:
        return False
    before = np.hypot(*(goal[:end] - pos[:end]).T)
    after = np.hypot(*(goal[:end] - pos[1:end + 1]).T)
    gained = np.concatenate([[0.0], np.cumsum(before - after)])  # (end + 1,) per sample
    t = times[:end + 1]
    stop = np.searchsorted(t, t + window - _SLACK, side="left")  # first k with t_k - t_i >= w
    valid = stop <= end
    if not np.any(valid):
        return False
    starts = np.flatnonzero(valid)
    return bool(np.any(gained[stop[starts]] - gained[starts] < minimum))


def clearing_distances(positions: np.ndarray, radius: float, workspace: Any, robot: int,
                       horizon: int | None = None) -> tuple[float, float]:
    """``(minimum, mean)`` distance from the robot's disc to the walls over samples
    ``0 .. horizon``, metres (``workspace.signed_distance(centre) - radius``; the mean is over
    samples)."""
    pos = check_positions(positions)
    end = pos.shape[0] - 1 if horizon is None else int(horizon)
    clear = np.asarray(workspace.signed_distance(pos[:end + 1, robot]), dtype=float) - radius
    return float(clear.min()), float(clear.mean())


def personal_space_fraction(gaps: np.ndarray, *, threshold: float = PERSONAL_SPACE) -> float:
    """Fraction of samples (dimensionless, ``[0, 1]``) at which some person's disc is closer to
    the robot's than ``threshold`` metres; ``gaps`` is :func:`surface_gaps` over the horizon,
    ``(K + 1, m)``. 0 without people."""
    gaps = np.asarray(gaps, dtype=float)
    if gaps.size == 0:
        return 0.0
    return float(np.mean(np.any(gaps < threshold, axis=1)))


def minimum_time_to_collision(positions: np.ndarray, times: np.ndarray, radii: np.ndarray,
                              robot: int, others: Sequence[int] | None = None,
                              horizon: int | None = None) -> float:
    """The smallest time to collision between the robot and a person, seconds.

    At every sample ``k >= 1`` up to ``horizon``, both keep their current velocity (that of
    segment ``k``); the time to collision is the least ``tau >= 0`` with
    ``|p + v tau| <= r_robot + r_person`` (``p``, ``v``: the person's position and velocity
    relative to the robot): 0 when the discs already overlap, ``inf`` when they never meet.
    """
    pos = check_positions(positions)
    times = np.asarray(times, dtype=float)
    n = pos.shape[1]
    people = _others(n, robot, others)
    end = pos.shape[0] - 1 if horizon is None else int(horizon)
    if end < 1 or people.size == 0:
        return math.inf
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (n,))
    vel = np.diff(pos[:end + 1], axis=0) / np.diff(times[:end + 1])[:, None, None]  # (K, n, 2)
    p = pos[1:end + 1, people] - pos[1:end + 1, robot:robot + 1]
    v = vel[:, people] - vel[:, robot:robot + 1]
    reach = (radii[robot] + radii[people])[None, :]
    a = np.einsum("kmc,kmc->km", v, v)
    b = 2.0 * np.einsum("kmc,kmc->km", p, v)
    c = np.einsum("kmc,kmc->km", p, p) - reach ** 2
    disc = b * b - 4.0 * a * c
    closing = (a > 0) & (b < 0) & (disc >= 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * np.where(a > 0, a, 1.0))
        tau = np.where(closing, root, np.inf)
    tau = np.where(c <= 0, 0.0, tau)
    return float(tau.min())


def success_weighted_path_length(success: bool, shortest: float, travelled: float) -> float:
    """SPL of one episode (Anderson et al. 2018): ``S * l / max(p, l)``, dimensionless in
    ``[0, 1]``, with ``S`` 1 for a success, ``l`` the shortest path length (m) and ``p`` the
    length travelled (m). 1 for an immediate success (``l = p = 0``)."""
    if not success:
        return 0.0
    longest = max(travelled, shortest)
    return 1.0 if longest <= 0 else float(shortest / longest)


@dataclass(frozen=True)
class SocialNavigationMetrics:
    """The metric set of one robot in one episode (see :data:`SOCIAL_METRIC_TABLE`)."""

    success: bool
    agent_collisions: int
    wall_collisions: int
    timeout: bool
    failure_to_progress: bool
    stalled_time: float
    time: float | None
    path_length: float
    spl: float
    velocity_min: float | None
    velocity_avg: float | None
    velocity_max: float | None
    acceleration_min: float | None
    acceleration_avg: float | None
    acceleration_max: float | None
    jerk_min: float | None
    jerk_avg: float | None
    jerk_max: float | None
    clearing_distance_min: float
    clearing_distance_avg: float
    personal_space_violation: float
    space_compliance: float
    minimum_distance_to_person: float | None
    minimum_time_to_collision: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``None`` for undefined or infinite values)."""
        return asdict(self)


#: ``(name, definition, unit)`` of every field of :class:`SocialNavigationMetrics`.
SOCIAL_METRIC_TABLE: tuple[tuple[str, str, str], ...] = (
    ("success", "arrived before the time limit with no collision (agents or walls)", "bool"),
    ("agent_collisions", "onsets of an overlap of the robot's disc with a person's", "count"),
    ("wall_collisions", "onsets of the robot's disc crossing the workspace boundary", "count"),
    ("timeout", "not arrived when the run ended (time limit)", "bool"),
    ("failure_to_progress", f"some {PROGRESS_WINDOW:g} s window before arrival with less than "
                            f"{PROGRESS_MIN:g} m of progress to the goal", "bool"),
    ("stalled_time", f"time before arrival moving slower than {STALL_SPEED:g} m/s", "s"),
    ("time", "time to reach the goal (None if never)", "s"),
    ("path_length", "length travelled until arrival", "m"),
    ("spl", "success x shortest / max(travelled, shortest); shortest = straight start-goal line "
            "(a convex, obstacle-free workspace)", "1"),
    ("velocity_min/avg/max", "speed of each counted segment", "m/s"),
    ("acceleration_min/avg/max", "|dv| / dt between consecutive counted segments", "m/s^2"),
    ("jerk_min/avg/max", "|da| / dt between consecutive accelerations", "m/s^3"),
    ("clearing_distance_min/avg", "robot disc to the nearest wall, over the samples until "
                                  "arrival", "m"),
    ("personal_space_violation", f"fraction of samples with a person's disc within "
                                 f"{PERSONAL_SPACE:g} m of the robot's", "1"),
    ("space_compliance", "1 - personal_space_violation", "1"),
    ("minimum_distance_to_person", "least gap between the robot's and a person's disc "
                                   "(negative: overlap)", "m"),
    ("minimum_time_to_collision", "least time to contact at constant velocities (None: never)",
     "s"),
)


def _stats(values: np.ndarray) -> tuple[float | None, float | None, float | None]:
    if values.size == 0:
        return None, None, None
    return float(values.min()), float(values.mean()), float(values.max())


def social_navigation_metrics(episode: Any, robot: int, *, others: Sequence[int] | None = None,
                              personal_space: float = PERSONAL_SPACE,
                              stall_speed: float = STALL_SPEED,
                              progress_window: float = PROGRESS_WINDOW,
                              progress_min: float = PROGRESS_MIN) -> SocialNavigationMetrics:
    """The whole metric set of agent ``robot`` in an :class:`~planners.episode.Episode`.

    Args:
        episode: the run (its ``times``, ``positions``, ``goals``, ``arrival_times`` and
            ``scenario.radii`` / ``scenario.workspace``).
        robot: the robot's agent index.
        others: the people's indices (default: every other agent).
        personal_space, stall_speed, progress_window, progress_min: the thresholds (m, m/s,
            s, m), by default Francis et al.'s 0.5 m and this module's constants.
    """
    pos, times = check_positions(episode.positions), np.asarray(episode.times, dtype=float)
    radii = np.asarray(episode.scenario.radii, dtype=float)
    workspace = episode.scenario.workspace
    arrival = float(episode.arrival_times[robot])
    arrived = bool(np.isfinite(arrival))
    horizon = robot_horizon(times, arrival)
    gaps = surface_gaps(pos[:horizon + 1], radii, robot, others)
    hits = agent_collisions(pos[:horizon + 1], radii, robot, others)
    walls = wall_collisions(pos[:horizon + 1], radii[robot], workspace, robot)
    kin = kinematics(pos, times, robot, horizon)
    length = float(kin["speed"] @ np.diff(times[:horizon + 1])) if horizon > 0 else 0.0
    success = arrived and hits == 0 and walls == 0
    goal = np.asarray(episode.goals, dtype=float)[-1, robot]
    shortest = float(np.hypot(*(goal - pos[0, robot])))
    clear_min, clear_avg = clearing_distances(pos, radii[robot], workspace, robot, horizon)
    violation = personal_space_fraction(gaps, threshold=personal_space)
    ttc = minimum_time_to_collision(pos, times, radii, robot, others, horizon)
    v, a, j = _stats(kin["speed"]), _stats(kin["acceleration"]), _stats(kin["jerk"])
    return SocialNavigationMetrics(
        success=success, agent_collisions=hits, wall_collisions=walls, timeout=not arrived,
        failure_to_progress=failed_to_progress(pos, times, episode.goals, robot, horizon,
                                               window=progress_window, minimum=progress_min),
        stalled_time=stalled_time(pos, times, robot, horizon, stall_speed=stall_speed),
        time=arrival if arrived else None, path_length=length,
        spl=success_weighted_path_length(success, shortest, length),
        velocity_min=v[0], velocity_avg=v[1], velocity_max=v[2],
        acceleration_min=a[0], acceleration_avg=a[1], acceleration_max=a[2],
        jerk_min=j[0], jerk_avg=j[1], jerk_max=j[2],
        clearing_distance_min=clear_min, clearing_distance_avg=clear_avg,
        personal_space_violation=violation, space_compliance=1.0 - violation,
        minimum_distance_to_person=float(gaps.min()) if gaps.size else None,
        minimum_time_to_collision=ttc if math.isfinite(ttc) else None)


#: The numbers :func:`crowd_navigation_metrics` returns, each a mean over the robots counted:
#: every numeric field of :class:`SocialNavigationMetrics` (booleans as fractions in ``[0, 1]``,
#: counts as means per robot) and ``agent_success``.
CROWD_METRICS: tuple[str, ...] = tuple(
    name for name in SocialNavigationMetrics.__dataclass_fields__) + ("agent_success", "agent_spl")


def crowd_navigation_metrics(episode: Any, robots: Sequence[int] | None = None,
                             **thresholds: float) -> dict[str, float | None]:
    """The metric set of a crowd in which every agent is a robot: each agent of ``robots``
    (default: all) is scored by :func:`social_navigation_metrics` with every other agent as the
    people, and each metric is averaged over those robots.

    Booleans become fractions of robots (``success`` 0.5: half of them succeeded), counts mean
    counts per robot; undefined values (``time`` of a robot that never arrived, ``None``) are
    left out of their mean, and a metric undefined for every robot is ``None``.

    ``agent_success`` and ``agent_spl`` are OUR ADDITIONS, not Francis et al.'s metrics: success
    (arrived with no collision) and SPL with collisions between agents only, walls ignored.
    They exist for scenarios whose starts and goals lie on the workspace's boundary (the
    thesis' antipodal circle, section 5.3.1.1), where every arrival touches the wall by
    construction, so ``success`` and ``spl`` read 0.

    ``thresholds`` pass on to :func:`social_navigation_metrics`. The loop is over robots (one
    vectorised metric set each): a few milliseconds for six agents, a small fraction of the
    simulation that produced the episode.
    """
    n = int(np.asarray(episode.positions).shape[1])
    chosen = list(range(n)) if robots is None else [int(r) for r in robots]
    sets = [social_navigation_metrics(episode, robot, **thresholds) for robot in chosen]
    pos, goals = np.asarray(episode.positions, dtype=float), np.asarray(episode.goals, dtype=float)
    shortest = np.hypot(*(goals[-1, chosen] - pos[0, chosen]).T)  # (robots,) m
    agent_success = [m.time is not None and m.agent_collisions == 0 for m in sets]
    means: dict[str, float | None] = {}
    for name in CROWD_METRICS:
        if name == "agent_success":
            values = [float(ok) for ok in agent_success]
        elif name == "agent_spl":
            values = [success_weighted_path_length(ok, float(l), m.path_length)
                      for ok, l, m in zip(agent_success, shortest, sets)]
        else:
            values = [float(getattr(m, name)) for m in sets if getattr(m, name) is not None]
        means[name] = float(np.mean(values)) if values else None
    return means
