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
        planner: ``"CHOMP"``, ``"HTTG"`` or an HTTG variant.
        problems: problems run.
        success: % with the desired passing side (the thesis' criterion: CHOMP within 500
            iterations, HTTG once everyone arrived).
        success_collision_free: % with the desired passing side and no overlap of the discs.
        iterations: mean iterations (CHOMP: covariant steps to the desired side; HTTG: steps
            until everyone arrived) over the successful problems.
        iterations_all: the same over every problem (failures count their maximum).
        seconds: mean wall seconds per problem, one problem per call.
        seconds_batched: HTTG only: wall seconds of one batched call over every problem,
            divided by the number of problems.
        thesis_success, thesis_iterations, thesis_seconds: the thesis' Table 7.2.
    """

    planner: str
    problems: int
    success: float
    success_collision_free: float
    iterations: float
    iterations_all: float
    seconds: float
    seconds_batched: float | None
    thesis_success: float
    thesis_iterations: float
    thesis_seconds: float


@dataclass(frozen=True)
class ChompStudyResults:
    """``socnav bench httg-chomp``: Table 7.2."""

    rows: tuple[ChompRow, ...]
    httg_params: dict[str, dict[str, Any]]
    chomp_params: dict[str, Any]
    seed: int
    quick: bool
    speedup: float
    speedup_batched: float
    chomp_first_iteration: float = float("nan")  # % of problems on the desired side at step 1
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
        tests: ``{metric: PairedTest}``.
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
