"""The Figure 5.8 analysis of the legibility study (thesis section 5.3.2), pure functions.

Input: response rows (dicts; from the database export, the bot client or a CSV), each with

    participant_id, stimulus_id, complexity, duration_s, passing_time_s, correct (bool),
    response_s

(other keys are ignored; rows missing one of these or with non-finite numbers are skipped and
counted). Output (:func:`analyse`): a JSON-ready dict (NaN -> None)::

    status            "ok" | "insufficient_data"
    messages          list of human-readable notes (why a part could not be computed)
    n_rows, n_rows_skipped, n_participants, n_stimuli
    stimuli           per stimulus: stimulus_id, complexity, duration_s, passing_time_s,
                      n_responses, n_correct, error_rate, median_correct_time_s,
                      median_correct_time_norm (= median correct response_s / duration_s),
                      passing_time_norm (= passing_time_s / duration_s)
    correct_time_fit  (a) RLM (IRLS, Huber's T) of median_correct_time_norm ~ complexity
    passing_time_fit  (b) the same model for passing_time_norm ~ complexity, plus ``ols``:
                      the OLS slope, intercept, slope_se, t, p (Student's t) and df
    error_rate        (c) error_rate vs complexity: pearson_r, pearson_r2, pearson_p,
                      spearman_rho, spearman_p, n
    mixed_model       (d) MixedLM of trial-level normalised correct response time ~ complexity,
                      random intercept per participant: slope, slope_se, z, p, n_groups, n_obs,
                      converged, group_variance, status ("ok" | "not_converged" |
                      "insufficient_data" | "failed"), message, and pooled_ols_cluster (OLS
                      with participant-clustered SEs: slope, slope_se, z, p) for comparison
    reference         the thesis' values (:data:`THESIS_REFERENCE`)

A fit is ``{status, message, method, n, slope, intercept, slope_se, intercept_se, t, p, p_t,
df, scale, band, test_status}``. ``test_status`` is ``"exact_fit"`` when every point lies on the
line (residuals zero to rounding): the slope and band stand, but ``t`` and the p-values are None
and ``message`` says "exact fit: no test" (:data:`EXACT_FIT_MESSAGE`). ``t = slope / slope_se``; ``p`` is the two-sided normal p-value that
statsmodels reports for RLM (this is what reproduces the thesis' ``t = 1.93, p = 0.0538``);
``p_t`` uses Student's t with ``n - 2`` degrees of freedom. ``band`` is the 95% band of the
fitted mean over a grid of complexities: ``fit +- q * se(x)`` with
``se(x)^2 = [1, x] Cov [1, x]^T`` from the estimated parameter covariance and ``q`` the
Student-t quantile with ``n - 2`` dof (``band.quantile``).

Both the passing-time trend (b) and the correct-time trend (a) use RLM: the thesis says it fit
"a linear model" for (b), and its reported ``p = 0.0538`` for ``t = 1.93`` matches the normal
reference distribution of statsmodels' RLM, not an OLS t-test (which would give 0.076).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from planners.jsonsafe import finite_or_none, json_ready

__all__ = ["THESIS_REFERENCE", "REQUIRED_KEYS", "per_stimulus", "robust_fit", "error_rate_correlation",
           "mixed_model", "analyse", "plot_fig_5_8"]

#: Keys every response row must have.
REQUIRED_KEYS = ("participant_id", "stimulus_id", "complexity", "duration_s", "passing_time_s",
                 "correct", "response_s")

#: The thesis' reported values (section 5.3.2), for comparison.
THESIS_REFERENCE: dict[str, Any] = {
    "n_stimuli": 15,
    "n_participants": "more than 180",
    "n_responses": 2704,
    "complexity_range": [1.585, 4.25],
    "duration_range_s": [6.3, 15.7],
    "correct_time_fit": {"method": "linear model by IRLS", "slope": 0.0236, "t": 5.60,
                         "p": "< 0.001"},
    "passing_time_fit": {"method": "linear model", "slope": 0.0833, "t": 1.93, "p": 0.0538},
    "error_rate": {"pearson_r2": 0.1017, "p": 0.7185},
    "notes": [
        "p = 0.0538 for t = 1.93 is the two-sided normal p-value (Student's t with 13 dof "
        "gives 0.076), as statsmodels reports for RLM.",
        "For 15 stimuli, p = 0.7185 corresponds to a Pearson r of 0.1017 (r^2 = 0.1017 would "
        "give p = 0.247): the thesis' 'r^2 = 0.1017' is most likely r.",
    ],
}

#: Points of the band grid.
BAND_POINTS = 50


def _finite(value: Any) -> float | None:
    """A row's number as a float, or ``None`` when it is missing, not a number or not finite."""
    try:
        return finite_or_none(value)
    except (TypeError, ValueError):
        return None


