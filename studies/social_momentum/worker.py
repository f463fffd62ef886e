"""What one worker process does: one ``n``, a chunk of scenario indices, every planner.

Workers send back only numbers (:class:`ChunkResult`), never episodes, so a task's result is
small whatever the episode length.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from planners.errors import SocnavError
from studies.social_momentum.protocol import FIELDS, SCENARIO, scenario_seed

__all__ = ["ResolvedPlanner", "ChunkTask", "ChunkResult", "run_chunk"]


class ResolvedPlanner(NamedTuple):
    """A planner of the study: its study label, registry name and parameters (as given)."""

    label: str
    name: str
    params: dict[str, Any]


class ChunkTask(NamedTuple):
    """One task: scenarios ``indices`` with ``n`` agents in a study seeded ``seed``.

    ``episodes_dir``: where to save every episode (``n{N}/{LABEL}_{s}.npz``), or ``None``.
    """

    n: int
    indices: list[int]
    seed: int
    planners: list[ResolvedPlanner]
    episodes_dir: str | None


class ChunkResult(NamedTuple):
    """A task's numbers: per scenario index, its Lower Bound and, per planner label, a tuple of
    :data:`~.protocol.FIELDS` (NaN where an episode failed); the errors, as text."""

    n: int
    indices: list[int]
    lower_bounds: list[float]
    rows: dict[str, list[tuple[float, ...]]]
    errors: list[str]


#: Lower Bounds already computed in this process, by (n, relative permutation).
_LOWER_BOUNDS: dict[tuple[int, tuple[int, ...]], float] = {}


def lower_bound(starts: np.ndarray, goals: np.ndarray) -> float:
    """Lower Bound complexity of a scenario (section 5.3.1.2), cached per process.

    ``starts`` and ``goals`` are ``(n, 2)``, m. The bound depends only on the permutation taking
    the agents' order along x at the start to their order at the goals (every antipodal
    scenario is a full reversal), so it is computed once per relative permutation: the exact
    search for n = 5 takes a fraction of a second.
    """
    from planners.topology import lower_bound_braid

    start_order = np.argsort(starts[:, 0], kind="stable")
    goal_rank = np.empty(len(goals), dtype=int)
    goal_rank[np.argsort(goals[:, 0], kind="stable")] = np.arange(len(goals))
    key = (len(starts), tuple(int(r) for r in goal_rank[start_order]))
    if key not in _LOWER_BOUNDS:
        _LOWER_BOUNDS[key] = float(lower_bound_braid(starts, goals, 0.0)[1])
    return _LOWER_BOUNDS[key]


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Run every planner on every scenario of ``task``; numbers only.

    The first planner's scenario gives the Lower Bound. An episode that raises a
    :class:`~planners.errors.SocnavError` is recorded as NaN and its error kept, never hidden.
    """
    from planners.metrics import episode_metrics
    from planners.social_metrics import crowd_navigation_metrics
    from planners.scenarios import antipodal
    from planners.sim import simulate

    n, indices, seed, planners, episodes_dir = task
    lower: list[float] = []
    rows: dict[str, list[tuple[float, ...]]] = {p.label: [] for p in planners}
    errors: list[str] = []
    missing = tuple(math.nan for _ in FIELDS)
    options = {key: value for key, value in SCENARIO.items() if key != "generator"}
    for index in indices:
        s_seed = scenario_seed(seed, n, index)
        for k, (label, name, params) in enumerate(planners):
            try:
                scenario = antipodal(n, seed=s_seed, planner=name, params=params, **options)
            except SocnavError as error:
                errors.append(f"n={n} scenario={index} seed={s_seed} {label}: {error}")
                rows[label].append(missing)
                continue
            if k == 0:
                try:
                    lower.append(lower_bound(scenario.starts, scenario.goals))
                except SocnavError as error:
                    errors.append(f"n={n} scenario={index} seed={s_seed} Lower Bound: {error}")
                    lower.append(math.nan)
            try:
                episode = simulate(scenario)
                if episodes_dir is not None:
                    episode.save(Path(episodes_dir) / f"n{n}" / f"{label}_{index:04d}.npz")
                m = episode_metrics(episode)
                m.update({f"community_{name}": value
                          for name, value in crowd_navigation_metrics(episode).items()})
                rows[label].append(tuple(math.nan if m[f] is None else float(m[f])
                                         for f in FIELDS))
            except SocnavError as error:  # recorded, never hidden: the episode counts as NaN
                errors.append(f"n={n} scenario={index} seed={s_seed} {label}: {error}")
                rows[label].append(missing)
        if len(lower) < len(rows[planners[0].label]):
            lower.append(math.nan)
    return ChunkResult(n=n, indices=list(indices), lower_bounds=lower, rows=rows, errors=errors)
