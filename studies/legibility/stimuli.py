"""Stimulus design for the legibility study of thesis section 5.3.2 (Figures 5.7, 5.8).

A stimulus is one simulated execution of the antipodal-arcs scenario of section 5.3.1.1
(``n = 5`` agents, a 5 m circle, 0.6 m discs) by one planner (SM, SF or ORCA), with a *query
pair*: a **red** and a **blue** agent that pass each other; participants predict on which side.

Passing-side convention (:data:`PASSING_SIDE_CONVENTION`, shared by the server, the observer and
the analysis)::

    truth == "left"  <=>  blue passes on red's LEFT-hand side
                     <=>  the pair's winding number w_red,blue > 0 (the relative position
                          d = p_blue - p_red turns counterclockwise, world x-y frame seen
                          from above; planners.topology.passing_side(positions, red, blue))
                     <=>  cross(h_red, d) > 0 at the closest approach, h_red being red's
                          heading (its displacement over +-0.5 s around that moment)
                     <=>  the pair's angular momentum L_z (thesis eqs. 5.3-5.5) is, on
                          balance, positive: w = (1/2pi) * integral of 2 L_z / |d|^2 dt.
    truth == "right" <=>  all of the above with the opposite sign.

The winding number is symmetric (``w_rb == w_br``), so swapping red and blue never changes the
answer. A pair is only used when the winding sign and the geometric side at the closest
approach agree (this rules out overtaking, where the two disagree), so the label is the same
whichever of the definitions a component uses. In the thesis' own words, ``L_z > 0`` (our
"left": each agent keeps the other on its left) is "right hand side collision avoidance"
(section 7.1.2): interfaces must ask "on which side of red does blue pass?", not "which way
does red swerve?".

Reproducibility: every candidate is ``antipodal(n, seed=s, planner=p, params=...)`` run by
:func:`planners.sim.simulate`; the scenario seeds are drawn from ``np.random.default_rng(seed)``
and every drawn scenario is executed by each planner in turn (as in section 5.3.1, the same
scenarios for every planner). A :class:`Stimulus` can therefore regenerate its episode.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from planners.episode import Episode
from planners.jsonsafe import finite_or_none
from planners.errors import SocnavError

__all__ = [
    "PASSING_SIDE_CONVENTION",
    "STIMULUS_FORMAT",
    "DEFAULT_PLANNERS",
    "THESIS_COMPLEXITY_RANGE",
    "THESIS_DURATION_RANGE",
    "StimulusDesignError",
    "QueryPair",
    "Stimulus",
    "StimulusSet",
    "find_query_pair",
    "episode_complexity",
    "candidate_stimulus",
    "design_stimulus_set",
    "practice_stimulus",
]

#: The passing-side convention, defined once (see the module docstring).
PASSING_SIDE_CONVENTION = (
    "truth 'left' means blue passes on red's left-hand side: the winding number w(red, blue) "
    "of the relative position p_blue - p_red is positive (counterclockwise in the world x-y "
    "frame seen from above, as planners.topology.passing_side), equivalently cross(red heading, "
    "p_blue - p_red) > 0 at the closest approach and the pair's angular momentum L_z "
    "(thesis eqs. 5.3-5.5) integrated as 2 L_z / |d|^2 is positive; 'right' is the opposite. "
    "Symmetric in red and blue."
)

#: Version of :meth:`Stimulus.to_dict` / :meth:`StimulusSet.manifest`.
STIMULUS_FORMAT = 1
#: Planners whose executions are candidates (section 5.3.2: SM, SF and ORCA).
DEFAULT_PLANNERS = ("sm", "sf", "orca")
#: The thesis' stimulus set: Complexity Index 1.585 to 4.250, videos of 6.3 to 15.7 s.
THESIS_COMPLEXITY_RANGE = (1.585, 4.25)
THESIS_DURATION_RANGE = (6.0, 16.0)

#: Query-pair criteria (see :func:`find_query_pair`).
MIN_WINDING = 0.25          # revolutions: the relative bearing turns by at least 90 degrees
MAX_PASS_DISTANCE = 2.5     # metres between centres at the closest approach (SM and SF keep
                            # 1-2.5 m clearances in the 5 m circle; ORCA passes at ~0.6 m)
MIN_PASSING_TIME = 2.0      # seconds: something must be visible before the passing
MIN_SIDE_SINE = 0.2         # |sin| of the angle between red's heading and d at closest approach
HEADING_WINDOW = 0.5        # seconds either side of the closest approach for red's heading
MIN_ONCOMING_ANGLE = 100.0  # degrees between the two agents' overall displacements (oncoming)


class StimulusDesignError(SocnavError, ValueError):
    """The simulated candidates cannot cover the requested complexity range.

    Attributes:
        partial: the best-effort :class:`StimulusSet` (``covered`` is False), or None when not
            even ``count`` usable candidates were found.
    """

    def __init__(self, message: str, partial: "StimulusSet | None" = None) -> None:
        super().__init__(message)
        self.partial = partial


@dataclass(frozen=True)
class QueryPair:
    """The red/blue pair of an episode and the answer.

    Attributes:
        red, blue: agent indices.
        truth: ``"left"`` or ``"right"`` (:data:`PASSING_SIDE_CONVENTION`).
        passing_time_s: time of the closest approach, seconds from the start (sub-sample,
            piecewise-linear motion between samples).
        min_distance_m: centre distance at the closest approach, metres.
        winding: ``w_red,blue``, revolutions (counterclockwise positive).
        side_sine: sine of the angle from red's heading to ``p_blue - p_red`` at the closest
            approach (positive: blue on red's left).
    """

    red: int
    blue: int
    truth: str
    passing_time_s: float
    min_distance_m: float
    winding: float
    side_sine: float


def _closest_approach(d: np.ndarray, times: np.ndarray) -> tuple[float, float, int]:
    """Closest approach of a relative trajectory ``d (T, 2)`` moving linearly between samples.

    Returns ``(time_s, distance_m, nearest_sample)``.
    """
    dist = np.hypot(d[:, 0], d[:, 1])
    k = int(np.argmin(dist))
    best_t, best = float(times[k]), float(dist[k])
    for a in (k - 1, k):
        if a < 0 or a + 1 >= d.shape[0]:
            continue
        seg = d[a + 1] - d[a]
        length2 = float(seg @ seg)
        if length2 <= 0.0:
            continue
        s = min(1.0, max(0.0, -float(d[a] @ seg) / length2))
        value = float(np.hypot(*(d[a] + s * seg)))
        if value < best:
            best = value
            best_t = float(times[a] + s * (times[a + 1] - times[a]))
    return best_t, best, k


def find_query_pair(positions: np.ndarray, times: np.ndarray, *, min_winding: float = MIN_WINDING,
                    max_distance: float = MAX_PASS_DISTANCE,
                    min_passing_time: float = MIN_PASSING_TIME,
                    min_side_sine: float = MIN_SIDE_SINE,
                    min_oncoming_angle: float = MIN_ONCOMING_ANGLE) -> QueryPair | None:
    """The query pair of an episode, or None when no pair qualifies.

    A pair ``(i, j)`` *passes* when the two are oncoming (the angle between their overall
    displacements, first to last sample, is at least ``min_oncoming_angle`` degrees; this
    excludes neighbours that walk side by side and then cross), ``|w_ij| >= min_winding`` (its
    relative bearing turns by at least ``360 * min_winding`` degrees), its closest approach is
    at most ``max_distance`` metres (centre to centre) and happens at least ``min_passing_time`` s after the start and before the last
    sample, and, with ``i`` as red, the side at the closest approach (sign of
    ``cross(h_red, d)``, ``|sin| >= min_side_sine``) agrees with the sign of ``w_ij``. Red is
    the lower index when that works, else the higher one. Among passing pairs the one with
    the **smallest closest-approach distance** is chosen (ties: lowest ``(i, j)``).

    Args:
        positions: ``(T, n, 2)`` metres; times: ``(T,)`` seconds.
    """
    from planners.topology import winding_numbers

    pos = np.asarray(positions, dtype=float)
    t = np.asarray(times, dtype=float)
    T, n, _ = pos.shape
    if n < 2 or T < 3:
        return None
    try:
        w = winding_numbers(pos)
    except SocnavError:
        return None
    dt = float(np.median(np.diff(t)))
    h = max(1, int(round(HEADING_WINDOW / dt)))
    disp = pos[-1] - pos[0]
    disp_norm = np.hypot(disp[:, 0], disp[:, 1])
    cos_max = math.cos(math.radians(min_oncoming_angle))
    best: QueryPair | None = None
    for i in range(n):
        for j in range(i + 1, n):
            wij = float(w[i, j])
            if abs(wij) < min_winding:
                continue
            norm_ij = disp_norm[i] * disp_norm[j]
            if norm_ij <= 1e-12 or float(disp[i] @ disp[j]) > cos_max * norm_ij:
                continue
            d = pos[:, j] - pos[:, i]
            tc, dist, k = _closest_approach(d, t)
            if dist > max_distance or tc < min_passing_time or k >= T - 1:
                continue
            for red, blue in ((i, j), (j, i)):
                heading = pos[min(T - 1, k + h), red] - pos[max(0, k - h), red]
                rel = pos[k, blue] - pos[k, red]
                norm = float(np.hypot(*heading) * np.hypot(*rel))
                if norm <= 1e-12:
                    continue
                sine = float(heading[0] * rel[1] - heading[1] * rel[0]) / norm
                if abs(sine) >= min_side_sine and np.sign(sine) == np.sign(wij):
                    candidate = QueryPair(red=red, blue=blue, truth="left" if wij > 0 else "right",
                                          passing_time_s=tc, min_distance_m=dist, winding=wij,
                                          side_sine=sine)
                    if best is None or dist < best.min_distance_m - 1e-12:
                        best = candidate
                    break
    return best


def episode_complexity(episode: Episode) -> float:
    """Complexity Index of the episode's braid (x-t projection, thesis section 5.3.1.2).

    Uses :meth:`planners.topology.Braid.from_trajectories` at ``angle=0`` (perturbing the angle
    on exactly coincident projections).
    """
    from planners.topology import Braid

    braid = Braid.from_trajectories(episode.positions, episode.times, 0.0,
                                    perturb_on_coincidence=True)
    return float(braid.complexity())


def _params_items(params: Mapping[str, Any] | None) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted((params or {}).items()))


def _stimulus_id(planner: str, n: int, seed: int, params: tuple[tuple[str, Any], ...]) -> str:
    base = f"{planner}-n{n}-s{seed}"
    if params:
        import hashlib
        import json

        digest = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:8]
        base += f"-p{digest}"
    return base


@dataclass(frozen=True)
class Stimulus:
    """One video of the study: an episode and its query.

    Attributes:
        id: stable key, ``"{planner}-n{n}-s{seed}"`` (plus ``-p{hash}`` with parameters).
        seed: scenario seed of ``antipodal(n, seed=seed, planner=planner, params=params)``.
        planner: planner name driving every agent.
        n: number of agents.
        complexity: Complexity Index of the episode's braid (x-t projection).
        red, blue: agent indices of the query pair.
        truth: ``"left"`` | ``"right"``, see :data:`PASSING_SIDE_CONVENTION`.
        passing_time_s: closest approach of red and blue, seconds from the first frame.
        duration_s: episode length (last agent's arrival), seconds.
        min_distance_m: red-blue centre distance at the closest approach, metres.
        winding: ``w_red,blue``, revolutions.
        params: planner parameters as sorted ``(name, value)`` pairs.
        practice: True for the practice trial.
        episode: the simulated :class:`Episode` (not compared, not serialised); see
            :meth:`get_episode`.
    """

    id: str
    seed: int
    planner: str
    n: int
    complexity: float
    red: int
    blue: int
    truth: str
    passing_time_s: float
    duration_s: float
    min_distance_m: float = float("nan")
    winding: float = float("nan")
    params: tuple[tuple[str, Any], ...] = ()
    practice: bool = False
    episode: Episode | None = field(default=None, compare=False, repr=False)

    @property
    def key(self) -> str:
        """Alias of :attr:`id`."""
        return self.id

    def get_episode(self) -> Episode:
        """The episode, regenerated deterministically from ``(n, seed, planner, params)`` if absent."""
        if self.episode is not None:
            return self.episode
        from planners.scenarios import antipodal
        from planners.sim import simulate

        return simulate(antipodal(self.n, seed=self.seed, planner=self.planner,
                                  params=dict(self.params)))

    def with_episode(self, episode: Episode) -> "Stimulus":
        """A copy carrying ``episode``."""
        return replace(self, episode=episode)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (no episode arrays); lossless, :meth:`from_dict` inverts it."""
        return {
            "id": self.id, "seed": self.seed, "planner": self.planner, "n": self.n,
            "scenario": "antipodal", "complexity": self.complexity, "red": self.red,
            "blue": self.blue, "truth": self.truth, "passing_time_s": self.passing_time_s,
            "duration_s": self.duration_s,
            "min_distance_m": finite_or_none(self.min_distance_m),
            "winding": finite_or_none(self.winding),
            "params": dict(self.params), "practice": self.practice,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, episode: Episode | None = None,
                  base_dir: str | Path | None = None) -> "Stimulus":
        """Inverse of :meth:`to_dict`; loads ``data["episode_file"]`` (relative to ``base_dir``)
        when present and no ``episode`` is given."""
        if episode is None and data.get("episode_file") and base_dir is not None:
            path = Path(base_dir) / str(data["episode_file"])
            if path.exists():
                episode = Episode.load(path)

        def num(key: str) -> float:
            value = data.get(key)
            return float("nan") if value is None else float(value)

        return cls(id=str(data["id"]), seed=int(data["seed"]), planner=str(data["planner"]),
                   n=int(data["n"]), complexity=float(data["complexity"]), red=int(data["red"]),
                   blue=int(data["blue"]), truth=str(data["truth"]),
                   passing_time_s=float(data["passing_time_s"]),
                   duration_s=float(data["duration_s"]), min_distance_m=num("min_distance_m"),
                   winding=num("winding"), params=_params_items(data.get("params")),
                   practice=bool(data.get("practice", False)), episode=episode)


def candidate_stimulus(planner: str, seed: int, *, n: int = 5,
                       params: Mapping[str, Any] | None = None,
                       duration_range: tuple[float, float] | None = None,
                       ) -> tuple[Stimulus | None, str]:
    """Simulate one candidate and judge it.

    Returns ``(stimulus, "ok")`` or ``(None, reason)`` with reason one of ``"collision"``,
    ``"not_arrived"``, ``"duration"``, ``"no_pair"``, ``"braid"``.
    """
    from planners.scenarios import antipodal
    from planners.sim import simulate

    items = _params_items(params)
    episode = simulate(antipodal(n, seed=seed, planner=planner, params=dict(items)))
    if episode.collisions.shape[0]:
        return None, "collision"
    if not np.all(np.isfinite(episode.arrival_times)):
        return None, "not_arrived"
    duration = episode.duration
    if duration_range is not None and not duration_range[0] <= duration <= duration_range[1]:
        return None, "duration"
    pair = find_query_pair(episode.positions, episode.times)
    if pair is None:
        return None, "no_pair"
    try:
        complexity = episode_complexity(episode)
    except SocnavError:
        return None, "braid"
    return Stimulus(id=_stimulus_id(planner, n, seed, items), seed=int(seed), planner=planner,
                    n=n, complexity=complexity, red=pair.red, blue=pair.blue, truth=pair.truth,
                    passing_time_s=pair.passing_time_s, duration_s=duration,
                    min_distance_m=pair.min_distance_m, winding=pair.winding, params=items,
                    episode=episode), "ok"


@dataclass(frozen=True)
class StimulusSet:
    """The result of :func:`design_stimulus_set`.

    Attributes:
        stimuli: the chosen stimuli, sorted by complexity.
        targets: the ``count`` evenly spaced target complexities.
        achieved: the chosen complexities, in the order of ``targets``.
        covered: every target was matched within ``tolerance``.
        max_error: largest ``|achieved - target|``.
        tolerance: the allowed error.
        candidates_simulated: episodes simulated; ``candidates_valid``: of those, usable ones;
            ``rejected``: counts by reason.
        planners: planners used; ``planners_missing``: requested but not registered.
        seconds: wall time of the design.
    """

    stimuli: tuple[Stimulus, ...]
    targets: tuple[float, ...]
    achieved: tuple[float, ...]
    covered: bool
    max_error: float
    tolerance: float
    count: int
    seed: int
    complexity_range: tuple[float, float]
    duration_range: tuple[float, float]
    candidates_simulated: int
    candidates_valid: int
    rejected: Mapping[str, int]
    planners: tuple[str, ...]
    planners_missing: tuple[str, ...]
    n: int
    seconds: float
    available_complexities: tuple[float, ...] = ()

    def report(self) -> dict[str, Any]:
        """JSON-ready design summary (no per-stimulus entries)."""
        return {
            "count": self.count, "seed": self.seed, "n": self.n,
            "complexity_range": list(self.complexity_range),
            "duration_range": list(self.duration_range),
            "targets": [round(x, 4) for x in self.targets],
            "achieved": [round(x, 4) for x in self.achieved],
            "covered": self.covered, "max_error": round(self.max_error, 4),
            "tolerance": round(self.tolerance, 4),
            "candidates_simulated": self.candidates_simulated,
            "candidates_valid": self.candidates_valid, "rejected": dict(self.rejected),
            "planners": list(self.planners), "planners_missing": list(self.planners_missing),
            "max_available_complexity": (round(max(self.available_complexities), 4)
                                         if self.available_complexities else None),
            "seconds": round(self.seconds, 3),
            "passing_side_convention": PASSING_SIDE_CONVENTION,
        }

    def manifest(self, videos: Mapping[str, Any] | None = None,
                 practice: Stimulus | None = None,
                 practice_video: Any = None,
                 episode_files: Mapping[str, str] | None = None) -> dict[str, Any]:
        """The JSON manifest of the set (``DIR/manifest.json``).

        Args:
            videos: stimulus id -> :class:`~studies.legibility.render.RenderedVideo` (or a dict
                with ``name``/``sha256``/``frames``), added as each entry's ``video``.
            practice, practice_video: the practice trial and its video.
            episode_files: stimulus id -> episode file path relative to the manifest.
        """
        def entry(stimulus: Stimulus, video: Any) -> dict[str, Any]:
            data = stimulus.to_dict()
            if video is not None:
                data["video"] = video.to_dict() if hasattr(video, "to_dict") else dict(video)
            if episode_files and stimulus.id in episode_files:
                data["episode_file"] = episode_files[stimulus.id]
            return data

        out: dict[str, Any] = {
            "format": STIMULUS_FORMAT, "kind": "legibility-stimuli",
            "design": self.report(),
            "stimuli": [entry(s, (videos or {}).get(s.id)) for s in self.stimuli],
        }
        if practice is not None:
            out["practice"] = entry(practice, practice_video)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Alias of :meth:`manifest` without videos."""
        return self.manifest()


def _available_planners(planners: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    from planners.policies import available

    registered = available()
    have = tuple(p for p in planners if p in registered)
    missing = tuple(p for p in planners if p not in registered)
    return have, missing


def _assign(complexities: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal one-to-one matching of targets to candidates (min total ``(c - target)^2``).

    The squared cost keeps the matching monotone (higher targets get higher complexities), so a
    best-effort set still spreads as far as the candidates allow.

    Returns ``(candidate_index_per_target, error_per_target)``.
    """
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(complexities[:, None] - targets[None, :])
    rows, cols = linear_sum_assignment(cost ** 2)
    chosen = np.empty(targets.size, dtype=int)
    chosen[cols] = rows
    return chosen, cost[chosen, np.arange(targets.size)]


def design_stimulus_set(count: int = 15, seed: int = 0,
                        complexity_range: tuple[float, float] = THESIS_COMPLEXITY_RANGE,
                        duration_range: tuple[float, float] = THESIS_DURATION_RANGE,
                        candidates: int = 600, *, planners: Sequence[str] = DEFAULT_PLANNERS,
                        n: int = 5, params: Mapping[str, Mapping[str, Any]] | None = None,
                        tolerance: float | None = None, strict: bool = True,
                        progress: Callable[[int, int], None] | None = None) -> StimulusSet:
    """Choose ``count`` stimuli whose complexities spread evenly over ``complexity_range``.

    Scenario seeds are drawn from ``np.random.default_rng(seed)``; each drawn scenario is run by
    every available planner (in the order given). Candidates with a collision, an agent that
    never arrives, a duration outside ``duration_range`` (s) or no query pair
    (:func:`find_query_pair`) are rejected. The targets are ``count`` evenly spaced
    complexities from ``lo`` to ``hi``; candidates are matched to targets one-to-one (no
    repeats) minimising the total ``(complexity - target)^2`` (Hungarian algorithm). Simulation
    stops as soon as every target is matched within ``tolerance`` (default: half the target
    spacing, so each stimulus stays in its own bin) or after ``candidates`` episodes.

    Args:
        count: stimuli to choose, >= 1.
        seed: master seed (reproducible).
        complexity_range: ``(lo, hi)`` Complexity Index.
        duration_range: ``(lo, hi)`` seconds of video.
        candidates: most episodes to simulate.
        planners: planner names; unregistered ones are skipped and reported.
        n: agents per scene.
        params: planner name -> parameters.
        tolerance: allowed ``|achieved - target|``.
        strict: raise :class:`StimulusDesignError` when the range is not covered; otherwise
            return the best-effort set with ``covered=False``.
        progress: called as ``progress(simulated, candidates)``.

    Raises:
        StimulusDesignError: no planner available, bad arguments, fewer than ``count`` usable
            candidates, or (``strict``) a target not matched within ``tolerance``; the message
            says what was achieved and ``error.partial`` holds the best-effort set.
    """
    started = _time.perf_counter()
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise StimulusDesignError(f"count must be an integer >= 1, got {count!r}")
    lo, hi = (float(x) for x in complexity_range)
    dlo, dhi = (float(x) for x in duration_range)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise StimulusDesignError(f"complexity_range must be (lo, hi) with lo <= hi, got {complexity_range!r}")
    if not dlo <= dhi:
        raise StimulusDesignError(f"duration_range must be (lo, hi) with lo <= hi, got {duration_range!r}")
    if candidates < count:
        raise StimulusDesignError(f"candidates={candidates} is fewer than count={count}")
    have, missing = _available_planners(planners)
    if not have:
        raise StimulusDesignError(f"none of the planners {list(planners)} is registered")
    targets = np.linspace(lo, hi, count) if count > 1 else np.array([(lo + hi) / 2.0])
    spacing = (hi - lo) / (count - 1) if count > 1 else (hi - lo)
    tol = float(tolerance) if tolerance is not None else max(spacing / 2.0, 1e-6)

    rng = np.random.default_rng(seed)
    pool: list[Stimulus] = []
    rejected: dict[str, int] = {}
    simulated = 0
    chosen = errors = None
    while simulated < candidates:
        scenario_seed = int(rng.integers(0, 2**31 - 1))
        for planner in have:
            if simulated >= candidates:
                break
            stimulus, reason = candidate_stimulus(planner, scenario_seed, n=n,
                                                  params=(params or {}).get(planner),
                                                  duration_range=(dlo, dhi))
            simulated += 1
            if stimulus is None:
                rejected[reason] = rejected.get(reason, 0) + 1
            else:
                pool.append(stimulus)
            if progress is not None:
                progress(simulated, candidates)
        if len(pool) >= count:
            chosen, errors = _assign(np.array([s.complexity for s in pool]), targets)
            if float(errors.max()) <= tol:
                break

    available = tuple(sorted(s.complexity for s in pool))
    if len(pool) < count:
        raise StimulusDesignError(
            f"only {len(pool)} usable candidates among {simulated} simulated (need {count}; "
            f"rejected: {rejected}); raise candidates or widen duration_range")
    assert chosen is not None and errors is not None
    picked = [pool[i] for i in chosen]
    result = StimulusSet(
        stimuli=tuple(sorted(picked, key=lambda s: (s.complexity, s.id))),
        targets=tuple(float(x) for x in targets), achieved=tuple(s.complexity for s in picked),
        covered=bool(errors.max() <= tol), max_error=float(errors.max()), tolerance=tol,
        count=int(count), seed=int(seed), complexity_range=(lo, hi), duration_range=(dlo, dhi),
        candidates_simulated=simulated, candidates_valid=len(pool), rejected=dict(rejected),
        planners=have, planners_missing=missing, n=n,
        seconds=_time.perf_counter() - started, available_complexities=available)
    if strict and not result.covered:
        missed = [f"{t:.3f} (best {a:.3f})" for t, a, e in
                  zip(result.targets, result.achieved, errors) if e > tol]
        raise StimulusDesignError(
            f"cannot cover complexity range [{lo:.3f}, {hi:.3f}] with {count} stimuli within "
            f"+-{tol:.3f}: {simulated} candidates simulated ({len(pool)} usable, planners "
            f"{list(have)}{', missing ' + str(list(missing)) if missing else ''}), usable "
            f"complexities span [{available[0]:.3f}, {available[-1]:.3f}]; targets missed: "
            f"{', '.join(missed)}; achieved: {[round(a, 3) for a in result.achieved]}. "
            f"Narrow the range, simulate more candidates, or accept the best effort "
            f"(strict=False / --best-effort)", partial=result)
    return result


def practice_stimulus(seed: int = 0, *, planner: str = "orca", n: int = 3,
                      max_tries: int = 200) -> Stimulus:
    """A simple practice trial: a 3-agent antipodal scene with a clear query pair.

    Tries scenario seeds ``seed, seed + 1, ...`` and returns the first usable one (any duration).

    Raises:
        StimulusDesignError: no usable scene within ``max_tries`` seeds.
    """
    for s in range(seed, seed + max_tries):
        stimulus, _ = candidate_stimulus(planner, s, n=n)
        if stimulus is not None:
            return replace(stimulus, id=f"practice-{stimulus.id}", practice=True)
    raise StimulusDesignError(f"no usable {n}-agent practice scene with planner {planner!r} "
                              f"in seeds {seed}..{seed + max_tries - 1}")
