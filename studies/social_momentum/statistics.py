"""Statistics of the section 5.3.1 study: summaries per cell, the Lower Bound, paired t-tests.

Inputs are the per-episode numbers the workers send back: for every planner label and number
of agents ``n``, an array ``(S, len(FIELDS))`` (``S`` scenarios, columns :data:`~.protocol.FIELDS`,
NaN where an episode failed), and for every ``n`` the Lower Bounds ``(S,)``.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from studies.social_momentum.protocol import EXTRA_METRICS, FIELDS, METRICS
from studies.social_momentum.records import (CellResults, CountedSummary, LowerBound,
                                             PairedTest, Summary)

__all__ = ["finite_or_none", "summarise", "paired_ttest", "cell_results", "lower_bound",
           "paired_tests"]

#: Column of each field in the workers' arrays.
COLUMN = {f: k for k, f in enumerate(FIELDS)}


def finite_or_none(value: float) -> float | None:
    """``float(value)``, or ``None`` where it is NaN or infinite (JSON has neither)."""
    value = float(value)
    return value if math.isfinite(value) else None


def summarise(values: np.ndarray) -> Summary:
    """Mean and sample sd (``ddof = 1``) of the finite entries of ``values`` ``(S,)``."""
    finite = values[np.isfinite(values)]
    mean = float(finite.mean()) if finite.size else math.nan
    sd = float(finite.std(ddof=1)) if finite.size > 1 else math.nan
    return Summary(mean=finite_or_none(mean), sd=finite_or_none(sd))


def paired_ttest(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    """Paired Student's t-test of ``a`` against ``b`` (both ``(S,)``) over the pairs where both
    are finite: ``(t, p two-sided, dof = pairs - 1)``.

    NaN ``t``, ``p`` with fewer than two pairs; ``t = 0``, ``p = 1`` when every paired difference
    is exactly 0 (where ``scipy.stats.ttest_rel`` gives NaN).
    """
    from scipy import stats

    keep = np.isfinite(a) & np.isfinite(b)
    if keep.sum() < 2:
        return math.nan, math.nan, int(max(keep.sum() - 1, 0))
    if np.all(a[keep] == b[keep]):  # identical samples: no difference at all (scipy: NaN)
        return 0.0, 1.0, int(keep.sum() - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        result = stats.ttest_rel(a[keep], b[keep])
    return float(result.statistic), float(result.pvalue), int(keep.sum() - 1)


def cell_results(rows: np.ndarray, n: int) -> CellResults:
    """The record of one planner at ``n`` agents from its episodes ``rows`` ``(S, len(FIELDS))``."""
    col = COLUMN
    complete = rows[:, col["arrivals"]] == n
    arrived = summarise(rows[complete, col["complexity"]])
    return CellResults(
        summaries={metric: summarise(rows[:, col[metric]]) for metric in METRICS + EXTRA_METRICS},
        complexity_all_arrived=CountedSummary(mean=arrived.mean, sd=arrived.sd,
                                              episodes=int(complete.sum())),
        collisions=int(np.nansum(rows[:, col["collisions"]])),
        collision_episodes=int(np.sum(rows[:, col["collisions"]] > 0)),
        arrivals=int(np.nansum(rows[:, col["arrivals"]])),
        success=int(np.nansum(rows[:, col["success"]])),
        episodes=int(rows.shape[0]),
        failed_episodes=int(np.sum(np.isnan(rows[:, col["complexity"]]))),
        samples={metric: tuple(finite_or_none(v) for v in rows[:, col[metric]].tolist())
                 for metric in METRICS})


def lower_bound(values: np.ndarray) -> LowerBound:
    """The record of one ``n``'s Lower Bounds ``values`` ``(S,)`` (NaN where not computed)."""
    samples = tuple(finite_or_none(v) for v in values.tolist())
    if not np.isfinite(values).any():
        return LowerBound(mean=None, minimum=None, maximum=None, samples=samples)
    return LowerBound(mean=finite_or_none(np.nanmean(values)),
                      minimum=finite_or_none(np.nanmin(values)),
                      maximum=finite_or_none(np.nanmax(values)), samples=samples)


def paired_tests(data: Mapping[str, Mapping[int, np.ndarray]], labels: Sequence[str],
                 sizes: Sequence[int]) -> tuple[PairedTest, ...]:
    """The first label against every other, per thesis metric and ``n`` (Table 5.1).

    ``data[label][n]`` is ``(S, len(FIELDS))``, rows paired by scenario index. Ordered by metric,
    then ``n`` (as in ``sizes``), then the other planner (as in ``labels``).
    """
    reference = labels[0]
    tests = []
    for metric in METRICS:
        for n in sizes:
            for other in labels[1:]:
                t, p, _ = paired_ttest(data[reference][n][:, COLUMN[metric]],
                                       data[other][n][:, COLUMN[metric]])
                tests.append(PairedTest(metric=metric, n=n, reference=reference, other=other,
                                        t=finite_or_none(t), p=finite_or_none(p)))
    return tuple(tests)
