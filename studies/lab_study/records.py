"""Typed results of the lab study's simulated pilot, serialised to ``results.json`` at the edge.

:class:`PilotResults` holds the configuration (:class:`PilotConfig`), every trial's row and every
close-interaction segment (:mod:`.analysis`), the mixed model of every measure
(:class:`~.statistics.MeasureModel`), the thesis' directions of effects checked against the
pilot's expected means (:class:`DirectionCheck`) and the robot's community metrics per condition.
``PilotResults.from_dict(r.to_dict()).to_dict() == r.to_dict()``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

from studies.lab_study.analysis import SegmentRow, TrialRow
from studies.lab_study.statistics import MeasureModel

__all__ = ["PilotConfig", "DirectionCheck", "PilotResults"]


@dataclass(frozen=True)
class PilotConfig:
    """What was run: sessions x trials (one condition each, counterbalanced), the conditions,
    the simulated humans, the trial's length and the protocol's parameters."""

    sessions: int
    trials: int
    seed: int
    quick: bool
    duration: float
    conditions: tuple[dict[str, Any], ...]
    human_planner: str
    protocol: dict[str, Any]
    likert: str

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["conditions"] = [dict(c) for c in self.conditions]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PilotConfig":
        return cls(**{**data, "conditions": tuple(dict(c) for c in data["conditions"])})


@dataclass(frozen=True)
class DirectionCheck:
    """A direction of effect the thesis reports (e.g. "ORCA: lowest acceleration") against the
    pilot: the condition with that extreme expected mean, and whether the pilot's ANOVA found
    the condition significant for the measure."""

    dataset: str
    measure: str
    which: str
    thesis: str
    pilot: str | None
    agrees: bool
    significant: bool
    text: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PilotResults:
    """Everything the pilot produced."""

    config: PilotConfig
    trials: tuple[TrialRow, ...]
    segments: tuple[SegmentRow, ...]
    models: tuple[MeasureModel, ...]
    directions: tuple[DirectionCheck, ...]
    robot_metrics: dict[str, dict[str, float | None]]

    def model(self, dataset: str, measure: str) -> MeasureModel:
        """The model of one measure."""
        for m in self.models:
            if m.dataset == dataset and m.measure == measure:
                return m
        raise KeyError((dataset, measure))

    def to_dict(self) -> dict[str, Any]:
        return {"config": self.config.to_dict(),
                "trials": [asdict(t) for t in self.trials],
                "segments": [asdict(s) for s in self.segments],
                "models": [m.to_dict() for m in self.models],
                "directions": [d.to_dict() for d in self.directions],
                "robot_metrics": {k: dict(v) for k, v in self.robot_metrics.items()}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PilotResults":
        return cls(config=PilotConfig.from_dict(data["config"]),
                   trials=tuple(TrialRow(**t) for t in data["trials"]),
                   segments=tuple(SegmentRow(**s) for s in data["segments"]),
                   models=tuple(MeasureModel.from_dict(m) for m in data["models"]),
                   directions=tuple(DirectionCheck(**d) for d in data["directions"]),
                   robot_metrics={k: dict(v) for k, v in data["robot_metrics"].items()})
