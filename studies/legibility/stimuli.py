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
and every drawn scenario is executed by each planner variant in turn (as in section 5.3.1, the
same scenarios for every planner) until only a few targets are missing; from then on only the
variants that came closest to a missing target keep simulating (see
:func:`design_stimulus_set`). The design is the same with one worker process or many. A
:class:`Stimulus` can regenerate its episode.

Candidate sources (:data:`DEFAULT_PLANNERS`): Social Momentum as the thesis writes it (``sm``),
Social Force at the scenario's 1 m/s and at the thesis' ``v0 = 1.6 m/s`` (``desired_speed=1.6``,
``v_max = 1.7``) and ORCA. Which planner made which video is part of every stimulus, of the
manifest and of the design report (``planner_mix``): the planners do not reach the same
complexities (ORCA stays near the Lower Bound 1.585, literal SM below about 4.05, only SF at
1.6 m/s reaches the top of the thesis' range), so the planner can be confounded with complexity;
``balance_planners=True`` spreads the planners over the range as far as the candidates allow.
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
    "parse_planner_variant",
    "planner_label",
    "planner_mix",
    "DEFAULT_CANDIDATES",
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
#: Planner variants whose executions are candidates (section 5.3.2: SM, SF and ORCA), as
#: ``NAME[:key=value,...]`` (:func:`parse_planner_variant`): literal SM, SF at the scenario's
#: preferred speed (1 m/s) and at the thesis' 1.6 m/s, ORCA.
DEFAULT_PLANNERS = ("sm", "sf", "sf:desired_speed=1.6", "orca")
#: Most candidate episodes simulated by default. The top of the thesis' range is rare: with
#: seed 0, SF at 1.6 m/s first exceeds complexity 4.155 (within 0.095 of 4.25) in scene 1072;
#: about 1 in 1100 of its episodes does.
DEFAULT_CANDIDATES = 6000
#: Scenes drawn per batch: the focus on the variants still needed is decided per batch, so the
#: design does not depend on the number of worker processes.
SCENES_PER_BATCH = 16
#: Episodes a variant simulates before the design may stop simulating it.
FOCUS_AFTER = 100
#: Below this candidate budget the design runs in this process whatever ``workers`` says.
POOL_MIN_CANDIDATES = 64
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


def _json_scalar(text: str) -> Any:
    import json

    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_planner_variant(text: str) -> tuple[str, tuple[tuple[str, Any], ...]]:
    """``"NAME[:key=value,...]"`` -> ``(name, sorted (key, value) pairs)``.

    Values are JSON scalars where they parse as one (``1.6``, ``31``, ``true``), else strings.

        >>> parse_planner_variant("sf:desired_speed=1.6")
        ('sf', (('desired_speed', 1.6),))

    Raises:
        StimulusDesignError: an empty name or a parameter without ``=``.
    """
    name, _, rest = str(text).strip().partition(":")
    name = name.strip()
    if not name or "," in name or ";" in name:
        raise StimulusDesignError(f"planner {text!r}: expected NAME[:key=value,...] (separate "
                                  f"variants with ';')")
    params: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise StimulusDesignError(f"planner {text!r}: parameter {item!r} is not key=value")
        params[key.strip()] = _json_scalar(value.strip())
    return name, _params_items(params)


def planner_label(planner: str, params: Sequence[tuple[str, Any]] | Mapping[str, Any] = ()) -> str:
    """The variant label of a planner and its parameters: ``"sm"``, ``"sf:desired_speed=1.6"``
    (the inverse of :func:`parse_planner_variant`)."""
    items = _params_items(params) if isinstance(params, Mapping) else tuple(params)
    if not items:
        return planner
    return planner + ":" + ",".join(f"{k}={v}" for k, v in items)


def planner_mix(stimuli: Sequence["Stimulus"]) -> dict[str, Any]:
    """Which planners made the stimuli: JSON-ready ``{"planners": {name: count}, "variants":
    {label: count}, "complexity": {name: [min, max]}}`` (names in order of first appearance
    by complexity), so a planner confounded with complexity is visible."""
    ordered = sorted(stimuli, key=lambda x: (x.complexity, x.id))
    planners: dict[str, int] = {}
    variants: dict[str, int] = {}
    spans: dict[str, list[float]] = {}
    for x in ordered:
        planners[x.planner] = planners.get(x.planner, 0) + 1
        label = planner_label(x.planner, x.params)
        variants[label] = variants.get(label, 0) + 1
        lo, hi = spans.get(x.planner, [x.complexity, x.complexity])
        spans[x.planner] = [min(lo, x.complexity), max(hi, x.complexity)]
    return {"planners": planners, "variants": variants,
            "complexity": {k: [round(a, 4), round(b, 4)] for k, (a, b) in spans.items()}}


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


def _candidate_task(task: tuple[str, int, int, tuple[tuple[str, Any], ...],
                                  tuple[float, float]]) -> tuple[Stimulus | None, str]:
    """``candidate_stimulus`` of ``(planner, seed, n, params, duration_range)`` without the
    episode (picklable, small: the design keeps only the chosen episodes)."""
    planner, seed, n, items, duration_range = task
    stimulus, reason = candidate_stimulus(planner, seed, n=n, params=dict(items),
                                          duration_range=duration_range)
    return (None if stimulus is None else replace(stimulus, episode=None)), reason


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
        planners: planner variants used (:func:`planner_label`); ``planners_missing``:
            requested but not registered.
        seconds: wall time of the design.
        available_complexities: the usable candidates' complexities, sorted.
        balanced: the matching balanced the planners over the range (``balance_planners``).
        candidates_by_variant: episodes simulated per planner variant.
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
    balanced: bool = False
    candidates_by_variant: Mapping[str, int] = field(default_factory=dict)
    assignment: tuple[str, ...] = ()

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
            "balanced": self.balanced,
            "candidates_by_variant": dict(self.candidates_by_variant),
            "planner_mix": planner_mix(self.stimuli),
            "planner_by_target": self.planner_by_target(),
            "passing_side_convention": PASSING_SIDE_CONVENTION,
        }

    def planner_by_target(self) -> list[str]:
        """The planner variant (:func:`planner_label`) matched to each target, in target order."""
        by_id = {x.id: x for x in self.stimuli}
        ids = self.assignment or tuple(x.id for x in self.stimuli)
        return [planner_label(by_id[i].planner, by_id[i].params) for i in ids if i in by_id]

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


