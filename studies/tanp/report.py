"""Printed reports of the chapter-7 studies: our numbers beside the thesis', and findings.

A finding is a sentence stating, with numbers, where a thesis result did or did not reproduce.
"""

from __future__ import annotations

import math

from studies.tanp.protocol import TANP_METRICS, TANP_UNITS, THESIS_FIG_7_6
from studies.tanp.records import ChompStudyResults, HttgStudyResults, TanpStudyResults

__all__ = ["format_httg_report", "format_chomp_report", "format_tanp_report", "httg_findings",
           "chomp_findings", "tanp_findings"]


def _f(value: float | None, spec: str = ".2f") -> str:
    return "n/a" if value is None or not math.isfinite(value) else format(value, spec)


def httg_findings(results: HttgStudyResults) -> tuple[str, ...]:
    """Per number of agents: reproduced (within 5 points of the thesis) or not."""
    out = []
    for row in results.rows:
        if not math.isfinite(row.thesis_success):
            continue
        gap = row.success - row.thesis_success
        verdict = "reproduces" if abs(gap) <= 5.0 else (
            "does NOT reproduce (ours lower)" if gap < 0 else "does NOT reproduce (ours higher)")
        out.append(f"n={row.n}: all-topologies success {row.success:.2f} % vs thesis "
                   f"{row.thesis_success:.2f} %: {verdict}; {row.classes_realised:.2f} % of the "
                   f"{row.outcomes} classes per scene realised on average")
    return tuple(out)


def format_httg_report(results: HttgStudyResults) -> str:
    """Table 7.1 beside the thesis'."""
    lines = [f"Table 7.1: HTTG generating every topology ({results.rows[0].scenarios} scenes per "
             f"n{', QUICK run' if results.quick else ''}; seed {results.seed})",
             f"  {'n':>2} {'outcomes':>8} {'success %':>10} {'thesis %':>9} {'classes %':>10} "
             f"{'arrived %':>10} {'no-overlap %':>12} {'steps':>6} {'s/scene':>8}"]
    for r in results.rows:
        lines.append(f"  {r.n:>2} {r.outcomes:>8} {_f(r.success):>10} {_f(r.thesis_success):>9} "
                     f"{_f(r.classes_realised):>10} {_f(r.arrived):>10} "
                     f"{_f(r.collision_free):>12} {_f(r.mean_steps, '.1f'):>6} "
                     f"{_f(r.seconds_per_scene, '.4f'):>8}")
    lines.append("  (thesis' outcomes column: " + ", ".join(
        f"n={r.n}: {r.thesis_outcomes}" for r in results.rows)
        + "; its 6 for n=3 contradicts its own 2^(n choose 2) = 8, we run all 8)")
    lines.append("  params: " + ", ".join(f"{k}={v}" for k, v in results.params.items()))
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    return "\n".join(lines)


def chomp_findings(results: ChompStudyResults) -> tuple[str, ...]:
    """Which of Table 7.2's comparisons reproduce."""
    chomp, httg = results.rows
    out = []
    higher = httg.success > chomp.success
    out.append(f"success: HTTG {httg.success:.2f} % vs CHOMP {chomp.success:.2f} % (thesis 98.40 "
               f"vs 78.80): HTTG higher {'reproduces' if higher else 'does NOT reproduce'}")
    out.append(f"collision-free success: HTTG {httg.success_collision_free:.2f} % vs CHOMP "
               f"{chomp.success_collision_free:.2f} %")
    out.append(f"time per problem, one problem per call: CHOMP {chomp.seconds * 1e3:.3f} ms, "
               f"HTTG {httg.seconds * 1e3:.3f} ms ({results.speedup:.1f}x; thesis 26.9x); HTTG "
               f"batched over all problems {httg.seconds_batched * 1e3:.4f} ms per problem "
               f"({results.speedup_batched:.0f}x)")
    return tuple(out)


