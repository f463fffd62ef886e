"""Paired tests and summaries shared by the SCN studies (scipy's ``ttest_rel``)."""

from __future__ import annotations

import math
import warnings

import numpy as np

from studies.scn.records import PairedTest, RoundTest, Spread

__all__ = ["independent_p", "paired_test", "round_tests", "spread"]


def _f(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def paired_test(a: np.ndarray, b: np.ndarray) -> PairedTest:
    """Paired Student's t-test of ``a`` against ``b`` ``(N,)`` (pairs with a NaN are dropped)."""
    from scipy import stats

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    t = p = None
    if a.size >= 2 and np.ptp(a - b) > 0:
        with warnings.catch_warnings():  # near-identical samples: scipy warns, p is still right
            warnings.simplefilter("ignore", RuntimeWarning)
            res = stats.ttest_rel(a, b)
        t, p = _f(res.statistic), _f(res.pvalue)
    return PairedTest(mean_a=_f(a.mean()) if a.size else None,
                      mean_b=_f(b.mean()) if b.size else None, t=t, p=p, pairs=int(a.size))


def independent_p(a: np.ndarray, b: np.ndarray) -> float | None:
    """p of Student's two-sample t-test (equal variances, ``scipy.stats.ttest_ind``) of the
    finite values of ``a`` against those of ``b``; ``None`` if undefined. The thesis writes
    "Student's t-test" for Fig. 4.5 without saying paired; our default is paired."""
    from scipy import stats

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return None
    return _f(stats.ttest_ind(a, b).pvalue)


def round_tests(a: np.ndarray, b: np.ndarray, first_round: int = 0) -> tuple[RoundTest, ...]:
    """One paired test per column of ``a``, ``b`` ``(N, R)``; column ``j`` is round ``first_round + j``."""
    out = []
    for j in range(a.shape[1]):
        t = paired_test(a[:, j], b[:, j])
        out.append(RoundTest(mean_a=t.mean_a, mean_b=t.mean_b, t=t.t, p=t.p, pairs=t.pairs,
                             round=first_round + j))
    return tuple(out)


def spread(values: np.ndarray) -> Spread:
    """Mean and 25th/75th percentiles of the finite ``values``."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return Spread(None, None, None, 0)
    return Spread(_f(v.mean()), _f(np.percentile(v, 25)), _f(np.percentile(v, 75)), int(v.size))
