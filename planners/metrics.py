"""Quality measures of a multi-agent execution (thesis section 5.3.1.2 and common benchmarks).

Every function is pure numpy and vectorised over agents. Units: metres, seconds, radians.
Shapes: ``T`` samples, ``n`` agents; ``positions`` is ``(T, n, 2)``, ``times`` is ``(T,)``.

**Segments and what counts.** Between samples ``k-1`` and ``k`` (``k = 1..T-1``) agent ``i``
moves along the straight *segment* ``k``; the ``(T-1, n)`` boolean ``counted`` mask says which
segments count for an agent's path metrics. :func:`counted_segments` builds the standard mask:
only segments that end no later than the agent's arrival time count (all of them for an agent
that never arrived), so the time an agent spends parked at its goal never dilutes its
averages. Pair metrics (clearance) and the braid use every sample: a parked agent is still an
obstacle and still a strand.

**Path irregularity** (after Guzzi et al., "Human-friendly robot navigation in dynamic
environments", ICRA 2013, ref. [57] of the thesis; the thesis defines it as "the total amount
of unnecessary rotation (divergence of agent's heading from its direction to its destination)
per unit path length, averaged per agent"). Let ``theta`` be the agent's heading (direction of
motion) and ``phi`` the direction from the agent to its goal; the *divergence* is
``delta = wrap(theta - phi)`` in ``(-pi, pi]``. An agent walking straight at its goal keeps
``delta = 0``; every rotation that makes it diverge (or that brings it back) is unnecessary.
The unnecessary rotation is the total variation of ``delta`` along the path, starting from
``delta = 0`` (an agent at rest may start facing its goal)::

    U_i  = TV(delta_i) = sum over the path of |d delta_i|                     [rad]
    PI_i = U_i / L_i,    L_i = travelled length                               [rad/m]

evaluated exactly for the sampled (piecewise-linear) path: along segment ``k`` the heading is
constant and the goal direction turns monotonically, contributing
``|wrap(delta_end_k - delta_start_k)|``; at the sample between two segments the heading turns
while the goal direction stays, contributing ``|wrap(delta_start_{k+1} - delta_end_k)|``; the
first moving segment contributes ``|delta_start_1|``. The value is a property of the
geometric path, independent of how finely it is sampled. Stationary segments (shorter than
``min_step``) carry the previous heading; when the goal changes between segments the
divergence is measured against the goal pursued in each segment, so turning to face a new
goal is not unnecessary. The episode's value is the mean of ``PI_i`` over agents that moved.
Examples: a straight line has ``PI = 0``; the detour ``(0,0) -> (1,1) -> (2,0)`` to the goal
``(2,0)`` has ``U = pi/4 + pi/4 + pi/2 = pi`` and ``PI = pi / (2 sqrt 2) = 1.11 rad/m``.

**Three readings of "unnecessary rotation".** The thesis' words admit three measures, all
here, each named in :data:`PATH_IRREGULARITY_READINGS` and reported by the chapter-5 study
beside the thesis' Table 5.1:

* ``"divergence_variation"`` (:func:`path_irregularity`, the study's ``path_irregularity``):
  the total variation of the divergence ``delta`` per metre, above; rad/m.
* ``"excess_turning"`` (:func:`turning_rate`): how much the heading itself turns, beyond the
  turn the most direct path needs (none, for an agent that starts facing a fixed goal), per
  metre: Guzzi et al.'s "total rotation minus the rotation needed on the most direct path";
  rad/m. It ignores how the goal direction drifts as the agent moves off the straight line.
* ``"mean_divergence"`` (:func:`mean_divergence`): the divergence itself integrated along the
  path, ``int |delta| ds / L``: how far, on average per metre walked, the heading points away
  from the goal; rad. It counts a steady detour fully, where the two rates count only turns.

For the detour above: divergence variation 1.11 rad/m, excess turning
``(pi/4 + pi/2) / (2 sqrt 2) = 0.83`` rad/m, mean divergence (trapezoid per segment:
``|delta|`` goes from pi/4 to pi/2 along the first leg and is 0 along the second)
``(3 pi / 8) sqrt 2 / (2 sqrt 2) = 3 pi / 16 = 0.589`` rad.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from planners.jsonsafe import finite_or_none
from planners.social_metrics import check_positions
from planners.topology.braids import DEFAULT_PROJECTION_ANGLE, Braid

__all__ = [
    "counted_segments",
    "path_lengths",
    "path_irregularity",
    "turning_rate",
    "mean_divergence",
    "PATH_IRREGULARITY_READINGS",
    "path_efficiency",
    "average_acceleration",
    "energy",
    "minimum_clearance",
    "collision_onsets",
    "times_to_goal",
    "experiment_time",
    "topological_complexity",
    "episode_metrics",
]

#: Segments shorter than this (metres) are "stationary": they have no heading.
MIN_STEP = 1e-9
#: Slack (seconds) when comparing sample times with arrival times.
TIME_SLACK = 1e-9


def _counted_or_all(counted: np.ndarray | None, pos: np.ndarray) -> np.ndarray:
    shape = (pos.shape[0] - 1, pos.shape[1])
    if counted is None:
        return np.ones(shape, dtype=bool)
    counted = np.asarray(counted, dtype=bool)
    if counted.shape != shape:
        raise ValueError(f"counted must have shape (T-1, n) = {shape}, got {counted.shape}")
    return counted


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``(-pi, pi]``, radians."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _nanmean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else math.nan


def counted_segments(times: np.ndarray, arrival_times: np.ndarray) -> np.ndarray:
    """Which segments count for each agent's path metrics: ``(T-1, n)`` bool.

    Segment ``k`` (row ``k-1``, from sample ``k-1`` to ``k``) counts for agent ``i`` when it ends
    no later than the agent's arrival, ``times[k] <= arrival_times[i]``, or when the agent never
    arrived (``arrival_times[i]`` is NaN).

    Args:
        times: ``(T,)`` seconds. arrival_times: ``(n,)`` seconds, NaN if never.
    """
    times = np.asarray(times, dtype=float)
    arrival = np.asarray(arrival_times, dtype=float)
    limit = np.where(np.isnan(arrival), np.inf, arrival + TIME_SLACK)
    return times[1:, None] <= limit[None, :]


def path_lengths(positions: np.ndarray, counted: np.ndarray | None = None) -> np.ndarray:
    """Travelled distance of each agent over its counted segments: ``(n,)`` metres."""
    pos = check_positions(positions)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2)
    return np.where(_counted_or_all(counted, pos), step, 0.0).sum(axis=0)


def path_irregularity(positions: np.ndarray, goals: np.ndarray,
                      counted: np.ndarray | None = None, *,
                      min_step: float = MIN_STEP) -> np.ndarray:
    """Path irregularity of each agent: unnecessary rotation per unit path length, ``(n,)`` rad/m.

    ``PI_i = TV(delta_i) / L_i`` with ``delta = wrap(heading - direction to goal)``, exactly as
    defined in the module docstring. NaN for an agent that did not move.

    Args:
        positions: ``(T, n, 2)`` metres.
        goals: ``(n, 2)`` fixed goals, or ``(T, n, 2)`` the goal pursued at each sample (the goal
            of segment ``k`` is ``goals[k-1]``, the one the step was planned for), metres.
        counted: ``(T-1, n)`` bool, the segments that count (default: all).
        min_step: segments shorter than this (metres) are stationary and have no heading.
    """
    pos = check_positions(positions)
    T, n, _ = pos.shape
    counted = _counted_or_all(counted, pos)
    goals = np.asarray(goals, dtype=float)
    if goals.shape == (n, 2):
        goal_of_segment = np.broadcast_to(goals, (T - 1, n, 2))
    elif goals.shape == (T, n, 2):
        goal_of_segment = goals[:-1]
    else:
        raise ValueError(f"goals must have shape (n, 2) or (T, n, 2), got {goals.shape}")
    if T < 2:
        return np.full(n, np.nan)
    start, end = pos[:-1], pos[1:]  # (T-1, n, 2)
    step = end - start
    length = np.hypot(step[..., 0], step[..., 1])
    moving = (length > min_step) & counted
    heading = np.where(moving, np.arctan2(step[..., 1], step[..., 0]), np.nan)
    # Stationary segments carry the last heading forward (none yet: they face the goal).
    rows = np.where(moving, np.arange(T - 1)[:, None], 0)
    np.maximum.accumulate(rows, axis=0, out=rows)
    carried = heading[rows, np.arange(n)[None, :]]
    to_goal_start = goal_of_segment - start
    to_goal_end = goal_of_segment - end
    dist_start = np.hypot(to_goal_start[..., 0], to_goal_start[..., 1])
    dist_end = np.hypot(to_goal_end[..., 0], to_goal_end[..., 1])
    phi_start = np.arctan2(to_goal_start[..., 1], to_goal_start[..., 0])
    phi_end = np.arctan2(to_goal_end[..., 1], to_goal_end[..., 0])
    delta_start = np.where(np.isnan(carried) | (dist_start <= 0.0), 0.0,
                           _wrap(carried - phi_start))
    # On the goal the direction to it is undefined: no drift along that segment.
    delta_end = np.where(np.isnan(carried), 0.0,
                         np.where(dist_end <= 0.0, delta_start, _wrap(carried - phi_end)))
    previous_end = np.vstack([np.zeros((1, n)), delta_end[:-1]])
    turning = np.abs(_wrap(delta_start - previous_end))  # at the sample before segment k
    drift = np.abs(_wrap(delta_end - delta_start))  # along segment k
    unnecessary = np.where(counted, turning + drift, 0.0).sum(axis=0)
    travelled = np.where(counted, length, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(travelled > 0.0, unnecessary / np.where(travelled > 0, travelled, 1.0),
                        np.nan)


def turning_rate(positions: np.ndarray, goals: np.ndarray, counted: np.ndarray | None = None,
                 *, min_step: float = MIN_STEP) -> np.ndarray:
    """Total heading change per unit path length, ``(n,)`` rad/m (a companion of irregularity).

    ``sum |wrap(theta_{k+1} - theta_k)| / L`` over the moving counted segments, plus the first
    turn from the direction to the goal: Guzzi et al.'s "total rotation minus the rotation
    needed on the most direct path" for agents that may start facing their goal. Unlike
    :func:`path_irregularity` it ignores how the goal direction drifts along the path. NaN for
    an agent that did not move.

    Args:
        positions: ``(T, n, 2)`` metres. goals: ``(n, 2)`` or ``(T, n, 2)`` metres.
        counted: ``(T-1, n)`` bool (default: all). min_step: metres.
    """
    pos = check_positions(positions)
    T, n, _ = pos.shape
    counted = _counted_or_all(counted, pos)
    if T < 2:
        return np.full(n, np.nan)
    goals = np.asarray(goals, dtype=float)
    goal_at_start = goals if goals.shape == (n, 2) else goals[0]
    step = np.diff(pos, axis=0)
    length = np.hypot(step[..., 0], step[..., 1])
    moving = (length > min_step) & counted
    heading = np.arctan2(step[..., 1], step[..., 0])
    to_goal = goal_at_start - pos[0]
    total = np.zeros(n)
    for i in range(n):  # one pass per agent over its moving segments (n is small)
        h = heading[moving[:, i], i]
        if h.size:
            first = _wrap(h[0] - math.atan2(to_goal[i, 1], to_goal[i, 0]))
            total[i] = abs(first) + np.abs(_wrap(np.diff(h))).sum()
    travelled = np.where(counted, length, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(travelled > 0.0, total / np.where(travelled > 0, travelled, 1.0), np.nan)


def mean_divergence(positions: np.ndarray, goals: np.ndarray, counted: np.ndarray | None = None,
                    *, min_step: float = MIN_STEP) -> np.ndarray:
    """Divergence of the heading from the goal direction, integrated along the path per metre.

    ``int |delta| ds / L``, ``(n,)`` rad, with ``delta = wrap(heading - direction to goal)`` as
    in :func:`path_irregularity`; along each moving counted segment ``|delta|`` is averaged
    between its ends (trapezoid) and weighted by the segment's length. 0 for a straight walk to
    the goal, ``pi/2`` for a walk perpendicular to the goal direction. NaN for an agent that
    did not move.

    Args:
        positions: ``(T, n, 2)`` metres. goals: ``(n, 2)`` or ``(T, n, 2)`` (the goal of segment
            ``k`` is ``goals[k-1]``), metres. counted: ``(T-1, n)`` bool (default: all).
        min_step: segments shorter than this (metres) have no heading and weigh nothing.
    """
    pos = check_positions(positions)
    T, n, _ = pos.shape
    counted = _counted_or_all(counted, pos)
    if T < 2:
        return np.full(n, np.nan)
    goals = np.asarray(goals, dtype=float)
    goal_of_segment = (np.broadcast_to(goals, (T - 1, n, 2)) if goals.shape == (n, 2)
                       else goals[:-1])
    start, end = pos[:-1], pos[1:]
    step = end - start
    length = np.hypot(step[..., 0], step[..., 1])
    moving = (length > min_step) & counted
    heading = np.arctan2(step[..., 1], step[..., 0])
    to_start = goal_of_segment - start
    to_end = goal_of_segment - end
    d_start = np.abs(_wrap(heading - np.arctan2(to_start[..., 1], to_start[..., 0])))
    on_goal = np.hypot(to_end[..., 0], to_end[..., 1]) <= 0.0
    d_end = np.where(on_goal, d_start,
                     np.abs(_wrap(heading - np.arctan2(to_end[..., 1], to_end[..., 0]))))
    integral = np.where(moving, 0.5 * (d_start + d_end) * length, 0.0).sum(axis=0)
    travelled = np.where(counted, length, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(travelled > 0.0, integral / np.where(travelled > 0, travelled, 1.0),
                        np.nan)


#: The three readings of the thesis' path irregularity, by name: (function, unit, what it is).
PATH_IRREGULARITY_READINGS: dict[str, tuple[Any, str, str]] = {
    "divergence_variation": (path_irregularity, "rad/m",
                             "total variation of heading minus goal direction, per metre"),
    "excess_turning": (turning_rate, "rad/m",
                       "heading turned beyond the necessary turn, per metre"),
    "mean_divergence": (mean_divergence, "rad",
                        "divergence from the goal direction integrated along the path, per metre"),
}


def path_efficiency(positions: np.ndarray, counted: np.ndarray | None = None) -> np.ndarray:
    """Straight-line distance over travelled distance, ``(n,)`` dimensionless in ``[0, 1]``.

    The straight line joins the agent's first position and its position at the end of its
    last counted segment (its arrival point, with :func:`counted_segments`). NaN for an agent
    that did not move. (:func:`episode_metrics` reports NaN for agents that never arrived.)
    """
    pos = check_positions(positions)
    counted = _counted_or_all(counted, pos)
    n = pos.shape[1]
    travelled = path_lengths(pos, counted)
    last = np.where(counted.any(axis=0), counted.shape[0] - np.argmax(counted[::-1], axis=0), 0)
    displacement = np.linalg.norm(pos[last, np.arange(n)] - pos[0], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(travelled > 0.0,
                        displacement / np.where(travelled > 0, travelled, 1.0), np.nan)


def _segment_velocities(pos: np.ndarray, times: np.ndarray) -> np.ndarray:
    times = np.asarray(times, dtype=float)
    if times.shape != (pos.shape[0],):
        raise ValueError(f"times must have shape (T,) = ({pos.shape[0]},), got {times.shape}")
    return np.diff(pos, axis=0) / np.diff(times)[:, None, None]


def average_acceleration(positions: np.ndarray, times: np.ndarray,
                         counted: np.ndarray | None = None) -> np.ndarray:
    """Mean magnitude of acceleration of each agent, ``(n,)`` m/s^2.

    The velocity of segment ``k`` is its displacement over its duration; the acceleration
    between consecutive counted segments ``k`` and ``k+1`` is
    ``|v_{k+1} - v_k| / ((t_{k+1} - t_{k-1}) / 2)``. The start from rest (before segment 1) is
    not counted: it is the same for every planner. NaN with fewer than two counted segments.
    """
    pos = check_positions(positions)
    counted = _counted_or_all(counted, pos)
    times = np.asarray(times, dtype=float)
    n = pos.shape[1]
    if pos.shape[0] < 3:
        return np.full(n, np.nan)
    v = _segment_velocities(pos, times)  # (T-1, n, 2)
    dv = np.linalg.norm(np.diff(v, axis=0), axis=2)  # (T-2, n)
    mid = (times[2:] - times[:-2]) / 2.0  # (T-2,)
    both = counted[1:] & counted[:-1]
    total = np.where(both, dv / mid[:, None], 0.0).sum(axis=0)
    count = both.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def energy(positions: np.ndarray, times: np.ndarray,
           counted: np.ndarray | None = None) -> np.ndarray:
    """Integral of squared speed over the counted segments, ``(n,)`` m^2/s.

    ``E_i = sum_k |v_k|^2 (t_k - t_{k-1})``; constant speed ``s`` for ``tau`` seconds gives
    ``s^2 tau`` (kinetic energy per half unit mass, integrated over time).
    """
    pos = check_positions(positions)
    counted = _counted_or_all(counted, pos)
    times = np.asarray(times, dtype=float)
    if pos.shape[0] < 2:
        return np.zeros(pos.shape[1])
    v = _segment_velocities(pos, times)
    speed2 = np.einsum("tnc,tnc->tn", v, v)
    return np.where(counted, speed2 * np.diff(times)[:, None], 0.0).sum(axis=0)


def minimum_clearance(positions: np.ndarray, radii: np.ndarray) -> tuple[float, int, int, int]:
    """The smallest gap between two discs over all samples.

    Returns:
        ``(clearance, sample, i, j)``: centre distance minus both radii, metres (negative when
        discs overlap), at which sample and between which agents ``i < j``. ``(inf, -1, -1, -1)``
        with fewer than two agents.
    """
    pos = check_positions(positions)
    n = pos.shape[1]
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (n,))
    if n < 2 or pos.shape[0] == 0:
        return math.inf, -1, -1, -1
    iu, ju = np.triu_indices(n, 1)
    diff = pos[:, iu] - pos[:, ju]  # (T, P, 2)
    gap = np.hypot(diff[..., 0], diff[..., 1]) - (radii[iu] + radii[ju])[None, :]
    k, p = np.unravel_index(int(np.argmin(gap)), gap.shape)
    return float(gap[k, p]), int(k), int(iu[p]), int(ju[p])


def collision_onsets(positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Where two discs begin to overlap: the collisions of a run.

    Discs ``i`` and ``j`` overlap at a sample when their centre distance is less than
    ``radii[i] + radii[j]``; a collision is the *onset* of an overlap: they overlap at sample
    ``k`` and did not at sample ``k - 1``. Overlaps already present at sample 0 are not onsets.
    This is the one definition: :class:`planners.sim.Simulation` records
    ``Episode.collisions`` with it (one step at a time, on samples ``k-1, k``) and the live
    sandbox counts collisions with it.

    Args:
        positions: ``(T, n, 2)`` disc centres, metres.
        radii: ``(n,)`` disc radii, metres (a scalar applies to every disc).

    Returns:
        ``(m, 3)`` int64 rows ``[sample, i, j]`` with ``i < j`` and ``sample >= 1``, ordered by
        sample, then ``i``, then ``j``; ``(0, 3)`` with fewer than two samples or agents.
    """
    pos = check_positions(positions)
    samples, n = pos.shape[0], pos.shape[1]
    if n < 2 or samples < 2:
        return np.zeros((0, 3), dtype=np.int64)
    radii = np.asarray(radii, dtype=float)
    if radii.shape != (n,):
        radii = np.broadcast_to(radii, (n,))
    iu, ju = _pairs(n)
    diff = pos[:, iu] - pos[:, ju]  # (T, P, 2)
    overlap = np.hypot(diff[..., 0], diff[..., 1]) < radii[iu] + radii[ju]
    k, pair = np.nonzero(overlap[1:] & ~overlap[:-1])
    if k.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    return np.column_stack([k + 1, iu[pair], ju[pair]]).astype(np.int64)


