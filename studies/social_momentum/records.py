"""Typed results of the section 5.3.1 study, serialised to ``results.json`` at the edge.

:class:`StudyResults` holds one :class:`CellResults` per planner and number of agents (the cells
of the planner x ``n`` grid), the paired t-tests (:class:`PairedTest`), the Lower Bound per ``n``
(:class:`LowerBound`), the claims (:class:`Claim`) and the configuration (:class:`StudyConfig`).
:meth:`StudyResults.to_dict` gives the JSON structure of ``results.json`` (grids as
``{metric: {label: {str(n): value}}}``, missing values ``None``) and
:meth:`StudyResults.from_dict` reads it back: ``from_dict(d).to_dict() == d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from studies.social_momentum.protocol import (DESCRIPTIONS, METRICS, THESIS_AGENTS,
                                              THESIS_LOWER_BOUND, THESIS_SCENARIOS,
                                              THESIS_TABLE_5_1, scenario_seed)

__all__ = ["Summary", "CountedSummary", "CellResults", "LowerBound", "PairedTest", "Claim",
           "PlannerConfig", "StudyConfig", "StudyResults"]


@dataclass(frozen=True)
class Summary:
    """Mean and sample standard deviation (``ddof = 1``) of one measure's finite values.

    In the measure's unit; ``None`` where undefined (no finite value; for ``sd``, fewer than two).
    """

    mean: float | None
    sd: float | None

    def to_dict(self) -> dict[str, Any]:
        """``{"mean", "sd"}``."""
        return {"mean": self.mean, "sd": self.sd}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Summary:
        """The inverse of :meth:`to_dict`."""
        return cls(mean=data["mean"], sd=data["sd"])


@dataclass(frozen=True)
class CountedSummary(Summary):
    """A :class:`Summary` over a subset of the episodes, with the subset's size ``episodes``."""

    episodes: int

    def to_dict(self) -> dict[str, Any]:
        """``{"mean", "sd", "episodes"}``."""
        return {"mean": self.mean, "sd": self.sd, "episodes": self.episodes}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CountedSummary:
        """The inverse of :meth:`to_dict`."""
        return cls(mean=data["mean"], sd=data["sd"], episodes=data["episodes"])


@dataclass(frozen=True)
class CellResults:
    """One planner at one number of agents ``n``, over the study's ``S`` scenarios.

    Attributes:
        summaries: per measure (the thesis' :data:`~.protocol.METRICS` first, then the further
            measures of ``"metrics"`` in ``results.json``), over the episodes where it is finite.
        complexity_all_arrived: the complexity index over the episodes where all ``n`` agents
            arrived.
        collisions: contact onsets, summed over the episodes.
        collision_episodes: episodes with at least one collision.
        arrivals: agents that reached their goals, summed over the episodes.
        success: episodes in which every agent arrived without a collision.
        episodes: episodes run (``S``).
        failed_episodes: episodes that raised (all their values NaN / ``None``).
        samples: per thesis measure, ``S`` values in scenario order (``None`` where missing).
    """

    summaries: Mapping[str, Summary]
    complexity_all_arrived: CountedSummary
    collisions: int
    collision_episodes: int
    arrivals: int
    success: int
    episodes: int
    failed_episodes: int
    samples: Mapping[str, tuple[float | None, ...]]


@dataclass(frozen=True)
class LowerBound:
    """The Lower Bound complexity (section 5.3.1.2) of one ``n``'s ``S`` scenarios.

    ``mean``, ``minimum`` and ``maximum`` over the finite values (``None`` if there is none);
    ``samples`` in scenario order (``None`` where it could not be computed).
    """

    mean: float | None
    minimum: float | None
    maximum: float | None
    samples: tuple[float | None, ...]


@dataclass(frozen=True)
class PairedTest:
    """A paired Student's t-test of the reference planner against ``other`` at ``n`` agents.

    ``t`` is positive where the reference's values are larger; ``p`` is two-sided; either is
    ``None`` where undefined (fewer than two paired finite values).
    """

    metric: str
    n: int
    reference: str
    other: str
    t: float | None
    p: float | None

    @property
    def pair(self) -> str:
        """``"REFERENCE-OTHER"``, e.g. ``"SM-SF"`` (the label of Table 5.1)."""
        return f"{self.reference}-{self.other}"

    def to_dict(self) -> dict[str, Any]:
        """``{"metric", "n", "pair", "t", "p"}``."""
        return {"metric": self.metric, "n": self.n, "pair": self.pair, "t": self.t, "p": self.p}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], reference: str) -> PairedTest:
        """The inverse of :meth:`to_dict`; ``pair`` must start with ``reference + "-"``."""
        pair = str(data["pair"])
        if not pair.startswith(reference + "-"):
            raise ValueError(f"t-test pair {pair!r} does not start with the reference "
                             f"{reference!r}")
        return cls(metric=data["metric"], n=data["n"], reference=reference,
                   other=pair[len(reference) + 1:], t=data["t"], p=data["p"])


