"""The simulation study of thesis section 5.3.1: Social Momentum against Social Force and ORCA.

Protocol (section 5.3.1.1): for every number of agents ``n`` in ``agents`` and every scenario
index ``s < scenarios``, one antipodal-arcs scenario (5 m circle, 0.6 m agents, goals antipodal
on the circumference) is drawn from the seed :func:`scenario_seed` ``(seed, n, s)`` and run by
every planner: the *same* scenario for all planners (a paired design). Each planner runs with
its registry defaults, the same for every trial (the thesis: "similar tunings ... kept constant
across all trials"). Each episode gives its braid complexity index (projection on the global
``x``-``t`` plane) and its mean path irregularity (:mod:`planners.metrics`); each scenario
gives its Lower Bound (:func:`planners.topology.lower_bound_braid`). The reference planner
(the first of ``planners``, SM) is compared with every other by paired Student's t-tests
(``scipy.stats.ttest_rel``, ``N - 1`` degrees of freedom), as in Table 5.1.

Work runs in parallel over processes (one task is one ``n`` and a chunk of scenario indices,
for every planner); workers send back only numbers, never episodes.

    >>> results = run_study(quick=True, out=Path("var/study-quick"))  # doctest: +SKIP
    >>> print(format_report(results))  # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from planners.errors import SocnavError

__all__ = [
    "run_study",
    "format_report",
    "evaluate_claims",
    "scenario_seed",
    "StudyError",
    "PLANNERS",
    "THESIS_TABLE_5_1",
    "THESIS_LOWER_BOUND",
    "QUICK_SCENARIOS",
]

#: Study labels of the planners and their registry names.
PLANNERS: dict[str, str] = {"SM": "sm", "SF": "sf", "ORCA": "orca"}
#: Scenarios per size in quick mode.
QUICK_SCENARIOS = 10
#: Significance level of the figures' markers.
ALPHA = 0.05
#: The thesis' Lower Bound for every n (section 5.3.1.3): log2(3).
THESIS_LOWER_BOUND = 1.5850
#: Table 5.1 of the thesis: paired t-tests of SM against SF and ORCA, N = 200 scenarios.
#: ``p_below`` marks the entries printed as "< 0.001" (``p`` then holds 0.001).
THESIS_TABLE_5_1: list[dict[str, Any]] = [
    {"n": n, "pair": pair, "metric": metric, "t": t, "p": p, "p_below": below}
    for n, pair, ct, cp, cb, it, ip, ib in (
        (3, "SM-SF", -2.497, 0.013, False, -26.397, 0.001, True),
        (3, "SM-ORCA", -0.593, 0.553, False, 9.197, 0.001, True),
        (4, "SM-SF", -7.963, 0.001, True, -34.514, 0.001, True),
        (4, "SM-ORCA", -5.740, 0.001, True, 17.336, 0.001, True),
        (5, "SM-SF", -9.424, 0.001, True, -41.400, 0.001, True),
        (5, "SM-ORCA", -5.395, 0.001, True, 7.934, 0.001, True),
        (6, "SM-SF", -11.561, 0.001, True, -51.430, 0.001, True),
        (6, "SM-ORCA", -5.250, 0.001, True, 0.152, 0.879, False),
    )
    for metric, t, p, below in (("complexity", ct, cp, cb), ("path_irregularity", it, ip, ib))
]
#: Scenario generator settings (section 5.3.1.1), passed to ``planners.scenarios.antipodal``.
SCENARIO = {"generator": "antipodal", "diameter": 5.0, "agent_diameter": 0.6,
            "preferred_speed": 1.0, "dt": 0.1, "time_limit": 30.0}
METRICS = ("complexity", "path_irregularity")
#: Per-episode numbers sent back by the workers, in this order.
FIELDS = ("complexity", "path_irregularity", "turning_rate", "collisions", "arrivals", "success",
          "experiment_time", "path_efficiency", "average_acceleration", "energy",
          "minimum_clearance", "mean_time_to_goal")
#: Means reported under ``"metrics"`` (besides the two measures of the thesis).
EXTRA_METRICS = ("turning_rate", "path_efficiency", "average_acceleration", "energy", "minimum_clearance",
                 "mean_time_to_goal", "experiment_time")


class StudyError(SocnavError, ValueError):
    """A study that cannot run as asked (an unregistered planner, a bad size, ...)."""


def scenario_seed(seed: int, n: int, index: int) -> int:
    """The seed of scenario ``index`` with ``n`` agents in a study seeded ``seed``.

    Deterministic and collision-free in practice (``numpy.random.SeedSequence``); the same for
    every planner, so all planners meet the same scenario. Returns an int in ``[0, 2**32)``.
    """
    state = np.random.SeedSequence([int(seed), int(n), int(index)]).generate_state(1)
    return int(state[0])


# -- workers ------------------------------------------------------------------------------


#: Lower Bounds already computed in this process, by (n, relative permutation).
_LOWER_BOUNDS: dict[tuple[int, tuple[int, ...]], float] = {}


def _lower_bound(starts: np.ndarray, goals: np.ndarray) -> float:
    """Lower Bound complexity of a scenario (section 5.3.1.2), cached per process.

    It depends only on the permutation taking the agents' order along x at the start to their
    order at the goals (every antipodal scenario is a full reversal), so it is computed once per
    relative permutation: the exact search for n = 5 takes a fraction of a second.
    """
    from planners.topology import lower_bound_braid

    start_order = np.argsort(starts[:, 0], kind="stable")
    goal_rank = np.empty(len(goals), dtype=int)
    goal_rank[np.argsort(goals[:, 0], kind="stable")] = np.arange(len(goals))
    key = (len(starts), tuple(int(r) for r in goal_rank[start_order]))
    if key not in _LOWER_BOUNDS:
        _LOWER_BOUNDS[key] = float(lower_bound_braid(starts, goals, 0.0)[1])
    return _LOWER_BOUNDS[key]


def _run_chunk(task: tuple) -> tuple[int, list[int], list[float], dict[str, list[tuple]],
                                     list[str]]:
    """Worker: one ``n``, a chunk of scenario indices, every planner; numbers only.

    Returns ``(n, indices, lower_bounds, {label: [FIELDS tuple per index]}, errors)``.
    """
    from planners.metrics import episode_metrics
    from planners.scenarios import antipodal
    from planners.sim import simulate

    n, indices, seed, planners, episodes_dir = task
    lower: list[float] = []
    rows: dict[str, list[tuple]] = {label: [] for label, _, _ in planners}
    errors: list[str] = []
    options = {key: value for key, value in SCENARIO.items() if key != "generator"}
    for index in indices:
        s_seed = scenario_seed(seed, n, index)
        for k, (label, name, params) in enumerate(planners):
            try:
                scenario = antipodal(n, seed=s_seed, planner=name, params=params, **options)
            except SocnavError as error:
                errors.append(f"n={n} scenario={index} seed={s_seed} {label}: {error}")
                rows[label].append(tuple(math.nan for _ in FIELDS))
                continue
            if k == 0:
                try:
                    lower.append(_lower_bound(scenario.starts, scenario.goals))
                except SocnavError as error:
                    errors.append(f"n={n} scenario={index} seed={s_seed} Lower Bound: {error}")
                    lower.append(math.nan)
            try:
                episode = simulate(scenario)
                if episodes_dir is not None:
                    episode.save(Path(episodes_dir) / f"n{n}" / f"{label}_{index:04d}.npz")
                m = episode_metrics(episode)
                rows[label].append(tuple(math.nan if m[f] is None else float(m[f])
                                         for f in FIELDS))
            except SocnavError as error:  # recorded, never hidden: the episode counts as NaN
                errors.append(f"n={n} scenario={index} seed={s_seed} {label}: {error}")
                rows[label].append(tuple(math.nan for _ in FIELDS))
        if len(lower) < len(rows[planners[0][0]]):
            lower.append(math.nan)
    return n, list(indices), lower, rows, errors


# -- the study ----------------------------------------------------------------------------


def _resolve_planners(planners: Sequence[str],
                      planner_params: Mapping[str, Mapping[str, Any]] | None
                      ) -> list[tuple[str, str, dict[str, Any]]]:
    from planners.policies import available, get_planner

    if not planners:
        raise StudyError("no planners to compare")
    labels = [str(p) for p in planners]
    if len(set(labels)) != len(labels):
        raise StudyError(f"planners {labels} name a planner twice")
    registered = available()
    out = []
    for label in labels:
        name = PLANNERS.get(label, label.lower())
        if name not in registered:
            raise StudyError(
                f"planner {label!r} (registry name {name!r}) is not registered; available: "
                f"{', '.join(sorted(registered))}")
        params = dict((planner_params or {}).get(label, {}))
        get_planner(name).validate_params(params, field_prefix=f"planner_params.{label}")
        out.append((label, name, params))
    return out


def _check_agents(agents: Iterable[int]) -> list[int]:
    sizes = []
    for n in agents:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise StudyError(f"agents: every size must be an integer >= 2, got {n!r}")
        sizes.append(int(n))
    if not sizes:
        raise StudyError("agents: give at least one size")
    if len(set(sizes)) != len(sizes):
        raise StudyError(f"agents: sizes repeat in {sizes}")
    return sizes


def _chunks(sizes: list[int], scenarios: int, workers: int) -> list[tuple[int, list[int]]]:
    """Tasks ``(n, indices)``: about 8 per worker, at most 25 scenarios each, big n first."""
    per_task = max(1, min(25, math.ceil(scenarios * len(sizes) / (8 * workers))))
    tasks = []
    for n in sorted(sizes, reverse=True):
        for start in range(0, scenarios, per_task):
            tasks.append((n, list(range(start, min(scenarios, start + per_task)))))
    return tasks


def _summary(values: np.ndarray) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    mean = float(finite.mean()) if finite.size else math.nan
    sd = float(finite.std(ddof=1)) if finite.size > 1 else math.nan
    return {"mean": _num(mean), "sd": _num(sd)}


def _num(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _ttest(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    from scipy import stats

    keep = np.isfinite(a) & np.isfinite(b)
    if keep.sum() < 2:
        return math.nan, math.nan, int(max(keep.sum() - 1, 0))
    if np.all(a[keep] == b[keep]):  # identical samples: no difference at all (scipy: NaN)
        return 0.0, 1.0, int(keep.sum() - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        result = stats.ttest_rel(a[keep], b[keep])
    return float(result.statistic), float(result.pvalue), int(keep.sum() - 1)


def run_study(*, scenarios: int = 200, agents: Sequence[int] = (3, 4, 5, 6), seed: int = 0,
              out: Path | None = None, quick: bool = False, workers: int | None = None,
              progress: bool = True, planners: Sequence[str] = ("SM", "SF", "ORCA"),
              planner_params: Mapping[str, Mapping[str, Any]] | None = None,
              save_episodes: bool = False) -> dict[str, Any]:
    """Run the section 5.3.1 study and return its results (JSON-ready).

    Args:
        scenarios: antipodal scenarios per number of agents (thesis: 200).
        agents: the numbers of agents (thesis: 3, 4, 5, 6), integers >= 2.
        seed: the study seed; scenario ``s`` with ``n`` agents uses ``scenario_seed(seed, n, s)``.
        out: a folder for ``results.json`` and the figures (PNG + SVG); created. ``None``
            writes nothing.
        quick: at most :data:`QUICK_SCENARIOS` scenarios per size (a few seconds).
        workers: processes (default: the machine's CPU count; 1 runs in this process).
        progress: a tqdm progress bar on stderr.
        planners: study labels; ``SM``, ``SF``, ``ORCA`` map to the registry names ``sm``,
            ``sf``, ``orca``, any other label to its lower-case registry name. The first is the
            reference of the t-tests (pairs ``"SM-SF"``, ``"SM-ORCA"``).
        planner_params: parameters per label (default: each planner's registry defaults).
        save_episodes: also save every episode to ``out/episodes/n{N}/{LABEL}_{s}.npz``.

    Returns:
        ``{"complexity": {P: {N: {"mean", "sd"}}}, "path_irregularity": {...},
        "ttests": [{"metric", "n", "pair", "t", "p"}], "lower_bound": {N: mean},
        "collisions": {P: {N: count}}, "wall_seconds": s}`` with ``N`` as strings, plus
        ``arrivals``, ``success`` and ``errors`` (counts per planner and N), ``metrics`` (means
        of further measures), ``samples`` (every scenario's values), ``claims``, ``config``,
        ``thesis`` and ``files``. Missing values are ``None``.

    Raises:
        StudyError: an unregistered planner (named), bad sizes or counts.
    """
    started = time.perf_counter()
    if isinstance(scenarios, bool) or not isinstance(scenarios, (int, np.integer)) \
            or scenarios < 2:
        raise StudyError(f"scenarios must be an integer >= 2 (a t-test needs two), "
                         f"got {scenarios!r}")
    scenarios = min(int(scenarios), QUICK_SCENARIOS) if quick else int(scenarios)
    sizes = _check_agents(agents)
    resolved = _resolve_planners(planners, planner_params)
    labels = [label for label, _, _ in resolved]
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise StudyError(f"workers must be an integer >= 1, got {workers!r}")
    out_dir = Path(out) if out is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    episodes_dir = str(out_dir / "episodes") if (save_episodes and out_dir is not None) else None
    if save_episodes and out_dir is None:
        raise StudyError("save_episodes needs an output folder (out)")

    tasks = _chunks(sizes, scenarios, int(workers))
    payload = [(n, idx, int(seed), resolved, episodes_dir) for n, idx in tasks]
    data = {label: {n: np.full((scenarios, len(FIELDS)), np.nan) for n in sizes}
            for label in labels}
    lower = {n: np.full(scenarios, np.nan) for n in sizes}
    errors: list[str] = []

    from tqdm import tqdm

    bar = tqdm(total=scenarios * len(sizes) * len(labels), unit="episode", file=sys.stderr,
               disable=not progress, desc="social-momentum", dynamic_ncols=True)
    workers = min(int(workers), len(payload))

    def collect(result: tuple) -> None:
        n, indices, lbs, rows, errs = result
        lower[n][indices] = lbs
        for label in labels:
            data[label][n][indices] = np.asarray(rows[label], dtype=float)
        errors.extend(errs)
        bar.update(len(indices) * len(labels))

    try:
        if workers == 1:
            for task in payload:
                collect(_run_chunk(task))
        else:
            context = multiprocessing.get_context()
            with context.Pool(workers) as pool:
                for result in pool.imap_unordered(_run_chunk, payload):
                    collect(result)
    finally:
        bar.close()

    results = _assemble(data, lower, labels, sizes, scenarios, errors)
    results["config"] = {
        "scenarios": scenarios, "agents": sizes, "seed": int(seed), "quick": bool(quick),
        "workers": workers, "planners": {label: {"planner": name, "params": _params(name, p)}
                                         for label, name, p in resolved},
        "reference": labels[0], "scenario": dict(SCENARIO),
        "scenario_seed": "numpy.random.SeedSequence([seed, n, s]).generate_state(1)[0]",
        "scenario_seeds": {str(n): [scenario_seed(seed, n, s) for s in range(scenarios)]
                           for n in sizes},
        "braid_projection": "global x-t plane (angle 0)",
        "ttest": "scipy.stats.ttest_rel, paired over scenarios, dof = N - 1 (t = 0, p = 1 "
                 "when every paired difference is exactly 0, where scipy gives NaN)",
        "figure_error_bars": "95% confidence interval of the mean (t distribution)",
        "alpha": ALPHA,
    }
    results["thesis"] = {"table_5_1": THESIS_TABLE_5_1, "lower_bound": THESIS_LOWER_BOUND,
                         "scenarios": 200, "agents": [3, 4, 5, 6]}
    results["claims"] = evaluate_claims(results)
    results["wall_seconds"] = time.perf_counter() - started
    if out_dir is not None:
        from studies.plots import plot_study

        files = plot_study(results, out_dir)
        results["files"] = [str(out_dir / "results.json")] + [str(f) for f in files]
        if episodes_dir is not None:
            results["files"].append(episodes_dir)
        results["wall_seconds"] = time.perf_counter() - started
        with (out_dir / "results.json").open("w") as handle:
            json.dump(results, handle, indent=1)
    else:
        results["files"] = []
    return results


def _params(name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter value the planner ran with (its defaults, overridden by ``params``)."""
    import dataclasses

    from planners.policies import get_planner

    cls = get_planner(name)
    return dataclasses.asdict(cls.validate_params(params)) if dataclasses.is_dataclass(
        cls.Params) else dict(params)


def _assemble(data: dict[str, dict[int, np.ndarray]], lower: dict[int, np.ndarray],
              labels: list[str], sizes: list[int], scenarios: int,
              errors: list[str]) -> dict[str, Any]:
    col = {f: k for k, f in enumerate(FIELDS)}
    results: dict[str, Any] = {metric: {label: {str(n): _summary(data[label][n][:, col[metric]])
                                                for n in sizes} for label in labels}
                               for metric in METRICS}
    ttests = []
    reference = labels[0]
    for metric in METRICS:
        for n in sizes:
            for other in labels[1:]:
                t, p, _ = _ttest(data[reference][n][:, col[metric]],
                                 data[other][n][:, col[metric]])
                ttests.append({"metric": metric, "n": n, "pair": f"{reference}-{other}",
                               "t": _num(t), "p": _num(p)})
    results["ttests"] = ttests
    results["lower_bound"] = {str(n): _num(np.nanmean(lower[n])) if np.isfinite(lower[n]).any()
                              else None for n in sizes}
    results["lower_bound_range"] = {
        str(n): [_num(np.nanmin(lower[n])), _num(np.nanmax(lower[n]))]
        if np.isfinite(lower[n]).any() else [None, None] for n in sizes}

    def count(field: str) -> dict[str, dict[str, int]]:
        return {label: {str(n): int(np.nansum(data[label][n][:, col[field]])) for n in sizes}
                for label in labels}

    results["collisions"] = count("collisions")
    results["collision_episodes"] = {
        label: {str(n): int(np.sum(data[label][n][:, col["collisions"]] > 0)) for n in sizes}
        for label in labels}
    results["arrivals"] = count("arrivals")
    results["success"] = count("success")
    results["episodes"] = {label: {str(n): scenarios for n in sizes} for label in labels}
    results["failed_episodes"] = {
        label: {str(n): int(np.sum(np.isnan(data[label][n][:, col["complexity"]])))
                for n in sizes} for label in labels}
    results["complexity_all_arrived"] = {}
    for label in labels:
        results["complexity_all_arrived"][label] = {}
        for n in sizes:
            rows = data[label][n]
            complete = rows[:, col["arrivals"]] == n
            cell = _summary(rows[complete, col["complexity"]])
            cell["episodes"] = int(complete.sum())
            results["complexity_all_arrived"][label][str(n)] = cell
    results["errors"] = errors[:50]
    results["metrics"] = {metric: {label: {str(n): _summary(data[label][n][:, col[metric]])
                                           for n in sizes} for label in labels}
                          for metric in EXTRA_METRICS}
    results["samples"] = {
        metric: {label: {str(n): [_num(v) for v in data[label][n][:, col[metric]].tolist()]
                         for n in sizes} for label in labels} for metric in METRICS}
    results["samples"]["lower_bound"] = {str(n): [_num(v) for v in lower[n].tolist()]
                                         for n in sizes}
    return results


# -- claims and report ----------------------------------------------------------------------


def _find_test(results: Mapping[str, Any], metric: str, n: int, pair: str) -> dict | None:
    for row in results["ttests"]:
        if row["metric"] == metric and row["n"] == n and row["pair"] == pair:
            return row
    return None


def _mean(results: Mapping[str, Any], metric: str, label: str, n: int) -> float:
    value = results[metric].get(label, {}).get(str(n), {}).get("mean")
    return math.nan if value is None else float(value)


def evaluate_claims(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Which claims of section 5.3.1.3 the measured results reproduce.

    Returns:
        One dict per claim: ``claim`` (text), ``reproduced`` (``True``/``False``, or ``None``
        when the run lacks the planners or sizes to test it) and ``detail`` (the numbers).
    """
    labels = list(results["complexity"])
    sizes = sorted(int(n) for n in next(iter(results["complexity"].values())))
    claims: list[dict[str, Any]] = []

    def add(claim: str, verdicts: list[tuple[bool, str]]) -> None:
        if not verdicts:
            claims.append({"claim": claim, "reproduced": None,
                           "detail": "not tested: planners or sizes missing from this run"})
            return
        claims.append({"claim": claim, "reproduced": all(ok for ok, _ in verdicts),
                       "detail": "; ".join(text for _, text in verdicts)})

    def tested(metric: str, n: int, pair: str, want_sign: int | None,
               significant: bool, level: float) -> tuple[bool, str] | None:
        row = _find_test(results, metric, n, pair)
        if row is None or row["t"] is None or row["p"] is None:
            return None if row is None else (False, f"n={n}: t, p undefined")
        t, p = row["t"], row["p"]
        sign_ok = want_sign is None or (t * want_sign > 0)
        ok = (sign_ok and p < level) if significant else (p >= level)
        return ok, f"n={n}: t={t:.3f}, p{_fmt_p_eq(p)}"

    have = {"SM", "SF", "ORCA"} <= set(labels)
    big = [n for n in sizes if n >= 4]
    for other in ("SF", "ORCA"):
        verdicts = [v for n in big for v in [tested("complexity", n, f"SM-{other}", -1, True,
                                                      0.001)] if v] if have else []
        add(f"SM has a lower complexity index than {other}, p < 0.001, for every n >= 4",
            verdicts)
    if have and 3 in sizes:
        v1 = tested("complexity", 3, "SM-SF", -1, True, 0.05)
        v2 = tested("complexity", 3, "SM-ORCA", None, False, 0.05)
        add("n = 3: SM's complexity is significantly lower than SF's (thesis p = 0.013) but "
            "not than ORCA's (thesis p = 0.553)", [v for v in (v1, v2) if v])
    else:
        add("n = 3: SM's complexity is significantly lower than SF's but not than ORCA's", [])
    if have:
        verdicts = []
        for n in sizes:
            means = {p: _mean(results, "path_irregularity", p, n) for p in labels}
            lowest = min(means, key=lambda p: means[p])
            verdicts.append((lowest == "ORCA", f"n={n}: lowest {lowest} ({means[lowest]:.3f})"))
        add("ORCA has the lowest mean path irregularity for every n", verdicts)
        verdicts = []
        for n in sizes:
            means = {p: _mean(results, "path_irregularity", p, n) for p in labels}
            highest = max(means, key=lambda p: means[p])
            verdicts.append((highest == "SF", f"n={n}: highest {highest} ({means[highest]:.3f})"))
        add("SF has the highest mean path irregularity for every n", verdicts)
        verdicts = [v for n in sizes for v in [tested("path_irregularity", n, "SM-SF", -1, True,
                                                        0.001)] if v]
        add("SM's path irregularity is lower than SF's, p < 0.001, for every n", verdicts)
        verdicts = [v for n in sizes if n != 6 for v in
                    [tested("path_irregularity", n, "SM-ORCA", 1, True, 0.001)] if v]
        if 6 in sizes:
            v6 = tested("path_irregularity", 6, "SM-ORCA", None, False, 0.05)
            if v6:
                verdicts.append(v6)
        add("SM's path irregularity is higher than ORCA's, p < 0.001, for n = 3, 4, 5, and not "
            "significantly different for n = 6 (thesis p = 0.879)", verdicts)
    else:
        for text in ("ORCA has the lowest mean path irregularity for every n",
                     "SF has the highest mean path irregularity for every n"):
            add(text, [])
    lb = results["lower_bound"]
    add(f"The Lower Bound is {THESIS_LOWER_BOUND:.3f} for every n",
        [(lb[str(n)] is not None and abs(lb[str(n)] - THESIS_LOWER_BOUND) < 5e-4,
          f"n={n}: {_fmt(lb[str(n)])}") for n in sizes])
    verdicts = []
    for n in sizes:
        best = min(_mean(results, "complexity", p, n) for p in labels)
        value = lb[str(n)]
        verdicts.append((value is not None and value < best,
                         f"n={n}: bound {_fmt(value)} vs best planner {best:.3f}"))
    add("The Lower Bound is below every planner's mean complexity for every n", verdicts)
    if len(sizes) > 1:
        for group, text in ((["SF", "ORCA"], "SF's and ORCA's mean complexity rises with n"),
                            (labels, "Every planner's mean path irregularity rises with n")):
            metric = "complexity" if "complexity" in text else "path_irregularity"
            verdicts = []
            for p in group:
                if p not in labels:
                    continue
                series = [_mean(results, metric, p, n) for n in sizes]
                rising = all(b > a for a, b in zip(series, series[1:]))
                verdicts.append((rising, f"{p}: " + ", ".join(f"{v:.3f}" for v in series)))
            add(text, verdicts)
    return claims


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _fmt_p(p: float | None) -> str:
    if p is None or not math.isfinite(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _fmt_p_eq(p: float | None) -> str:
    text = _fmt_p(p)
    return " " + text if text.startswith("<") else " = " + text


def format_report(results: Mapping[str, Any]) -> str:
    """A plain-text report: means and sds, t-tests beside Table 5.1, bounds, claims, time."""
    config = results.get("config", {})
    labels = list(results["complexity"])
    sizes = sorted(int(n) for n in next(iter(results["complexity"].values())))
    lines = []
    scenarios = config.get("scenarios", "?")
    lines.append(f"Social Momentum simulation study (thesis section 5.3.1): {scenarios} antipodal "
                 f"scenarios per size, n = {', '.join(map(str, sizes))}, planners "
                 f"{', '.join(labels)}, seed {config.get('seed', '?')}"
                 + (" [quick mode]" if config.get("quick") else ""))
    lines.append("")
    for metric, title in (("complexity", "Complexity index (braid, x-t projection)"),
                          ("path_irregularity", "Path irregularity, rad/m")):
        lines.append(f"{title}: mean (sd)")
        header = f"  {'n':>3}" + "".join(f"{label:>18}" for label in labels)
        if metric == "complexity":
            header += f"{'Lower Bound':>14}"
        lines.append(header)
        for n in sizes:
            row = f"  {n:>3}"
            for label in labels:
                cell = results[metric][label][str(n)]
                row += f"{_fmt(cell['mean']):>10} ({_fmt(cell['sd'])})"
            if metric == "complexity":
                row += f"{_fmt(results['lower_bound'][str(n)], 4):>14}"
            lines.append(row)
        lines.append("")
    if "metrics" in results:
        lines.append("Other measures, means per planner: turning rate (rad/m) / path efficiency / "
                     "minimum clearance (m) / time to goal (s)")
        extra = results["metrics"]
        for n in sizes:
            cells = []
            for label in labels:
                values = [extra[m][label][str(n)]["mean"] for m in
                          ("turning_rate", "path_efficiency", "minimum_clearance",
                           "mean_time_to_goal")]
                cells.append(f"{label} " + " / ".join(_fmt(v, 2) for v in values))
            lines.append(f"  {n:>3}   " + ";  ".join(cells))
        lines.append("")
    if "complexity_all_arrived" in results:
        lines.append("Complexity index over the episodes in which every agent arrived: "
                     "mean (episodes)")
        lines.append(f"  {'n':>3}" + "".join(f"{label:>18}" for label in labels))
        cells = results["complexity_all_arrived"]
        for n in sizes:
            lines.append(f"  {n:>3}" + "".join(
                f"{_fmt(cells[label][str(n)]['mean']):>10} ({cells[label][str(n)]['episodes']:>5})"
                for label in labels))
        lines.append("")
    lines.append("Paired t-tests (dof = N - 1), measured vs thesis Table 5.1 (N = 200)")
    width = max([9] + [len(r["pair"]) for r in results["ttests"]])
    lines.append(f"  {'n':>3} {'pair':<{width}} {'metric':<18} {'t':>9} {'p':>8}   "
                 f"{'thesis t':>9} {'thesis p':>9}")
    thesis = {(r["metric"], r["n"], r["pair"]): r for r in THESIS_TABLE_5_1}
    for metric in METRICS:
        for row in (r for r in results["ttests"] if r["metric"] == metric):
            ref = thesis.get((metric, row["n"], row["pair"]))
            ref_t = f"{ref['t']:.3f}" if ref else "-"
            ref_p = ("< 0.001" if ref["p_below"] else f"{ref['p']:.3f}") if ref else "-"
            lines.append(f"  {row['n']:>3} {row['pair']:<{width}} {metric:<18} {_fmt(row['t']):>9} "
                         f"{_fmt_p(row['p']):>8}   {ref_t:>9} {ref_p:>9}")
    lines.append("")
    lines.append(f"Lower Bound (thesis: {THESIS_LOWER_BOUND:.4f} for every n): " + ", ".join(
        f"n={n}: {_fmt(results['lower_bound'][str(n)], 4)}" for n in sizes))
    lines.append("")
    lines.append("Collisions (contact onsets) / episodes with a collision / agents arrived "
                 "/ successful episodes")
    for label in labels:
        cells = []
        for n in sizes:
            k = str(n)
            cells.append(f"n={n}: {results['collisions'][label][k]} / "
                         f"{results.get('collision_episodes', {}).get(label, {}).get(k, '-')} / "
                         f"{results.get('arrivals', {}).get(label, {}).get(k, '-')} / "
                         f"{results.get('success', {}).get(label, {}).get(k, '-')}")
        lines.append(f"  {label:<{max(5, *map(len, labels))}} " + "; ".join(cells))
    failed = sum(v for per in results.get("failed_episodes", {}).values() for v in per.values())
    if failed:
        lines.append(f"  {failed} episodes failed (NaN), e.g.: "
                     + " | ".join(results.get("errors", [])[:3]))
    lines.append("")
    lines.append("Claims of section 5.3.1.3:")
    for claim in results.get("claims", []):
        verdict = {True: "REPRODUCED", False: "NOT REPRODUCED", None: "NOT TESTED"}[
            claim["reproduced"]]
        lines.append(f"  [{verdict}] {claim['claim']}")
        lines.append(f"      {claim['detail']}")
    if config.get("quick"):
        lines.append("  (quick mode: too few scenarios for the thesis' significance levels)")
    lines.append("")
    lines.append(f"Wall time: {results['wall_seconds']:.1f} s with {config.get('workers', '?')} "
                 f"worker process(es)")
    return "\n".join(lines)
