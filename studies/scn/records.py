"""Typed results of the SCN studies, serialised to ``results.json`` at the edge.

Every record has ``to_dict()`` (JSON-ready) and ``from_dict()`` (its inverse:
``Record.from_dict(r.to_dict()) == r``). Missing values (an undefined t-test) are ``None``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

__all__ = ["ANALYSES", "Claim", "GameAnalysis", "GameCell", "GamesConfig", "GamesResults", "PairedTest", "RoundTest",
           "Spread", "stars"]


def stars(p: float | None) -> str:
    """The thesis' significance marks: ``***`` p < 0.001, ``**`` < 0.01, ``*`` < 0.05, else ``""``."""
    if p is None or not math.isfinite(p):
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else ""


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass(frozen=True)
class PairedTest:
    """A paired Student's t-test of ``a - b`` (``scipy.stats.ttest_rel``) over ``pairs`` pairs.

    ``mean_a``, ``mean_b`` in the measure's unit; ``t``, ``p`` ``None`` when undefined (fewer than
    two pairs, or all differences equal).
    """

    mean_a: float | None
    mean_b: float | None
    t: float | None
    p: float | None
    pairs: int

    @property
    def stars(self) -> str:
        return stars(self.p)

    def to_dict(self) -> dict[str, Any]:
        return {"mean_a": self.mean_a, "mean_b": self.mean_b, "t": self.t, "p": self.p,
                "pairs": self.pairs, "stars": self.stars}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "PairedTest":
        return cls(mean_a=d["mean_a"], mean_b=d["mean_b"], t=d["t"], p=d["p"], pairs=d["pairs"])


@dataclass(frozen=True)
class RoundTest(PairedTest):
    """A :class:`PairedTest` at one round (entropy or progress profile)."""

    round: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"round": self.round, **super().to_dict()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "RoundTest":
        return cls(mean_a=d["mean_a"], mean_b=d["mean_b"], t=d["t"], p=d["p"], pairs=d["pairs"],
                   round=d["round"])