def _available_planners(planners: Sequence[str]) -> tuple[
        tuple[tuple[str, str, tuple[tuple[str, Any], ...]], ...], tuple[str, ...]]:
    """``(label, name, params)`` of the registered variants among ``planners`` (specs
    ``NAME[:key=value,...]``, duplicates dropped) and the labels of the unregistered ones.

    Raises:
        StimulusDesignError: a malformed spec, or parameters the planner does not take.
    """
    from planners.policies import available, get_planner

    registered = available()
    have: list[tuple[str, str, tuple[tuple[str, Any], ...]]] = []
    missing: list[str] = []
    for spec in planners:
        name, items = parse_planner_variant(spec)
        label = planner_label(name, items)
        if name not in registered:
            missing.append(label)
            continue
        if items:
            try:
                get_planner(name).validate_params(dict(items))
            except (SocnavError, TypeError, ValueError) as error:
                raise StimulusDesignError(f"planner {spec!r}: {error}") from None
        if all(label != h[0] for h in have):
            have.append((label, name, items))
    return tuple(have), tuple(missing)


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


#: Candidates per target and planner that the balanced matching considers (the nearest ones).
_BALANCE_NEAREST = 8


def _assign_balanced(complexities: np.ndarray, groups: Sequence[str], targets: np.ndarray,
                     allowed: float, start: np.ndarray) -> np.ndarray | None:
    """A matching of targets to candidates, every error within ``allowed``, that balances the
    planner groups: lexicographically it minimises (1) the sum over planners of the squared
    number of stimuli, so the planners get as equal shares as the candidates allow; (2) the
    same sum within every window of ``P`` consecutive targets (``P`` the number of planners),
    so the planners alternate over the range rather than each holding one part of it; (3) the
    total squared error. A mixed-integer program (scipy's HiGHS ``milp``) over, per target and
    planner, the nearest candidates and the pairs of ``start`` (a feasible matching).

    Returns the candidate index per target, or None when the solver gives no solution.
    """
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    names = sorted(set(groups))
    group = np.array([names.index(g) for g in groups])
    count, n_groups = targets.size, len(names)
    pairs: set[tuple[int, int]] = {(t, int(c)) for t, c in enumerate(start)}
    for t, target in enumerate(targets):
        err = np.abs(complexities - target)
        for g in range(n_groups):
            idx = np.flatnonzero((group == g) & (err <= allowed))
            for c in idx[np.argsort(err[idx], kind="stable")][:_BALANCE_NEAREST]:
                pairs.add((t, int(c)))
    pair_list = sorted(pairs)
    n_x = len(pair_list)
    width = max(1, min(n_groups, count))
    windows = [(w, w + width) for w in range(count - width + 1)]
    # y: overall counts per group (count unit levels each); z: per (group, window) counts.
    n_y = n_groups * count
    n_z = n_groups * len(windows) * width
    n_var = n_x + n_y + n_z
    scale = max(allowed, 1e-9)
    b_weight = 2.0 * count + 1.0
    a_weight = b_weight * (len(windows) * width ** 2 + 1.0)
    cost = np.zeros(n_var)
    for k, (t, c) in enumerate(pair_list):
        cost[k] = ((complexities[c] - targets[t]) / scale) ** 2
    levels = 2.0 * np.arange(1, count + 1) - 1.0

    def z_start(g: int, w: int) -> int:
        return n_x + n_y + (g * len(windows) + w) * width

    for g in range(n_groups):
        cost[n_x + g * count: n_x + (g + 1) * count] = a_weight * levels
        for w in range(len(windows)):
            cost[z_start(g, w): z_start(g, w) + width] = b_weight * levels[:width]
    rows, cols, vals, lower, upper = [], [], [], [], []
    r = 0
    for t in range(count):                      # each target exactly once
        for k, (tt, _) in enumerate(pair_list):
            if tt == t:
                rows.append(r); cols.append(k); vals.append(1.0)
        lower.append(1.0); upper.append(1.0); r += 1
    by_candidate: dict[int, list[int]] = {}
    for k, (_, c) in enumerate(pair_list):
        by_candidate.setdefault(c, []).append(k)
    for ks in by_candidate.values():            # each candidate at most once
        if len(ks) > 1:
            rows.extend([r] * len(ks)); cols.extend(ks); vals.extend([1.0] * len(ks))
            lower.append(0.0); upper.append(1.0); r += 1
    for g in range(n_groups):                   # group counts = sum of their levels
        for k, (_, c) in enumerate(pair_list):
            if group[c] == g:
                rows.append(r); cols.append(k); vals.append(1.0)
        for j in range(count):
            rows.append(r); cols.append(n_x + g * count + j); vals.append(-1.0)
        lower.append(0.0); upper.append(0.0); r += 1
        for w, (w_lo, w_hi) in enumerate(windows):   # and within every window of P targets
            for k, (t, c) in enumerate(pair_list):
                if group[c] == g and w_lo <= t < w_hi:
                    rows.append(r); cols.append(k); vals.append(1.0)
            for j in range(width):
                rows.append(r); cols.append(z_start(g, w) + j); vals.append(-1.0)
            lower.append(0.0); upper.append(0.0); r += 1
    matrix = coo_matrix((vals, (rows, cols)), shape=(r, n_var)).tocsr()
    integrality = np.zeros(n_var)
    integrality[:n_x] = 1
    result = milp(cost, constraints=LinearConstraint(matrix, lower, upper),
                  integrality=integrality, bounds=Bounds(0.0, 1.0),
                  options={"time_limit": 20.0})
    if result.x is None:
        return None
    x = result.x[:n_x] > 0.5
    chosen = np.full(count, -1, dtype=int)
    for k in np.flatnonzero(x):
        t, c = pair_list[k]
        chosen[t] = c
    if np.any(chosen < 0) or np.unique(chosen).size != count:
        return None
    return chosen


