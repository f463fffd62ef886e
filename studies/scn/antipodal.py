"""Homogeneous continuous SCN in antipodal scenes: completion, freezes and collisions per ``n``.

Protocol: for every ``n`` in ``agents`` and every seed in ``seeds``, the antipodal scene of
:func:`planners.scenarios.antipodal` (5 m circle, 0.6 m agents, ``dt`` = 0.1 s as ``socnav sim``,
30 s limit) with every agent running SCN at ``params`` (the defaults of
:class:`planners.policies.scn.SCNParams` unless given). Each episode is one of:

* *completed*: every agent arrived within the time limit;
* *frozen*: unfinished, and no agent still travelling moved more than :data:`FROZEN_METRES` (path
  length) during the last :data:`FROZEN_SECONDS` seconds (a deadlock);
* *unfinished, moving*: the other unfinished episodes (a livelock or a slow finish).

Collisions (onsets of two discs overlapping) are counted separately. Episodes run through
:func:`studies.sweep.run_tasks`; results do not depend on the number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from planners.scenarios import antipodal
from planners.sim import simulate
from studies.sweep import run_tasks

__all__ = ["FROZEN_METRES", "FROZEN_SECONDS", "format_antipodal_report", "run_antipodal_study"]

#: An unfinished episode whose travelling agents moved less than this (m) ...
FROZEN_METRES = 0.05
#: ... during its last this many seconds is frozen.
FROZEN_SECONDS = 5.0


@dataclass(frozen=True)
class EpisodeTask:
    """One episode (picklable): ``n`` agents, scene ``seed``, SCN ``params``, step ``dt`` (s)."""

    n: int
    seed: int
    params: tuple[tuple[str, Any], ...]
    dt: float
    time_limit: float


def run_episode(task: EpisodeTask) -> dict[str, Any]:
    """Simulate one scene; its outcome, collision onsets and time (runs in a worker)."""
    scenario = antipodal(task.n, seed=task.seed, planner="scn", params=dict(task.params),
                         dt=task.dt, time_limit=task.time_limit)
    ep = simulate(scenario)
    arrived = np.isfinite(ep.arrival_times)
    outcome = "completed"
    if not arrived.all():
        tail = ep.positions[ep.times >= ep.times[-1] - FROZEN_SECONDS - 1e-9]
        moved = np.linalg.norm(np.diff(tail, axis=0), axis=2).sum(axis=0)  # path length, m
        outcome = "frozen" if moved[~arrived].max() < FROZEN_METRES else "moving"
    return {"n": task.n, "seed": task.seed, "outcome": outcome,
            "arrived": int(arrived.sum()), "collisions": int(ep.collisions.shape[0]),
            "time": float(np.nanmax(ep.arrival_times)) if arrived.all() else None}


def run_antipodal_study(*, agents: Sequence[int] = (2, 3, 4, 5), seeds: Sequence[int] = range(20),
                        params: Mapping[str, Any] | None = None, dt: float = 0.1,
                        time_limit: float = 30.0, workers: int | None = None,
                        progress: bool = True) -> dict[str, Any]:
    """Run every (``n``, seed) episode; returns ``{"config", "cells": {n: summary}, "episodes"}``.

    A cell's summary: ``episodes``, ``completed``, ``frozen``, ``moving`` (counts),
    ``with_collision`` (episodes with at least one collision onset), ``frozen_seeds``, and
    ``mean_time`` (s, over completed episodes; ``None`` if none).
    """
    params = dict(params or {})
    tasks = [EpisodeTask(int(n), int(s), tuple(sorted(params.items())), float(dt),
                         float(time_limit)) for n in agents for s in seeds]
    rows = run_tasks(run_episode, tasks, workers=workers, progress=progress,
                     desc="scn-antipodal", unit="episode")
    cells = {}
    for n in agents:
        mine = [r for r in rows if r["n"] == n]
        times = [r["time"] for r in mine if r["time"] is not None]
        cells[int(n)] = {
            "episodes": len(mine),
            **{k: sum(r["outcome"] == k for r in mine) for k in ("completed", "frozen", "moving")},
            "with_collision": sum(r["collisions"] > 0 for r in mine),
            "frozen_seeds": [r["seed"] for r in mine if r["outcome"] == "frozen"],
            "mean_time": float(np.mean(times)) if times else None}
    config = {"agents": [int(n) for n in agents], "seeds": [int(s) for s in seeds],
              "params": params, "dt": dt, "time_limit": time_limit}
    return {"config": config, "cells": cells, "episodes": rows}


def format_antipodal_report(result: Mapping[str, Any]) -> str:
    """One line per ``n``: completion, frozen, moving-unfinished and collision rates."""
    c = result["config"]
    seeds = c["seeds"]
    lines = [f"Homogeneous SCN, antipodal scenes, dt = {c['dt']} s, {c['time_limit']:g} s limit, "
             f"seeds {seeds[0]}..{seeds[-1]}, params {c['params'] or 'defaults'}",
             f"frozen: unfinished, travelling agents moved < {FROZEN_METRES} m in the last "
             f"{FROZEN_SECONDS:g} s",
             f"{'n':>2} {'completed':>10} {'frozen':>8} {'moving':>8} {'collision':>10} "
             f"{'mean time, s':>13}  frozen seeds"]
    for n, cell in result["cells"].items():
        e = cell["episodes"]
        t = "-" if cell["mean_time"] is None else f"{cell['mean_time']:.2f}"
        lines.append(f"{n:>2} {cell['completed']:>4}/{e:<3} {cell['frozen']:>5}/{e:<2} "
                     f"{cell['moving']:>5}/{e:<2} {cell['with_collision']:>7}/{e:<2} {t:>13}  "
                     f"{cell['frozen_seeds']}")
    return "\n".join(lines)