@dataclass(frozen=True)
class Spread:
    """Mean and 25th/75th percentiles of a measure (the thesis' error bars), over ``count`` values."""

    mean: float | None
    p25: float | None
    p75: float | None
    count: int

    def to_dict(self) -> dict[str, Any]:
        return {k: _clean(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Spread":
        return cls(**{f.name: d[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class Claim:
    """One claim of the thesis checked against the measurements."""

    key: str
    text: str
    reproduced: bool
    measured: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "reproduced", bool(self.reproduced))  # numpy bools too

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Claim":
        return cls(**d)


#: The two paired analyses of the games study: over the games both planners completed (the
#: thesis': unfinished games discarded), and over all games with unfinished agents censored.
ANALYSES = ("completed", "all")


@dataclass(frozen=True)
class GameAnalysis:
    """One paired analysis of the section 3.4 study at one ``n``: SCN (``a``) vs GREEDY (``b``).

    Attributes:
        sample: ``"completed"`` (the thesis': the games both planners completed; unfinished
            ones discarded) or ``"all"`` (every game; an agent that never arrives counts
            ``max_rounds`` as its time to destination, one never free ``max_rounds`` as its time
            to get free, and its progress per round is the distance it gained over
            ``max_rounds``).
        pairs: games in the paired sample.
        entropy_profile, progress_profile: per planner, the mean over the sample of the mean
            over agents, per round (entropy in bits after rounds 0..R; progress in tiles gained
            in rounds 1..R; finished games count as 0).
        entropy_tests, progress_tests: the paired t-test at every round (Figs. 3.11-3.12).
        entropy, progress, time, free: the table's measures, each a paired t-test over games of
            per-game means over agents: mean entropy over an agent's travelling rounds (bits),
            mean progress per round while travelling (tiles/round), time to destination
            (rounds), time to get free (rounds: first round after which no travelling agent is
            ahead).
        time_spread, free_spread: per planner, mean and 25-75 percentiles over all agents of
            the sample (Fig. 3.13's bars).
    """

    sample: str
    pairs: int
    entropy_profile: Mapping[str, tuple[float, ...]]
    progress_profile: Mapping[str, tuple[float, ...]]
    entropy_tests: tuple[RoundTest, ...]
    progress_tests: tuple[RoundTest, ...]
    entropy: PairedTest
    progress: PairedTest
    time: PairedTest
    free: PairedTest
    time_spread: Mapping[str, Spread]
    free_spread: Mapping[str, Spread]

    def to_dict(self) -> dict[str, Any]:
        return {
            "sample": self.sample, "pairs": self.pairs,
            "entropy_profile": {k: list(v) for k, v in self.entropy_profile.items()},
            "progress_profile": {k: list(v) for k, v in self.progress_profile.items()},
            "entropy_tests": [t.to_dict() for t in self.entropy_tests],
            "progress_tests": [t.to_dict() for t in self.progress_tests],
            "entropy": self.entropy.to_dict(), "progress": self.progress.to_dict(),
            "time": self.time.to_dict(), "free": self.free.to_dict(),
            "time_spread": {k: v.to_dict() for k, v in self.time_spread.items()},
            "free_spread": {k: v.to_dict() for k, v in self.free_spread.items()},
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "GameAnalysis":
        return cls(
            sample=d["sample"], pairs=d["pairs"],
            entropy_profile={k: tuple(v) for k, v in d["entropy_profile"].items()},
            progress_profile={k: tuple(v) for k, v in d["progress_profile"].items()},
            entropy_tests=tuple(RoundTest.from_dict(t) for t in d["entropy_tests"]),
            progress_tests=tuple(RoundTest.from_dict(t) for t in d["progress_tests"]),
            entropy=PairedTest.from_dict(d["entropy"]), progress=PairedTest.from_dict(d["progress"]),
            time=PairedTest.from_dict(d["time"]), free=PairedTest.from_dict(d["free"]),
            time_spread={k: Spread.from_dict(v) for k, v in d["time_spread"].items()},
            free_spread={k: Spread.from_dict(v) for k, v in d["free_spread"].items()},
        )


@dataclass(frozen=True)
class GameCell:
    """The section 3.4 study at one number of agents ``n``.

    Attributes:
        n: agents per game; ``games``: games drawn.
        outcomes: per planner, games ``"completed"`` / ``"deadlock"`` / ``"livelock"`` (the rules
            of :meth:`planners.grid_game.GameRecord.outcome`).
        collisions: per planner, rounds with two agents on a tile or swapping (0 expected).
        analyses: per sample of :data:`ANALYSES`, the :class:`GameAnalysis`.
    """

    n: int
    games: int
    outcomes: Mapping[str, Mapping[str, int]]
    collisions: Mapping[str, int]
    analyses: Mapping[str, GameAnalysis]

    @property
    def completed(self) -> GameAnalysis:
        """The thesis' analysis (games both planners completed)."""
        return self.analyses["completed"]

    def rate(self, planner: str, outcome: str) -> float:
        """Fraction of the games of ``planner`` with ``outcome``."""
        return self.outcomes[planner][outcome] / self.games if self.games else float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "games": self.games,
                "outcomes": {k: dict(v) for k, v in self.outcomes.items()},
                "collisions": dict(self.collisions),
                "analyses": {k: v.to_dict() for k, v in self.analyses.items()}}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "GameCell":
        return cls(n=d["n"], games=d["games"],
                   outcomes={k: dict(v) for k, v in d["outcomes"].items()},
                   collisions=dict(d["collisions"]),
                   analyses={k: GameAnalysis.from_dict(v) for k, v in d["analyses"].items()})


@dataclass(frozen=True)
class GamesConfig:
    """How the section 3.4 study was run (enough to rerun it)."""

    games: int
    agents: tuple[int, ...]
    seed: int
    quick: bool
    lam: float
    k: int
    eps: float
    max_rounds: int
    grid: int
    backend: str
    actions: str = "thesis"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["agents"] = list(self.agents)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "GamesConfig":
        return cls(**{**d, "agents": tuple(d["agents"])})


@dataclass(frozen=True)
class GamesResults:
    """The whole section 3.4 study: one :class:`GameCell` per ``n``, claims, configuration."""

    cells: Mapping[int, GameCell]
    claims: tuple[Claim, ...]
    config: GamesConfig
    wall_seconds: float = 0.0
    files: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"study": "scn-games", "config": self.config.to_dict(),
                "cells": {str(n): c.to_dict() for n, c in self.cells.items()},
                "claims": [c.to_dict() for c in self.claims],
                "wall_seconds": self.wall_seconds, "files": list(self.files)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "GamesResults":
        return cls(cells={int(n): GameCell.from_dict(c) for n, c in d["cells"].items()},
                   claims=tuple(Claim.from_dict(c) for c in d["claims"]),
                   config=GamesConfig.from_dict(d["config"]), wall_seconds=d["wall_seconds"],
                   files=tuple(d["files"]))