@dataclass(frozen=True)
class Claim:
    """One claim of section 5.3.1.3 checked against the results.

    ``reproduced`` is ``None`` when the run lacks the planners or sizes to test it; ``detail``
    gives the numbers behind the verdict.
    """

    claim: str
    reproduced: bool | None
    detail: str

    def to_dict(self) -> dict[str, Any]:
        """``{"claim", "reproduced", "detail"}``."""
        return {"claim": self.claim, "reproduced": self.reproduced, "detail": self.detail}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Claim:
        """The inverse of :meth:`to_dict`."""
        return cls(claim=data["claim"], reproduced=data["reproduced"], detail=data["detail"])


@dataclass(frozen=True)
class PlannerConfig:
    """A planner as the study ran it: registry name and every parameter value."""

    planner: str
    params: Mapping[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """``{"planner", "params"}``."""
        return {"planner": self.planner, "params": dict(self.params)}


@dataclass(frozen=True)
class StudyConfig:
    """How the study ran.

    Attributes:
        scenarios: scenarios per number of agents (``S``).
        agents: the numbers of agents, in the order asked.
        seed: the study seed (scenario seeds by :func:`~.protocol.scenario_seed`).
        quick: whether quick mode capped ``scenarios``.
        workers: worker processes used.
        planners: by study label, in order; the first is the t-tests' reference.
        scenario: the scenario generator settings (:data:`~.protocol.SCENARIO`).
        alpha: significance level of the figures' markers.
    """

    scenarios: int
    agents: tuple[int, ...]
    seed: int
    quick: bool
    workers: int
    planners: Mapping[str, PlannerConfig]
    scenario: Mapping[str, Any]
    alpha: float

    @property
    def reference(self) -> str:
        """The reference planner's label (the first planner)."""
        return next(iter(self.planners))

    def to_dict(self) -> dict[str, Any]:
        """The ``"config"`` block of ``results.json``, with the scenario seeds and the
        descriptions of :data:`~.protocol.DESCRIPTIONS`."""
        return {
            "scenarios": self.scenarios, "agents": list(self.agents), "seed": self.seed,
            "quick": self.quick, "workers": self.workers,
            "planners": {label: p.to_dict() for label, p in self.planners.items()},
            "reference": self.reference, "scenario": dict(self.scenario),
            "scenario_seed": DESCRIPTIONS["scenario_seed"],
            "scenario_seeds": {str(n): [scenario_seed(self.seed, n, s)
                                        for s in range(self.scenarios)] for n in self.agents},
            "braid_projection": DESCRIPTIONS["braid_projection"],
            "ttest": DESCRIPTIONS["ttest"],
            "figure_error_bars": DESCRIPTIONS["figure_error_bars"],
            "alpha": self.alpha,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudyConfig:
        """The inverse of :meth:`to_dict` (the derived entries are recomputed, not read)."""
        return cls(scenarios=data["scenarios"], agents=tuple(data["agents"]), seed=data["seed"],
                   quick=data["quick"], workers=data["workers"],
                   planners={label: PlannerConfig(planner=p["planner"], params=dict(p["params"]))
                             for label, p in data["planners"].items()},
                   scenario=dict(data["scenario"]), alpha=data["alpha"])


@dataclass(frozen=True)
class StudyResults:
    """Everything the section 5.3.1 study measured.

    Attributes:
        cells: ``cells[label][n]``, planners in study order, sizes in the order asked.
        ttests: the reference against every other planner, by metric, then ``n``, then planner.
        lower_bounds: by ``n``.
        errors: the first 50 errors of episodes that failed (each counted as NaN).
        config: how the study ran.
        claims: the claims of section 5.3.1.3 (:func:`~.claims.evaluate_claims`).
        wall_seconds: wall time of the run, s.
        files: the files written (``results.json`` first), empty without an output folder.
    """

    cells: Mapping[str, Mapping[int, CellResults]]
    ttests: tuple[PairedTest, ...]
    lower_bounds: Mapping[int, LowerBound]
    errors: tuple[str, ...]
    config: StudyConfig
    claims: tuple[Claim, ...] = ()
    wall_seconds: float = math.nan
    files: tuple[str, ...] = ()

    @property
    def labels(self) -> list[str]:
        """The planners' study labels, the reference first."""
        return list(self.cells)

    @property
    def sizes(self) -> list[int]:
        """The numbers of agents, in the order asked."""
        return list(next(iter(self.cells.values())))

    def summary(self, metric: str, label: str, n: int) -> Summary:
        """The summary of ``metric`` for planner ``label`` at ``n`` agents."""
        return self.cells[label][n].summaries[metric]

    def mean(self, metric: str, label: str, n: int) -> float:
        """The mean of ``metric`` for ``label`` at ``n`` agents; NaN where undefined."""
        value = self.summary(metric, label, n).mean
        return math.nan if value is None else float(value)

    def find_test(self, metric: str, n: int, pair: str) -> PairedTest | None:
        """The t-test of ``metric`` at ``n`` for ``pair`` (e.g. ``"SM-SF"``), or ``None``."""
        for row in self.ttests:
            if row.metric == metric and row.n == n and row.pair == pair:
                return row
        return None

    def _grid(self, value: Callable[[CellResults], Any]) -> dict[str, dict[str, Any]]:
        """``{label: {str(n): value(cell)}}``."""
        return {label: {str(n): value(cell) for n, cell in per_size.items()}
                for label, per_size in self.cells.items()}

    def to_dict(self) -> dict[str, Any]:
        """The JSON structure of ``results.json`` (keys in the file's order).

        ``{"complexity": {P: {N: {"mean", "sd"}}}, "path_irregularity": {...},
        "ttests": [{"metric", "n", "pair", "t", "p"}], "lower_bound": {N: mean},
        "lower_bound_range": {N: [min, max]}, "collisions": {P: {N: count}},
        "collision_episodes", "arrivals", "success", "episodes", "failed_episodes"`` (counts
        per planner and ``N``), ``"complexity_all_arrived": {P: {N: {"mean", "sd",
        "episodes"}}}, "errors", "metrics": {measure: {P: {N: {"mean", "sd"}}}},
        "samples": {metric: {P: {N: [...]}}, "lower_bound": {N: [...]}}, "config", "thesis",
        "claims", "wall_seconds", "files"}``, with ``N`` as strings; missing values ``None``.
        """
        first = next(iter(self.cells.values()))
        extra = [m for m in next(iter(first.values())).summaries if m not in METRICS]
        out: dict[str, Any] = {metric: self._grid(lambda c, m=metric: c.summaries[m].to_dict())
                               for metric in METRICS}
        out["ttests"] = [row.to_dict() for row in self.ttests]
        out["lower_bound"] = {str(n): lb.mean for n, lb in self.lower_bounds.items()}
        out["lower_bound_range"] = {str(n): [lb.minimum, lb.maximum]
                                    for n, lb in self.lower_bounds.items()}
        out["collisions"] = self._grid(lambda c: c.collisions)
        out["collision_episodes"] = self._grid(lambda c: c.collision_episodes)
        out["arrivals"] = self._grid(lambda c: c.arrivals)
        out["success"] = self._grid(lambda c: c.success)
        out["episodes"] = self._grid(lambda c: c.episodes)
        out["failed_episodes"] = self._grid(lambda c: c.failed_episodes)
        out["complexity_all_arrived"] = self._grid(lambda c: c.complexity_all_arrived.to_dict())
        out["errors"] = list(self.errors)
        out["metrics"] = {metric: self._grid(lambda c, m=metric: c.summaries[m].to_dict())
                          for metric in extra}
        out["samples"] = {metric: self._grid(lambda c, m=metric: list(c.samples[m]))
                          for metric in METRICS}
        out["samples"]["lower_bound"] = {str(n): list(lb.samples)
                                         for n, lb in self.lower_bounds.items()}
        out["config"] = self.config.to_dict()
        out["thesis"] = {"table_5_1": [dict(row) for row in THESIS_TABLE_5_1],
                         "lower_bound": THESIS_LOWER_BOUND, "scenarios": THESIS_SCENARIOS,
                         "agents": list(THESIS_AGENTS)}
        out["claims"] = [claim.to_dict() for claim in self.claims]
        out["wall_seconds"] = self.wall_seconds
        out["files"] = list(self.files)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudyResults:
        """Read back :meth:`to_dict`'s structure (e.g. a loaded ``results.json``).

        The ``"thesis"`` block and the derived ``"config"`` entries are constants of the
        protocol and are not read.
        """
        config = StudyConfig.from_dict(data["config"])
        extra = data["metrics"]

        def cell(label: str, key: str) -> CellResults:
            summaries = {m: Summary.from_dict(data[m][label][key]) for m in METRICS}
            summaries.update({m: Summary.from_dict(extra[m][label][key]) for m in extra})
            return CellResults(
                summaries=summaries,
                complexity_all_arrived=CountedSummary.from_dict(
                    data["complexity_all_arrived"][label][key]),
                collisions=data["collisions"][label][key],
                collision_episodes=data["collision_episodes"][label][key],
                arrivals=data["arrivals"][label][key], success=data["success"][label][key],
                episodes=data["episodes"][label][key],
                failed_episodes=data["failed_episodes"][label][key],
                samples={m: tuple(data["samples"][m][label][key]) for m in METRICS})

        cells = {label: {int(key): cell(label, key) for key in per_size}
                 for label, per_size in data[METRICS[0]].items()}
        lower = {int(key): LowerBound(mean=data["lower_bound"][key],
                                      minimum=data["lower_bound_range"][key][0],
                                      maximum=data["lower_bound_range"][key][1],
                                      samples=tuple(data["samples"]["lower_bound"][key]))
                 for key in data["lower_bound"]}
        return cls(cells=cells,
                   ttests=tuple(PairedTest.from_dict(row, config.reference)
                                for row in data["ttests"]),
                   lower_bounds=lower, errors=tuple(data["errors"]), config=config,
                   claims=tuple(Claim.from_dict(c) for c in data["claims"]),
                   wall_seconds=data["wall_seconds"], files=tuple(data["files"]))
