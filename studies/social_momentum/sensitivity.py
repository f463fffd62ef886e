"""The ORCA sensitivity sweep: how ORCA's completion and complexity depend on its settings.

ORCA's time horizon (:data:`~.protocol.SENSITIVITY_HORIZONS`, s) x preferred-velocity noise
(:data:`~.protocol.SENSITIVITY_NOISE`, m/s), every other parameter as the study ran ORCA, on
the study's first ``scenarios`` scenes of each ``n`` (fewer than the study's: the sweep runs 12
ORCA configurations per scene). Per cell: the fraction of scenes completed (all agents arrived
before the time limit), and the complexity and the path irregularity (divergence variation)
over the completed episodes.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import numpy as np

from studies.social_momentum.protocol import SENSITIVITY_HORIZONS, SENSITIVITY_NOISE
from studies.social_momentum.records import SensitivityCell, SensitivityTable
from studies.social_momentum.statistics import COLUMN, completed, summarise
from studies.social_momentum.worker import ChunkTask, ResolvedPlanner

__all__ = ["sensitivity_planners", "sensitivity_table"]


def _label(horizon: float, noise: float) -> str:
    return f"ORCA[h={horizon:g},noise={noise:g}]"


def sensitivity_planners(params: Mapping[str, Any], name: str = "orca"
                         ) -> list[ResolvedPlanner]:
    """The 12 ORCA configurations of the sweep, ``params`` overridden by each cell's values."""
    return [ResolvedPlanner(_label(h, s), name,
                            {**dict(params), "time_horizon": h, "pref_noise": s})
            for h in SENSITIVITY_HORIZONS for s in SENSITIVITY_NOISE]


def sensitivity_table(params: Mapping[str, Any], sizes: Sequence[int], scenarios: int,
                      seed: int, run: Callable[[list[ChunkTask]], Mapping[str, Mapping[int,
                                                                                   np.ndarray]]],
                      name: str = "orca") -> SensitivityTable:
    """Run the sweep with ``run`` (tasks -> ``{label: {n: (scenarios, FIELDS) array}}``)."""
    planners = sensitivity_planners(params, name)
    tasks = [ChunkTask(n, list(range(start, min(scenarios, start + 5))), int(seed), planners,
                       None) for n in sorted(sizes, reverse=True)
             for start in range(0, scenarios, 5)]
    data = run(tasks)
    cells = []
    for h in SENSITIVITY_HORIZONS:
        for s in SENSITIVITY_NOISE:
            for n in sizes:
                rows = data[_label(h, s)][n]
                done = completed(rows, n)
                cells.append(SensitivityCell(
                    time_horizon=h, noise=s, n=n, scenes=int(rows.shape[0]),
                    completion=float(done.mean()),
                    complexity=summarise(np.where(done, rows[:, COLUMN["complexity"]], np.nan)),
                    path_irregularity=summarise(
                        np.where(done, rows[:, COLUMN["path_irregularity"]], np.nan))))
    return SensitivityTable(scenarios=scenarios, params=dict(params), cells=tuple(cells))
