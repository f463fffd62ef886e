"""Statistics of the section 5.3.1 study, over the scenes every planner completed.

Inputs are the per-episode numbers the workers send back: for every planner label and number
of agents ``n``, an array ``(S, len(FIELDS))`` (``S`` scenarios, columns :data:`~.protocol.FIELDS`,
NaN where an episode failed), and for every ``n`` the Lower Bounds ``(S,)``.

An episode *completed* when all ``n`` agents arrived before the time limit. A braid cut at
the time limit is not a braid of the scenario (a deadlocked antipodal run can score below the
Lower Bound), so means, standard deviations and every paired test use the *common*
population: per ``n``, the scenes where every planner of the study completed
(:func:`common_scenes`). Completion and collision rates are over all scenes.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from studies.social_momentum.protocol import EXTRA_METRICS, FIELDS, METRICS, TESTED_METRICS
from studies.social_momentum.records import (CellResults, CountedSummary, LowerBound,
                                             PairedTest)

__all__ = ["finite_or_none", "summarise", "paired_ttest", "paired_test", "completed",
           "common_scenes", "cell_results", "lower_bound", "paired_tests"]

#: Column of each field in the workers' arrays.
COLUMN = {f: k for k, f in enumerate(FIELDS)}


def finite_or_none(value: float) -> float | None:
    """``float(value)``, or ``None`` where it is NaN or infinite (JSON has neither)."""
    value = float(value)
    return value if math.isfinite(value) else None


def summarise(values: np.ndarray) -> CountedSummary:
    """Mean, sample sd (``ddof = 1``) and count of the finite entries of ``values`` ``(S,)``."""
    finite = values[np.isfinite(values)]
    mean = float(finite.mean()) if finite.size else math.nan
    sd = float(finite.std(ddof=1)) if finite.size > 1 else math.nan
    return CountedSummary(mean=finite_or_none(mean), sd=finite_or_none(sd),
                          episodes=int(finite.size))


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


def paired_test(metric: str, n: int, reference: str, other: str, a: np.ndarray,
                b: np.ndarray) -> PairedTest:
    """Every paired statistic of ``a`` against ``b`` ``(S,)`` over the pairs where both are
    finite: Student's t and p, Wilcoxon's signed-rank p, Cohen's ``d_z`` and the scene count."""
    from scipy import stats

    keep = np.isfinite(a) & np.isfinite(b)
    t, p, _ = paired_ttest(a, b)
    diff = a[keep] - b[keep]
    wilcoxon_p = effect = math.nan
    if diff.size >= 2:
        if np.all(diff == 0):
            wilcoxon_p, effect = 1.0, 0.0
        else:
            with np.errstate(invalid="ignore", divide="ignore"):
                wilcoxon_p = float(stats.wilcoxon(diff, zero_method="wilcox").pvalue)
            sd = float(diff.std(ddof=1))
            effect = float(diff.mean() / sd) if sd > 0 else math.nan
    return PairedTest(metric=metric, n=n, reference=reference, other=other,
                      t=finite_or_none(t), p=finite_or_none(p),
                      wilcoxon_p=finite_or_none(wilcoxon_p), effect_size=finite_or_none(effect),
                      scenes=int(keep.sum()))


def completed(rows: np.ndarray, n: int) -> np.ndarray:
    """``(S,)`` bool: the episodes of ``rows`` ``(S, len(FIELDS))`` in which all ``n`` arrived."""
    return rows[:, COLUMN["arrivals"]] == n


def common_scenes(data: Mapping[str, Mapping[int, np.ndarray]], n: int) -> np.ndarray:
    """``(S,)`` bool: the scenes with ``n`` agents that every planner of ``data`` completed."""
    masks = [completed(per_size[n], n) for per_size in data.values()]
    return np.logical_and.reduce(masks)


def cell_results(rows: np.ndarray, n: int, common: np.ndarray) -> CellResults:
    """The record of one planner at ``n`` agents from its episodes ``rows`` ``(S, len(FIELDS))``;
    ``common`` ``(S,)`` marks the scenes every planner completed."""
    col = COLUMN
    done = completed(rows, n)
    measures = METRICS + EXTRA_METRICS

    def masked(metric: str) -> np.ndarray:
        return np.where(common, rows[:, col[metric]], np.nan)

    return CellResults(
        summaries={metric: summarise(masked(metric)) for metric in measures},
        summaries_all={metric: summarise(rows[:, col[metric]]) for metric in METRICS},
        completed=int(done.sum()),
        collisions=int(np.nansum(rows[:, col["collisions"]])),
        collision_episodes=int(np.sum(rows[:, col["collisions"]] > 0)),
        arrivals=int(np.nansum(rows[:, col["arrivals"]])),
        success=int(np.nansum(rows[:, col["success"]])),
        episodes=int(rows.shape[0]),
        failed_episodes=int(np.sum(np.isnan(rows[:, col["complexity"]]))),
        samples={metric: tuple(finite_or_none(v) for v in rows[:, col[metric]].tolist())
                 for metric in TESTED_METRICS},
        completed_mask=tuple(bool(v) for v in done.tolist()))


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
    """Every pair of planners ``(A, B)``, ``A`` before ``B`` in ``labels``, per ``n`` and tested
    measure, over the common scenes (:func:`common_scenes`).

    ``data[label][n]`` is ``(S, len(FIELDS))``, rows paired by scenario index. Ordered by pair,
    then ``n`` (as in ``sizes``), then measure (:data:`~.protocol.TESTED_METRICS`).
    """
    tests = []
    for i, reference in enumerate(labels):
        for other in labels[i + 1:]:
            for n in sizes:
                common = common_scenes(data, n)
                for metric in TESTED_METRICS:
                    a = np.where(common, data[reference][n][:, COLUMN[metric]], np.nan)
                    b = np.where(common, data[other][n][:, COLUMN[metric]], np.nan)
                    tests.append(paired_test(metric, n, reference, other, a, b))
    return tuple(tests)
