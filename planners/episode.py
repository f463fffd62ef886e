"""The record of one run, saved and loaded losslessly (npz arrays + JSON metadata)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import SocnavError
from planners.jsonsafe import array_json
from planners.world import Scenario

#: Bumped when the file layout changes; :meth:`Episode.load` refuses unknown versions.
EPISODE_FORMAT = 1


class EpisodeFileError(SocnavError, ValueError):
    """An episode file that is missing, unreadable or of another format."""


@dataclass(frozen=True, eq=False)
class Episode:
    """Everything that happened in one simulation run.

    Attributes:
        scenario: the scenario that was run.
        times: ``(T,)`` seconds, ``times[0] == 0``.
        positions: ``(T, n, 2)`` metres, global frame.
        velocities: ``(T, n, 2)`` m/s; ``velocities[k]`` moved the agents from sample k-1 to k
            (zero at k = 0).
        goals: ``(T, n, 2)`` the goal each agent pursued at each sample, metres.
        arrival_times: ``(n,)`` seconds of first arrival at the (final) goal, NaN if never.
        collisions: ``(m, 3)`` int rows ``[sample, i, j]`` (i < j) where two discs began to
            overlap.
        planner_seconds: ``(T, P)`` wall seconds each of the P planner groups spent deciding
            the step that led to each sample (row 0 is zero).
        planner_names: the P planner names, in the scenario's policy order.
    """

    scenario: Scenario
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    goals: np.ndarray
    arrival_times: np.ndarray
    collisions: np.ndarray
    planner_seconds: np.ndarray
    planner_names: tuple[str, ...]

    _ARRAYS = ("times", "positions", "velocities", "goals", "arrival_times", "collisions",
               "planner_seconds")

    @property
    def n(self) -> int:
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """Seconds from start to the last sample (the experiment time)."""
        return float(self.times[-1])

    @property
    def success(self) -> bool:
        """Everyone arrived and no collision happened."""
        return bool(np.all(np.isfinite(self.arrival_times)) and self.collisions.shape[0] == 0)

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` file; the scenario and names are JSON in its ``meta`` entry."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"format": EPISODE_FORMAT, "scenario": self.scenario.to_dict(),
                "planner_names": list(self.planner_names)}
        with path.open("wb") as handle:
            np.savez_compressed(handle, meta=np.array(json.dumps(meta)),
                                **{name: getattr(self, name) for name in self._ARRAYS})
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Episode":
        """Read a file written by :meth:`save`.

        Raises:
            EpisodeFileError: if the file is missing, not an episode or of another format.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {name: data[name] for name in cls._ARRAYS}
        except FileNotFoundError:
            raise EpisodeFileError(f"{path}: no such file") from None
        except (KeyError, ValueError, OSError) as error:
            raise EpisodeFileError(f"{path}: not an episode file ({error})") from None
        if meta.get("format") != EPISODE_FORMAT:
            raise EpisodeFileError(f"{path}: episode format {meta.get('format')!r}, "
                                   f"expected {EPISODE_FORMAT}")
        return cls(scenario=Scenario.from_dict(meta["scenario"]),
                   planner_names=tuple(meta["planner_names"]), **arrays)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of the whole record (for browsers and exports)."""
        return {"scenario": self.scenario.to_dict(), "planner_names": list(self.planner_names),
                **{name: array_json(getattr(self, name)) for name in self._ARRAYS}}

    #: The arrays a seed determines: all but the wall-clock ``planner_seconds``.
    _SEEDED = tuple(a for a in _ARRAYS if a != "planner_seconds")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Episode):
            return NotImplemented
        return self._equal(other, self._ARRAYS)

    def same_run(self, other: "Episode") -> bool:
        """Equal in everything the scenario and its seed determine: every array but the
        wall-clock ``planner_seconds`` (two runs of one seed are ``same_run``, never ``==``)."""
        return self._equal(other, self._SEEDED)

    def _equal(self, other: "Episode", arrays: tuple[str, ...]) -> bool:
        return (self.scenario == other.scenario and self.planner_names == other.planner_names
                and all(np.array_equal(getattr(self, a), getattr(other, a), equal_nan=True)
                        for a in arrays))

    __hash__ = None  # type: ignore[assignment]