def _as_bool(value: Any) -> bool | None:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0"):
        return value.strip().lower() in ("true", "1")
    return None


def _clean(rows: Iterable[Mapping[str, Any]]) -> tuple[list[dict[str, Any]], int]:
    out, skipped = [], 0
    for row in rows:
        try:
            values = {k: row[k] for k in REQUIRED_KEYS}
        except (KeyError, TypeError):
            skipped += 1
            continue
        nums = {k: _finite(values[k]) for k in ("complexity", "duration_s", "passing_time_s",
                                                "response_s")}
        correct = _as_bool(values["correct"])
        if any(v is None for v in nums.values()) or correct is None or nums["duration_s"] <= 0:
            skipped += 1
            continue
        out.append({"participant_id": str(values["participant_id"]),
                    "stimulus_id": str(values["stimulus_id"]), "correct": correct, **nums})
    return out, skipped


def per_stimulus(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per-stimulus summaries (sorted by complexity, then id); see the module docstring."""
    clean, _ = _clean(rows)
    return _per_stimulus(clean)


def _per_stimulus(clean: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for row in clean:
        groups.setdefault(row["stimulus_id"], []).append(row)
    out = []
    for sid, items in groups.items():
        first = items[0]
        duration = first["duration_s"]
        correct_times = [r["response_s"] for r in items if r["correct"]]
        median = float(np.median(correct_times)) if correct_times else math.nan
        n_correct = len(correct_times)
        out.append({
            "stimulus_id": sid, "complexity": first["complexity"], "duration_s": duration,
            "passing_time_s": first["passing_time_s"], "n_responses": len(items),
            "n_correct": n_correct, "error_rate": 1.0 - n_correct / len(items),
            "median_correct_time_s": median, "median_correct_time_norm": median / duration,
            "passing_time_norm": first["passing_time_s"] / duration,
        })
    out.sort(key=lambda s: (s["complexity"], s["stimulus_id"]))
    return out


def _status(status: str, message: str, **extra: Any) -> dict[str, Any]:
    return {"status": status, "message": message, **extra}


#: Why an exact fit has no t or p, in words (the plot, the dashboard and the notes say it).
EXACT_FIT_MESSAGE = ("exact fit: no test (every point lies on the fitted line, so the slope has no "
                     "standard error and t and p are undefined)")


def _is_exact_fit(y: np.ndarray, fitted: np.ndarray) -> bool:
    """Whether the residuals vanish to rounding: the same verdict whatever the BLAS or statsmodels
    release (one gives a standard error of exactly 0, another 1e-17 and a t of 1e15)."""
    scale = max(1.0, float(np.max(np.abs(y))))
    return bool(np.max(np.abs(y - fitted)) <= 1e-12 * scale)


def robust_fit(x: Sequence[float], y: Sequence[float], *, method: str = "rlm",
               grid: Sequence[float] | None = None, level: float = 0.95) -> dict[str, Any]:
    """Linear fit ``y = intercept + slope * x`` with a confidence band of the mean.

    Args:
        x, y: paired values (non-finite pairs dropped).
        method: ``"rlm"`` (statsmodels RLM, IRLS with Huber's T) or ``"ols"``.
        grid: x values of the band (default 50 points over the range of x).
        level: band coverage.

    Returns:
        See the module docstring; ``status`` is ``"insufficient_data"`` with fewer than 3
        points or fewer than 2 distinct x, ``"failed"`` if the fit raises.
    """
    import statsmodels.api as sm
    from scipy import stats

    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    keep = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[keep], ya[keep]
    label = "RLM (IRLS, Huber's T)" if method == "rlm" else "OLS"
    n = int(xa.size)
    if n < 3 or np.unique(xa).size < 2:
        return _status("insufficient_data",
                       f"need >= 3 points with >= 2 distinct complexities, got {n}", method=label,
                       n=n)
    X = sm.add_constant(xa, has_constant="add")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "rlm":
                res = sm.RLM(ya, X, M=sm.robust.norms.HuberT()).fit()
            elif method == "ols":
                res = sm.OLS(ya, X).fit()
            else:
                raise ValueError(f"unknown method {method!r} (rlm or ols)")
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError) as error:
        return _status("failed", f"{label} fit failed: {error}", method=label, n=n)
    params = np.asarray(res.params, dtype=float)
    cov = np.asarray(res.cov_params(), dtype=float)
    bse = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    df = n - 2
    exact = _is_exact_fit(ya, X @ params)
    t = float(params[1] / bse[1]) if bse[1] > 0 and not exact else math.nan
    p_normal = float(2.0 * stats.norm.sf(abs(t))) if math.isfinite(t) else math.nan
    p_t = float(2.0 * stats.t.sf(abs(t), df)) if df > 0 and math.isfinite(t) else math.nan
    p = p_normal if method == "rlm" else p_t
    gx = np.linspace(xa.min(), xa.max(), BAND_POINTS) if grid is None else np.asarray(grid, float)
    G = np.column_stack([np.ones_like(gx), gx])
    fit = G @ params
    se = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", G, cov, G), 0.0, None))
    q = float(stats.t.ppf(0.5 + level / 2.0, df)) if df > 0 else math.nan
    return {
        "status": "ok", "message": EXACT_FIT_MESSAGE if exact else "", "method": label, "n": n,
        "test_status": "exact_fit" if exact else "ok",
        "slope": float(params[1]), "intercept": float(params[0]),
        "slope_se": float(bse[1]), "intercept_se": float(bse[0]), "t": float(t), "p": p,
        "p_normal": p_normal, "p_t": p_t, "df": df, "scale": float(getattr(res, "scale", math.nan)),
        "band": {"level": level, "quantile": q, "x": gx.tolist(), "fit": fit.tolist(),
                 "lower": (fit - q * se).tolist(), "upper": (fit + q * se).tolist()},
    }


def error_rate_correlation(complexity: Sequence[float], error_rate: Sequence[float]) -> dict[str, Any]:
    """Pearson ``r, r^2, p`` and Spearman ``rho, p`` of per-stimulus error rate vs complexity."""
    from scipy import stats

    x = np.asarray(complexity, dtype=float)
    y = np.asarray(error_rate, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    n = int(x.size)
    if n < 3:
        return _status("insufficient_data", f"need >= 3 stimuli, got {n}", n=n)
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return _status("insufficient_data",
                       "complexity or error rate is constant: the correlation is undefined", n=n)
    r, p = stats.pearsonr(x, y)
    rho, sp = stats.spearmanr(x, y)
    return {"status": "ok", "message": "", "n": n, "pearson_r": float(r),
            "pearson_r2": float(r) ** 2, "pearson_p": float(p), "spearman_rho": float(rho),
            "spearman_p": float(sp)}


def mixed_model(rows: Iterable[Mapping[str, Any]], *, min_groups: int = 3) -> dict[str, Any]:
    """Trial-level MixedLM: ``response_s / duration_s ~ complexity`` over correct answers,
    random intercept per participant (REML). Never raises for bad data: returns a status."""
    clean, _ = _clean(rows)
    return _mixed_model(clean, min_groups=min_groups)


def _mixed_model(clean: Sequence[Mapping[str, Any]], *, min_groups: int = 3) -> dict[str, Any]:
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import ConvergenceWarning

    data = [r for r in clean if r["correct"]]
    y = np.array([r["response_s"] / r["duration_s"] for r in data], dtype=float)
    x = np.array([r["complexity"] for r in data], dtype=float)
    groups = np.array([r["participant_id"] for r in data])
    n_groups = int(np.unique(groups).size) if groups.size else 0
    base = {"method": "MixedLM (REML), random intercept per participant", "n_obs": int(y.size),
            "n_groups": n_groups}
    if n_groups < min_groups:
        return _status("insufficient_data",
                       f"need correct answers from >= {min_groups} participants, got {n_groups}",
                       **base)
    if y.size < n_groups + 3 or np.unique(x).size < 2:
        return _status("insufficient_data",
                       f"need more correct answers ({y.size}) than participants + 2 and >= 2 "
                       "distinct complexities", **base)
    X = sm.add_constant(x, has_constant="add")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = sm.MixedLM(y, X, groups=groups).fit(reml=True)
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError, IndexError) as error:
        return _status("failed", f"MixedLM failed: {error}", **base)
    # statsmodels warns "MLE may be on the boundary" (a random-effect variance near zero) even
    # for converged fits: that is reported as a message, not as non-convergence.
    converged = bool(getattr(res, "converged", True)) and not any(
        issubclass(w.category, ConvergenceWarning) and "converge" in str(w.message).lower()
        for w in caught)
    notes = sorted({str(w.message).splitlines()[0] for w in caught
                    if issubclass(w.category, (ConvergenceWarning, RuntimeWarning, UserWarning))})
    params = np.asarray(res.fe_params, dtype=float)
    bse = np.asarray(res.bse_fe, dtype=float)
    slope_se = float(bse[1]) if bse.size > 1 else math.nan
    z = float(params[1] / slope_se) if slope_se and math.isfinite(slope_se) else math.nan
    from scipy import stats

    p = float(2.0 * stats.norm.sf(abs(z))) if math.isfinite(z) else math.nan
    cov_re = np.asarray(res.cov_re, dtype=float)
    status = "ok" if converged and math.isfinite(z) else "not_converged"
    return {"status": status, "message": "; ".join(notes), **base, "converged": converged,
            "slope": float(params[1]), "intercept": float(params[0]), "slope_se": slope_se,
            "z": z, "p": p, "group_variance": float(cov_re.ravel()[0]) if cov_re.size else math.nan,
            "residual_variance": float(res.scale),
            "pooled_ols_cluster": _cluster_ols(y, X, groups)}


def _cluster_ols(y: np.ndarray, X: np.ndarray, groups: np.ndarray) -> dict[str, Any]:
    """Pooled OLS with participant-clustered standard errors: the fallback inference when the
    random-intercept variance sits at zero and MixedLM does not converge."""
    import statsmodels.api as sm
    from scipy import stats

    try:
        _, codes = np.unique(groups, return_inverse=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sm.OLS(y, X).fit(cov_type="cluster", cov_kwds={"groups": codes})
        slope, se = float(res.params[1]), float(res.bse[1])
        z = slope / se if se > 0 else math.nan
        return {"status": "ok", "slope": slope, "slope_se": se, "z": z,
                "p": float(2.0 * stats.norm.sf(abs(z))) if math.isfinite(z) else math.nan}
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError, IndexError) as error:
        return {"status": "failed", "message": str(error)}


def analyse(rows: Iterable[Mapping[str, Any]], *, min_stimuli: int = 3,
            min_groups: int = 3) -> dict[str, Any]:
    """The Figure 5.8 analysis of response rows (see the module docstring for the output).

    Never raises on degenerate data: too few stimuli, responses or participants give
    ``status`` values and ``messages``.
    """
    clean, skipped = _clean(rows)
    stimuli = _per_stimulus(clean)
    messages: list[str] = []
    if skipped:
        messages.append(f"{skipped} rows skipped (missing keys or non-finite values)")
    x = [s["complexity"] for s in stimuli]
    a = robust_fit(x, [s["median_correct_time_norm"] for s in stimuli], method="rlm")
    b = robust_fit(x, [s["passing_time_norm"] for s in stimuli], method="rlm")
    if b["status"] == "ok":
        ols = robust_fit(x, [s["passing_time_norm"] for s in stimuli], method="ols")
        b["ols"] = {k: ols.get(k) for k in ("slope", "intercept", "slope_se", "t", "p", "df")}
    c = error_rate_correlation(x, [s["error_rate"] for s in stimuli])
    d = _mixed_model(clean, min_groups=min_groups)
    for name, part in (("correct_time_fit", a), ("passing_time_fit", b), ("error_rate", c),
                       ("mixed_model", d)):
        if part["status"] != "ok":
            messages.append(f"{name}: {part['status']}: {part['message']}")
        elif part.get("test_status") == "exact_fit":
            messages.append(f"{name}: exact_fit: {part['message']}")
    status = "ok" if len(stimuli) >= min_stimuli and a["status"] == "ok" else "insufficient_data"
    if len(stimuli) < min_stimuli:
        messages.insert(0, f"{len(stimuli)} stimuli with responses (need >= {min_stimuli})")
    return json_ready({
        "status": status, "messages": messages, "n_rows": len(clean), "n_rows_skipped": skipped,
        "n_participants": len({r["participant_id"] for r in clean}), "n_stimuli": len(stimuli),
        "stimuli": stimuli, "correct_time_fit": a, "passing_time_fit": b, "error_rate": c,
        "mixed_model": d, "reference": THESIS_REFERENCE,
    })


def _test_words(fit: Mapping[str, Any]) -> str:
    """The fit's test for a legend: ``t=.., p=..``, or why there is none."""
    t, p = fit.get("t"), fit.get("p")
    if fit.get("test_status") == "exact_fit":
        return "exact fit: no test"
    if t is None or p is None:
        return "no test: t or p undefined"
    return f"t={t:.3g}, p={p:.3g}"


def plot_fig_5_8(result: Mapping[str, Any], path: str | Path) -> Path:
    """Draw Figure 5.8 from an :func:`analyse` result to ``path`` (``.png`` or ``.svg``).

    Green points/line: normalised passing time; blue crosses/line: normalised median time of a
    correct answer; shaded: the 95% bands. Works (with a note) when fits are missing.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stimuli = result.get("stimuli") or []
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    try:
        series = (("passing_time_norm", "passing_time_fit", "tab:green", "o", "passing time"),
                  ("median_correct_time_norm", "correct_time_fit", "tab:blue", "x",
                   "median correct prediction time"))
        for key, fit_key, colour, marker, label in series:
            pts = [(s["complexity"], s[key]) for s in stimuli
                   if s.get(key) is not None and s.get("complexity") is not None]
            if pts:
                px, py = zip(*pts)
                ax.scatter(px, py, c=colour, marker=marker, label=label, zorder=3)
            fit = result.get(fit_key) or {}
            band = fit.get("band") if fit.get("status") == "ok" else None
            if band:
                ax.plot(band["x"], band["fit"], color=colour,
                        label=f"{label}: slope {fit['slope']:.4f} ({_test_words(fit)})")
                ax.fill_between(band["x"], band["lower"], band["upper"], color=colour, alpha=0.2,
                                linewidth=0)
        if not stimuli:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
        ax.set_xlabel("Complexity Index")
        ax.set_ylabel("time / video length")
        ax.set_title("Figure 5.8: legibility vs topological complexity")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        fig.savefig(path, dpi=150)
    finally:
        plt.close(fig)
    return path
