"""The HTTG vs CHOMP figure of ``socnav bench speed`` (:mod:`studies.speed`): the same
Table 7.2 problems solved by both planners, compared by means as the thesis' Table 7.2.

Timings are wall-clock (``time.perf_counter``), printed, never asserted in tests.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

__all__ = ["bench_httg_chomp"]


def _per_iteration_ms(seconds: list[float], iterations: list[int]) -> float:
    """Summed seconds over summed iterations of the runs with at least one, ms."""
    used = [(t, k) for t, k in zip(seconds, iterations) if k > 0]
    return 1e3 * sum(t for t, _ in used) / sum(k for _, k in used) if used else math.nan


def bench_httg_chomp(problems: int, target: float) -> dict[str, Any]:
    """HTTG and CHOMP on the same ``problems`` 2-agent problems of Table 7.2, by means.

    Every problem is solved, one call each and interleaved, by CHOMP as the thesis ran it (the
    exact winding), by the named CHOMP variant with the surrogate gradient and by HTTG; HTTG
    also runs once batched over every problem. Returns the means (``chomp_ms``,
    ``chomp_surrogate_ms``, ``httg_ms``, ms per problem) and medians, the cost per CHOMP
    iteration and per HTTG step, ``httg_batched_ms`` (per problem), the speed-ups of the means
    (``chomp_ms / httg_ms``, the thesis' comparison; ``chomp_ms / httg_batched_ms``) and each
    planner's success rate (%) on these problems; ``pass`` when the speed-up of the means is
    at least ``target``.
    """
    from planners.chomp import ChompParams, chomp
    from planners.httg import rollout
    from studies.tanp.protocol import AGENT_RADIUS, chomp_problem, scenario_seed

    cases = [chomp_problem(scenario_seed(1, "chomp", 2, i)) for i in range(problems)]
    radii = np.full(2, AGENT_RADIUS)
    surrogate = ChompParams(topology="surrogate")
    runs: dict[str, dict[str, list]] = {k: {"s": [], "it": [], "ok": []}
                                        for k in ("chomp", "surrogate", "httg", "httg_numpy")}
    rollout(cases[0][0], cases[0][1], cases[0][2], np.array([[cases[0][3]]]), record=False)
    for starts, goals, speeds, side in cases:
        for key, params in (("chomp", ChompParams()), ("surrogate", surrogate)):
            started = time.perf_counter()
            result = chomp(starts, goals, speeds, side, radii, params)
            runs[key]["s"].append(time.perf_counter() - started)
            runs[key]["it"].append(result.iterations)
            runs[key]["ok"].append(result.success)
        started = time.perf_counter()
        single = rollout(starts, goals, speeds, np.array([[side]]), record=False)
        runs["httg"]["s"].append(time.perf_counter() - started)
        runs["httg"]["it"].append(int(single.steps[0]))
        runs["httg"]["ok"].append(bool(single.success[0]))
        started = time.perf_counter()
        numpy_one = rollout(starts, goals, speeds, np.array([[side]]), record=False,
                            kernel="numpy")
        runs["httg_numpy"]["s"].append(time.perf_counter() - started)
        runs["httg_numpy"]["it"].append(int(numpy_one.steps[0]))
        runs["httg_numpy"]["ok"].append(bool(numpy_one.success[0]))
    stacked = [np.stack([c[k] for c in cases]) for k in range(3)]
    sides = np.array([[c[3]] for c in cases])
    batched = []
    for _ in range(3):
        started = time.perf_counter()
        rollout(*stacked, sides, record=False)
        batched.append((time.perf_counter() - started) / problems)
    mean = {k: float(np.mean(v["s"]) * 1e3) for k, v in runs.items()}
    batched_ms = float(np.median(batched) * 1e3)
    speedup = mean["chomp"] / mean["httg"]
    return {"problems": problems, "chomp_ms": mean["chomp"],
            "chomp_surrogate_ms": mean["surrogate"], "httg_ms": mean["httg"],
            "chomp_median_ms": float(np.median(runs["chomp"]["s"]) * 1e3),
            "httg_median_ms": float(np.median(runs["httg"]["s"]) * 1e3),
            "chomp_iteration_ms": _per_iteration_ms(runs["chomp"]["s"], runs["chomp"]["it"]),
            "chomp_surrogate_iteration_ms": _per_iteration_ms(runs["surrogate"]["s"],
                                                              runs["surrogate"]["it"]),
            "httg_step_us": 1e3 * _per_iteration_ms(runs["httg"]["s"], runs["httg"]["it"]),
            "httg_numpy_ms": mean["httg_numpy"],
            "httg_numpy_step_us": 1e3 * _per_iteration_ms(runs["httg_numpy"]["s"],
                                                          runs["httg_numpy"]["it"]),
            "chomp_iterations": float(np.mean(runs["chomp"]["it"])),
            "httg_steps": float(np.mean(runs["httg"]["it"])),
            "httg_batched_ms": batched_ms, "speedup": speedup,
            "surrogate_speedup": mean["surrogate"] / mean["httg"],
            "batched_speedup": mean["chomp"] / batched_ms,
            "chomp_success": 100.0 * np.mean(runs["chomp"]["ok"]),
            "chomp_surrogate_success": 100.0 * np.mean(runs["surrogate"]["ok"]),
            "httg_success": 100.0 * np.mean(runs["httg"]["ok"]), "target_ratio": target,
            "pass": speedup >= target, "batched_pass": mean["chomp"] / batched_ms >= target}
