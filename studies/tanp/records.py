"""Typed results of the chapter-7 studies; ``to_dict()`` writes ``results.json``.

Every record is a frozen dataclass of numbers, strings and other records; NaN and infinities
are written as ``null`` (:func:`planners.jsonsafe.finite_or_none`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

__all__ = ["HttgRow", "HttgStudyResults", "ChompRow", "ChompStudyResults", "Summary",
           "PairedTest", "TanpCell", "TanpStudyResults", "jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` with dataclasses turned into dicts, tuples into lists, NaN/inf into ``None``
    and dict keys into strings."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        return jsonable(value.item())
    return value


@dataclass(frozen=True)
class HttgRow:
    """Table 7.1, one number of agents.

    Attributes:
        planner: ``"HTTG"`` (the thesis' policy) or a named variant.
        n: agents. outcomes: specifications per scene, ``2**(n choose 2)``.
        scenarios: scenes run.
        success: % of scenes where every specification was realised (the thesis' text's
            definition of a successful trial).
        classes_realised: % of all (scene, specification) rollouts that realised their
            specification (windings of the specified signs, everyone arrived). The thesis'
            percentages are consistent with this rate and not with a per-scene one (99.75 % of
            100 scenes is no whole number of scenes; 798 of 800 rollouts is).
        sign_correct: % of rollouts whose every pair has the specified winding sign, arrived
            or not (the sign alone).
        arrived: % of rollouts where every agent reached its destination.
        collision_free: % of rollouts with no two discs overlapping (centre distance >= 0.6 m).
        mean_steps: mean HTTG steps per rollout (dt 0.1 s).
        seconds_per_scene: mean wall time of one scene's batched call (every specification).
        thesis_outcomes, thesis_success: the thesis' Table 7.1.
    """

    planner: str
    n: int
    outcomes: int
    scenarios: int
    success: float
    classes_realised: float
    sign_correct: float
    arrived: float
    collision_free: float
    mean_steps: float
    seconds_per_scene: float
    thesis_outcomes: int
    thesis_success: float


@dataclass(frozen=True)
class HttgStudyResults:
    """``socnav bench httg``: Table 7.1."""

    rows: tuple[HttgRow, ...]
    params: dict[str, dict[str, Any]]
    seed: int
    quick: bool
    generator: str
    wall_seconds: float = 0.0
    files: tuple[str, ...] = ()
    findings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"study": "httg", "table": "7.1", **jsonable(self)}


@dataclass(frozen=True)
class ChompRow:
    """Table 7.2, one planner.

    Attributes:
        planner: ``"CHOMP"`` (as the thesis ran it), ``"CHOMP-surrogate l=..."`` (the named
            variant), ``"HTTG"`` or an HTTG variant.
        problems: problems run.
        success: % meeting the thesis' criterion (CHOMP: the desired passing side within 500
            iterations; HTTG: the desired side once everyone arrived, i.e. realised).
        sign_correct: % whose final trajectory has the desired side (HTTG: arrived or not).
        arrived: HTTG: % where both agents reached their destinations; CHOMP: NaN (its ends
            are fixed).
        success_collision_free: % successful without the two discs overlapping anywhere.
        already: CHOMP: % whose straight-line initialisation had the desired side already
            (solved at iteration 0); HTTG: NaN.
        iterations: mean iterations over the successful problems (CHOMP: covariant steps, 0
            for those already right; HTTG: steps until everyone arrived).
        iterations_nontrivial: CHOMP: the same over the successes that needed at least one
            step (the thesis' 80.3 can only be this or ``iterations``); HTTG: ``iterations``.
        iterations_all: mean over every problem (failures count their maximum).
        seconds: mean wall seconds per problem, one problem per call, to the stopping rule.
        ms_per_iteration: milliseconds per covariant step (CHOMP) or per step (HTTG): the
            summed time over the summed iterations of the problems with at least one.
        seconds_batched: HTTG only: wall seconds of one batched call over every problem,
            divided by the number of problems.
        thesis_success, thesis_iterations, thesis_seconds: the thesis' Table 7.2.
    """

    planner: str
    problems: int
    success: float
    sign_correct: float
    arrived: float
    success_collision_free: float
    already: float
    iterations: float
    iterations_nontrivial: float
    iterations_all: float
    seconds: float
    ms_per_iteration: float
    seconds_batched: float | None
    thesis_success: float
    thesis_iterations: float
    thesis_seconds: float


@dataclass(frozen=True)
class ChompStudyResults:
    """``socnav bench httg-chomp``: Table 7.2.

    ``speedup``: mean CHOMP seconds (the thesis' CHOMP, the first CHOMP row) over mean HTTG
    seconds (the first HTTG row), the same problems in the same run, as the thesis' means;
    ``speedup_batched`` the same against HTTG's batched call.
    """

    rows: tuple[ChompRow, ...]
    httg_params: dict[str, dict[str, Any]]
    chomp_params: dict[str, dict[str, Any]]
    seed: int
    quick: bool
    speedup: float
    speedup_batched: float
    wall_seconds: float = 0.0
    files: tuple[str, ...] = ()
    findings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"study": "httg-chomp", "table": "7.2", **jsonable(self)}


@dataclass(frozen=True)
class Summary:
    """Mean and sample sd (ddof 1) over the finite values; ``count`` of them."""

    mean: float
    sd: float
    count: int


@dataclass(frozen=True)
class PairedTest:
    """Paired Student's t-test of TANP against ORCA over the scenes where both are finite."""

    t: float
    p: float
    pairs: int
    better: str  # "TANP", "ORCA" or "" (no significant difference at p < 0.05)


@dataclass(frozen=True)
class TanpCell:
    """Fig. 7.6, one number of agents and condition: both planners on the same scenes.

    Attributes:
        n, condition: the configuration.
        summaries: ``{planner: {metric: Summary}}``.
        tests: ``{metric: PairedTest}``, the thesis-literal TANP against ORCA.
        tests_additions: the same for ``"TANP+additions"`` against ORCA (``better`` reads
            ``"TANP"`` for the variant).
        collisions: ``{planner: episodes with at least one collision involving a measured
            agent}``.
        arrivals: ``{planner: episodes where every measured agent arrived}``.
        samples: ``{planner: {metric: per-scene values}}``.
        community: ``{planner: {metric: Summary}}``, the community metric set (Francis et al.
            2023, :data:`planners.social_metrics.CROWD_METRICS`) of the measured agents, each
            scored as the robot among all others, over every scene with a value.
    """

    n: int
    condition: str
    scenarios: int
    summaries: dict[str, dict[str, Summary]]
    tests: dict[str, PairedTest]
    collisions: dict[str, int]
    arrivals: dict[str, int]
    samples: dict[str, dict[str, tuple[float, ...]]] = field(repr=False, default_factory=dict)
    community: dict[str, dict[str, Summary]] = field(default_factory=dict)
    tests_additions: dict[str, PairedTest] = field(default_factory=dict)


@dataclass(frozen=True)
class TanpStudyResults:
    """``socnav bench tanp``: Fig. 7.6."""

    cells: tuple[TanpCell, ...]
    planners: dict[str, dict[str, Any]]
    tuning: str
    seed: int
    quick: bool
    scenarios: int
    workers: int
    wall_seconds: float = 0.0
    errors: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    findings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"study": "tanp", "figure": "7.6", **jsonable(self)}
