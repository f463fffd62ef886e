"""One trial of the simulated pilot in a worker process: simulate, then analyse; only rows
(numbers) travel back, never episodes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from planners.lab import LabProtocol, LabTrial
from studies.lab_study.analysis import SegmentRow, TrialRow, analyse_trial, tracks_from_record

__all__ = ["TrialTask", "run_trial"]


@dataclass(frozen=True)
class TrialTask:
    """Everything one trial needs: who, which condition, the protocol, its seed."""

    session: int
    trial: int  # 1-based within the session
    condition: str
    planner: str
    params: Mapping[str, Any]
    protocol: Mapping[str, Any]  # LabProtocol keyword arguments (robot planner excluded)
    seed: int


def run_trial(task: TrialTask) -> tuple[list[SegmentRow], TrialRow]:
    """Simulate the trial with its gong cycle and analyse it (:func:`.analysis.analyse_trial`)."""
    protocol = LabProtocol(robot_planner=task.planner, robot_params=dict(task.params),
                           **dict(task.protocol))
    record = LabTrial(protocol, seed=task.seed).run()
    tracks = tracks_from_record(record, session=task.session, trial=task.trial,
                                condition=task.condition)
    return analyse_trial(tracks, scenario=record.episode.scenario, gongs=int(record.gongs.size),
                         rule_breaks=record.rule_breaks)