@functools.lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(iu, ju)``: the ``n (n - 1) / 2`` pairs ``i < j`` in row-major order (read-only)."""
    iu, ju = np.triu_indices(n, 1)
    iu.setflags(write=False)
    ju.setflags(write=False)
    return iu, ju


def times_to_goal(arrival_times: np.ndarray) -> np.ndarray:
    """Seconds from the start to each agent's arrival, ``(n,)``, NaN if it never arrived."""
    return np.asarray(arrival_times, dtype=float).copy()


def experiment_time(times: np.ndarray) -> float:
    """Seconds from the start to the last sample: when everyone arrived, or the time limit."""
    times = np.asarray(times, dtype=float)
    return float(times[-1] - times[0]) if times.size else 0.0


def topological_complexity(positions: np.ndarray, times: np.ndarray,
                           angle: float = DEFAULT_PROJECTION_ANGLE) -> float:
    """Complexity index of the braid of the trajectories (dimensionless, base 2).

    The braid is the projection on the global ``x``-``t`` plane (``angle = 0``), as in the
    thesis (BraidLab's ``braid(XY, 0)``); on an exact tie of projected coordinates the angle is
    perturbed by at most a few micro-radians.
    """
    braid = Braid.from_trajectories(positions, times, angle, perturb_on_coincidence=True)
    return float(braid.complexity())