def _make_mapper(workers: int) -> tuple[Callable[[Callable[[Any], Any], list[Any]], Any],
                                        Callable[[], None]]:
    """``(map_in_order, close)``: this process for one worker, else a process pool (``fork``
    when called from the main thread, as the CLI and the demo at server start are;
    ``forkserver`` from another thread, e.g. the server's background study build)."""
    if workers <= 1:
        return (lambda fn, tasks: map(fn, tasks)), (lambda: None)
    import multiprocessing
    import threading

    method = "fork" if threading.current_thread() is threading.main_thread() else "forkserver"
    pool = multiprocessing.get_context(method).Pool(workers)
    return (lambda fn, tasks: pool.imap(fn, tasks, chunksize=1)), pool.terminate


def design_stimulus_set(count: int = 15, seed: int = 0,
                        complexity_range: tuple[float, float] = THESIS_COMPLEXITY_RANGE,
                        duration_range: tuple[float, float] = THESIS_DURATION_RANGE,
                        candidates: int = DEFAULT_CANDIDATES, *,
                        planners: Sequence[str] = DEFAULT_PLANNERS,
                        n: int = 5, params: Mapping[str, Mapping[str, Any]] | None = None,
                        tolerance: float | None = None, strict: bool = True,
                        balance_planners: bool = False, workers: int = 1,
                        progress: Callable[[int, int], None] | None = None) -> StimulusSet:
    """Choose ``count`` stimuli whose complexities spread evenly over ``complexity_range``.

    Scenario seeds are drawn from ``np.random.default_rng(seed)`` in batches of
    :data:`SCENES_PER_BATCH` scenes; each drawn scenario is run by every *active* planner
    variant (in the order given). Every variant is active until it has simulated
    :data:`FOCUS_AFTER` episodes; after that a variant stays active only while it is the one
    whose candidates came closest to a target not yet matched within ``tolerance`` (decided
    at the start of each batch, so the result is the same with any number of ``workers``).
    This spends the budget on the rare top of the range (only SF at 1.6 m/s reaches it)
    instead of on planners that never get there. Candidates with a collision, an agent that
    never arrives, a duration outside ``duration_range`` (s) or no query pair
    (:func:`find_query_pair`) are rejected. The targets are ``count`` evenly spaced
    complexities from ``lo`` to ``hi``; candidates are matched to targets one-to-one (no
    repeats) minimising the total ``(complexity - target)^2`` (Hungarian algorithm). Simulation
    stops as soon as every target is matched within ``tolerance`` (default: half the target
    spacing, so each stimulus stays in its own bin) or after ``candidates`` episodes.

    With ``balance_planners`` the final matching keeps every error within the tolerance (or,
    for a best-effort set, within the unbalanced matching's largest error) and among such
    matchings balances the planners (:func:`_assign_balanced`: equal shares first, then mixed
    along the range); where the candidates do not allow it (ORCA only reaches the lowest
    targets), the report's ``planner_mix`` shows what remains.

    Args:
        count: stimuli to choose, >= 1.
        seed: master seed (reproducible).
        complexity_range: ``(lo, hi)`` Complexity Index.
        duration_range: ``(lo, hi)`` seconds of video.
        candidates: most episodes to simulate.
        planners: planner variants ``NAME[:key=value,...]``; unregistered ones are skipped and
            reported.
        n: agents per scene.
        params: planner name -> parameters (for variants given without parameters).
        tolerance: allowed ``|achieved - target|``.
        strict: raise :class:`StimulusDesignError` when the range is not covered; otherwise
            return the best-effort set with ``covered=False``.
        balance_planners: balance the planners over the range (see above).
        workers: processes simulating candidates (1: this process).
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
    variants = [(label, name, items or _params_items((params or {}).get(name)))
                for label, name, items in have]
    labels = tuple(label for label, _, _ in have)
    targets = np.linspace(lo, hi, count) if count > 1 else np.array([(lo + hi) / 2.0])
    spacing = (hi - lo) / (count - 1) if count > 1 else (hi - lo)
    tol = float(tolerance) if tolerance is not None else max(spacing / 2.0, 1e-6)

    rng = np.random.default_rng(seed)
    pool: list[Stimulus] = []
    rejected: dict[str, int] = {}
    simulated = 0
    per_variant = [0] * len(variants)
    nearest = np.full((len(variants), count), np.inf)   # best |c - target| per variant
    near = np.zeros(count, dtype=int)                   # candidates within tol per target
    chosen = errors = None
    covered = False
    # A process pool pays for itself only over many candidates (small designs: tests, demos).
    mapper, close = _make_mapper(int(workers) if candidates >= POOL_MIN_CANDIDATES else 1)
    try:
        while simulated < candidates and not covered:
            if len(pool) < count or chosen is None:
                wanted = np.flatnonzero(near == 0) if len(pool) >= count else np.arange(count)
            else:
                wanted = np.flatnonzero(errors > tol) if near.min() > 0 else np.flatnonzero(near == 0)
            active = []
            for v in range(len(variants)):
                closest = (wanted.size and np.any(
                    nearest[v, wanted] <= nearest[:, wanted].min(axis=0) + 1e-12))
                if per_variant[v] < FOCUS_AFTER or len(pool) < count or closest:
                    active.append(v)
            active = active or list(range(len(variants)))
            scenes = [int(rng.integers(0, 2**31 - 1)) for _ in range(SCENES_PER_BATCH)]
            tasks = [(scene, v) for scene in scenes for v in active]
            work = [(variants[v][1], scene, n, variants[v][2], (dlo, dhi)) for scene, v in tasks]
            results = mapper(_candidate_task, work)
            for k, ((scene, v), (stimulus, reason)) in enumerate(zip(tasks, results)):
                if simulated >= candidates:
                    break
                simulated += 1
                per_variant[v] += 1
                if stimulus is None:
                    rejected[reason] = rejected.get(reason, 0) + 1
                else:
                    pool.append(stimulus)
                    err = np.abs(stimulus.complexity - targets)
                    nearest[v] = np.minimum(nearest[v], err)
                    near += err <= tol
                if progress is not None:
                    progress(simulated, candidates)
                scene_done = k + 1 == len(tasks) or tasks[k + 1][0] != scene
                if scene_done and len(pool) >= count and (near.min() > 0 or chosen is None):
                    chosen, errors = _assign(np.array([x.complexity for x in pool]), targets)
                    if float(errors.max()) <= tol:
                        covered = True
                        break
    finally:
        close()

    available = tuple(sorted(x.complexity for x in pool))
    if len(pool) < count:
        raise StimulusDesignError(
            f"only {len(pool)} usable candidates among {simulated} simulated (need {count}; "
            f"rejected: {rejected}); raise candidates or widen duration_range")
    complexities = np.array([x.complexity for x in pool])
    chosen, errors = _assign(complexities, targets)
    balanced = False
    if balance_planners:
        allowed = max(tol, float(errors.max())) + 1e-9
        better = _assign_balanced(complexities, [pool[i].planner for i in range(len(pool))],
                                  targets, allowed, chosen)
        if better is not None:
            chosen = better
            errors = np.abs(complexities[chosen] - targets)
            balanced = True
    picked = [_with_episode(pool[i]) for i in chosen]
    result = StimulusSet(
        stimuli=tuple(sorted(picked, key=lambda x: (x.complexity, x.id))),
        targets=tuple(float(x) for x in targets), achieved=tuple(x.complexity for x in picked),
        covered=bool(errors.max() <= tol), max_error=float(errors.max()), tolerance=tol,
        count=int(count), seed=int(seed), complexity_range=(lo, hi), duration_range=(dlo, dhi),
        candidates_simulated=simulated, candidates_valid=len(pool), rejected=dict(rejected),
        planners=labels, planners_missing=missing, n=n,
        seconds=_time.perf_counter() - started, available_complexities=available,
        balanced=balanced,
        candidates_by_variant={label: per_variant[v] for v, (label, _, _) in enumerate(variants)},
        assignment=tuple(x.id for x in picked))
    if strict and not result.covered:
        missed = [f"{t:.3f} (best {a:.3f})" for t, a, e in
                  zip(result.targets, result.achieved, errors) if e > tol]
        raise StimulusDesignError(
            f"cannot cover complexity range [{lo:.3f}, {hi:.3f}] with {count} stimuli within "
            f"+-{tol:.3f}: {simulated} candidates simulated ({len(pool)} usable, planners "
            f"{list(labels)}{', missing ' + str(list(missing)) if missing else ''}), usable "
            f"complexities span [{available[0]:.3f}, {available[-1]:.3f}]; targets missed: "
            f"{', '.join(missed)}; achieved: {[round(a, 3) for a in result.achieved]}. "
            f"Narrow the range, simulate more candidates, or accept the best effort "
            f"(strict=False / --best-effort)", partial=result)
    return result


def _with_episode(stimulus: Stimulus) -> Stimulus:
    """The stimulus with its episode, simulated again (deterministic) when it was dropped."""
    return stimulus if stimulus.episode is not None else stimulus.with_episode(stimulus.get_episode())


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