def format_chomp_report(results: ChompStudyResults) -> str:
    """Table 7.2 beside the thesis'."""
    lines = [f"Table 7.2: HTTG vs CHOMP on {results.rows[0].problems} random 2-agent problems"
             f"{' (QUICK run)' if results.quick else ''}; seed {results.seed}",
             f"  {'planner':<7} {'success %':>9} {'thesis':>7} {'no-overlap %':>12} "
             f"{'iterations':>10} {'thesis':>7} {'(all)':>7} {'seconds':>9} {'thesis':>7} "
             f"{'batched s':>10}"]
    for r in results.rows:
        lines.append(f"  {r.planner:<7} {_f(r.success):>9} {_f(r.thesis_success):>7} "
                     f"{_f(r.success_collision_free):>12} {_f(r.iterations, '.1f'):>10} "
                     f"{_f(r.thesis_iterations, '.1f'):>7} {_f(r.iterations_all, '.1f'):>7} "
                     f"{_f(r.seconds, '.5f'):>9} {_f(r.thesis_seconds, '.4f'):>7} "
                     f"{_f(r.seconds_batched, '.6f') if r.seconds_batched else '-':>10}")
    lines.append("  success: the thesis' criteria (CHOMP: desired side within 500 iterations; "
                 "HTTG: desired side once everyone arrived); no-overlap: also no two discs "
                 "overlapping; iterations over successful problems; thesis timings: MATLAB, 2015")
    lines.append("  CHOMP params: " + ", ".join(f"{k}={v}" for k, v in results.chomp_params.items()))
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    return "\n".join(lines)


def tanp_findings(results: TanpStudyResults) -> tuple[str, ...]:
    """Per measure: in how many configurations TANP was significantly better / worse."""
    out = []
    for metric in TANP_METRICS:
        tanp = sum(c.tests[metric].better == "TANP" for c in results.cells)
        orca = sum(c.tests[metric].better == "ORCA" for c in results.cells)
        out.append(f"{metric}: TANP significantly better (p < 0.05) in {tanp}, ORCA in {orca} of "
                   f"{len(results.cells)} configurations; thesis: {THESIS_FIG_7_6[metric]}")
    collisions = {label: sum(c.collisions[label] for c in results.cells)
                  for label in ("TANP", "ORCA")}
    total = sum(c.scenarios for c in results.cells)
    out.append(f"episodes with a collision of a measured agent: TANP {collisions['TANP']}, ORCA "
               f"{collisions['ORCA']} of {total} each")
    return tuple(out)


def format_tanp_report(results: TanpStudyResults) -> str:
    """Fig. 7.6's comparisons: means (sd), paired t-tests, collisions; beside the thesis."""
    lines = [f"Fig. 7.6: TANP vs ORCA, {results.scenarios} scenes per n and condition"
             f"{' (QUICK run)' if results.quick else ''}; seed {results.seed}",
             f"  {results.tuning}"]
    header = f"  {'n':>2} {'condition':<12}" + "".join(
        f" {m + (' [' + TANP_UNITS[m] + ']' if TANP_UNITS[m] else ''):>36}" for m in TANP_METRICS)
    lines.append(header)
    for c in results.cells:
        cells = []
        for m in TANP_METRICS:
            a, b, t = c.summaries["TANP"][m], c.summaries["ORCA"][m], c.tests[m]
            mark = "**" if t.p is not None and math.isfinite(t.p) and t.p < 0.001 else (
                "*" if t.p is not None and math.isfinite(t.p) and t.p < 0.05 else "")
            cells.append(f"{_f(a.mean, '.2f')}/{_f(b.mean, '.2f')} p={_f(t.p, '.1e')}{mark}"
                         f"{'>' + t.better if t.better else ''}")
        lines.append(f"  {c.n:>2} {c.condition:<12}" + "".join(f" {x:>36}" for x in cells)
                     + f"   collisions T/O {c.collisions['TANP']}/{c.collisions['ORCA']}")
    lines.append("  each cell: TANP mean / ORCA mean, paired t-test p (* < 0.05, ** < 0.001), "
                 ">X the significantly better planner")
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    if results.errors:
        lines.append(f"Errors ({len(results.errors)}): " + results.errors[0])
    return "\n".join(lines)