def _json_list(values: np.ndarray) -> list[Any]:
    return [finite_or_none(v) for v in np.asarray(values, dtype=float).tolist()]


def episode_metrics(episode: Any, *, angle: float = DEFAULT_PROJECTION_ANGLE,
                    braid: Any | None = None) -> dict[str, Any]:
    """Every measure of one :class:`~planners.episode.Episode`, JSON-ready.

    NaN and infinities become ``None``. Per-agent lists have length ``n``; means are over the
    agents with a defined value.

    Args:
        episode: the run.
        angle: projection angle of the braid, radians (0: the thesis' ``x``-``t`` plane).
        braid: a :class:`~planners.topology.Braid` already computed for this episode at
            ``angle`` (the braid is then not recomputed).

    Returns:
        ``n``; ``complexity`` (braid complexity index) and ``braid_word``;
        ``path_irregularity`` (rad/m, mean) and ``path_irregularity_per_agent``;
        ``turning_rate`` (rad/m, mean) and ``turning_rate_per_agent``; ``mean_divergence``
        (rad, mean) and ``mean_divergence_per_agent`` (the three readings of
        :data:`PATH_IRREGULARITY_READINGS`);
        ``path_efficiency`` (mean over arrived agents) and ``..._per_agent`` (None if not
        arrived); ``average_acceleration`` (m/s^2), ``energy`` (m^2/s), ``path_length`` (m),
        each as a mean and per agent; ``minimum_clearance`` (m) with
        ``minimum_clearance_at`` ``[sample, i, j]``; ``time_to_goal`` (s per agent, None if
        never) and ``mean_time_to_goal``; ``experiment_time`` (s); ``arrivals`` (count),
        ``success`` (everyone arrived without collision) and ``collisions`` (count of
        contact onsets).
    """
    positions, times = episode.positions, episode.times
    counted = counted_segments(times, episode.arrival_times)
    arrived = np.isfinite(episode.arrival_times)
    if braid is None:
        braid = Braid.from_trajectories(positions, times, angle,
                                                 perturb_on_coincidence=True)
    irregularity = path_irregularity(positions, episode.goals, counted)
    turning = turning_rate(positions, episode.goals, counted)
    divergence = mean_divergence(positions, episode.goals, counted)
    efficiency = np.where(arrived, path_efficiency(positions, counted), np.nan)
    acceleration = average_acceleration(positions, times, counted)
    work = energy(positions, times, counted)
    length = path_lengths(positions, counted)
    clearance, k, i, j = minimum_clearance(positions, episode.scenario.radii)
    ttg = times_to_goal(episode.arrival_times)
    return {
        "n": int(episode.n),
        "complexity": float(braid.complexity()),
        "braid_word": [int(g) for g in braid.word],
        "path_irregularity": finite_or_none(_nanmean(irregularity)),
        "path_irregularity_per_agent": _json_list(irregularity),
        "turning_rate": finite_or_none(_nanmean(turning)),
        "turning_rate_per_agent": _json_list(turning),
        "mean_divergence": finite_or_none(_nanmean(divergence)),
        "mean_divergence_per_agent": _json_list(divergence),
        "path_efficiency": finite_or_none(_nanmean(efficiency)),
        "path_efficiency_per_agent": _json_list(efficiency),
        "average_acceleration": finite_or_none(_nanmean(acceleration)),
        "average_acceleration_per_agent": _json_list(acceleration),
        "energy": finite_or_none(_nanmean(work)),
        "energy_per_agent": _json_list(work),
        "path_length": finite_or_none(_nanmean(length)),
        "path_length_per_agent": _json_list(length),
        "minimum_clearance": finite_or_none(clearance),
        "minimum_clearance_at": [k, i, j],
        "time_to_goal": _json_list(ttg),
        "mean_time_to_goal": finite_or_none(_nanmean(ttg)),
        "experiment_time": experiment_time(times),
        "arrivals": int(arrived.sum()),
        "success": bool(episode.success),
        "collisions": int(episode.collisions.shape[0]),
    }


# ----------------------------------------------------------------------------- community set
#
# The metric set of Francis et al., "Principles and Guidelines for Evaluating Social Robot
# Navigation Algorithms" (success, collisions, time-out, failure to progress, stalled time,
# time, path length, SPL, velocity/acceleration/jerk, clearing distance, space compliance,
# minimum distance and time to collision), per robot agent: defined in
# :mod:`planners.social_metrics` (which imports nothing of this module) and re-exported here.

from planners.social_metrics import (SOCIAL_METRIC_TABLE, SocialNavigationMetrics,  # noqa: E402
                                     agent_collisions, failed_to_progress,
                                     minimum_time_to_collision, personal_space_fraction,
                                     social_navigation_metrics, stalled_time, surface_gaps,
                                     success_weighted_path_length, wall_collisions)

__all__ += ["SOCIAL_METRIC_TABLE", "SocialNavigationMetrics", "agent_collisions",
            "failed_to_progress", "minimum_time_to_collision", "personal_space_fraction",
            "social_navigation_metrics", "stalled_time", "surface_gaps",
            "success_weighted_path_length", "wall_collisions"]
