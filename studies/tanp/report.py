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
    """Per policy and number of agents: reproduced (within 5 points of the thesis) or not.

    The thesis' percentages are compared with our per-rollout rate (``classes_realised``):
    its 99.75 % for 100 scenes cannot be a per-scene rate, 798 of 800 rollouts is. The sign
    alone and arrival are given beside it (a shortfall can be either).
    """
    out = []
    for row in results.rows:
        if not math.isfinite(row.thesis_success):
            continue
        gap = row.classes_realised - row.thesis_success
        verdict = "reproduces" if abs(gap) <= 5.0 else (
            "does NOT reproduce (ours lower)" if gap < 0 else "does NOT reproduce (ours higher)")
        out.append(f"{row.planner} n={row.n}: {row.classes_realised:.2f} % of the "
                   f"{row.scenarios} x {row.outcomes} rollouts realised vs thesis "
                   f"{row.thesis_success:.2f} %: {verdict} (sign alone {row.sign_correct:.2f} %, "
                   f"arrived {row.arrived:.2f} %); scenes with every topology: "
                   f"{row.success:.2f} %")
    return tuple(out)


def format_httg_report(results: HttgStudyResults) -> str:
    """Table 7.1 beside the thesis'."""
    lines = [f"Table 7.1: HTTG generating every topology ({results.rows[0].scenarios} scenes per "
             f"n{', QUICK run' if results.quick else ''}; seed {results.seed})",
             f"  {'policy':<15} {'n':>2} {'outcomes':>8} {'sign %':>7} {'arrived %':>9} "
             f"{'realised %':>10} {'thesis %':>9} {'every-topology scenes %':>23} "
             f"{'no-overlap %':>12} {'steps':>6} {'s/scene':>8}"]
    for r in results.rows:
        lines.append(f"  {r.planner:<15} {r.n:>2} {r.outcomes:>8} {_f(r.sign_correct):>7} "
                     f"{_f(r.arrived):>9} {_f(r.classes_realised):>10} "
                     f"{_f(r.thesis_success):>9} {_f(r.success):>23} "
                     f"{_f(r.collision_free):>12} {_f(r.mean_steps, '.1f'):>6} "
                     f"{_f(r.seconds_per_scene, '.4f'):>8}")
    lines.append("  sign: rollouts whose every pair has the specified winding sign; arrived: "
                 "every agent reached its destination; realised: both (the rate the thesis' "
                 "percentages match: 99.75 % of 100 scenes is no whole number of scenes); "
                 "every-topology scenes: the thesis' text's per-scene definition")
    lines.append("  HTTG: eqs. 7.11-7.13 with the settling reading (a pair's vortex off once "
                 "passed near the destinations, arrived agents inert); HTTG-always-on: the "
                 "earlier reading (vortex on inside R_c for ever); neither is the thesis' word")
    lines.append("  thesis' outcomes column: n=3 lists 6, its text 2^(n choose 2) = 8; we run 8")
    for label, params in results.params.items():
        lines.append(f"  {label}: " + ", ".join(f"{k}={v}" for k, v in params.items()))
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    return "\n".join(lines)


def chomp_findings(results: ChompStudyResults) -> tuple[str, ...]:
    """Which of Table 7.2's comparisons reproduce (the first CHOMP and HTTG rows: CHOMP as
    the thesis ran it, and HTTG)."""
    chomps = [r for r in results.rows if r.planner.startswith("CHOMP")]
    httgs = [r for r in results.rows if not r.planner.startswith("CHOMP")]
    chomp, httg = chomps[0], httgs[0]
    out = []
    for h in httgs:
        out.append(f"success: {h.planner} {h.success:.2f} % (sign {h.sign_correct:.2f} %, "
                   f"arrived {h.arrived:.2f} %) vs {chomp.planner} {chomp.success:.2f} % (thesis "
                   f"HTTG 98.40 vs CHOMP 78.80): HTTG higher "
                   f"{'reproduces' if h.success > chomp.success else 'does NOT reproduce'}; "
                   f"HTTG within 5 points of 98.40: "
                   f"{'yes' if abs(h.success - 98.40) <= 5 else 'NO'}")
    out.append(f"{chomp.planner} (exact winding: no topological gradient) succeeds in "
               f"{chomp.success:.2f} %; {chomp.already:.2f} % were right at iteration 0 (the "
               f"straight initialisation); thesis 78.80 %: "
               f"{'reproduces' if abs(chomp.success - 78.8) <= 5 else 'does NOT reproduce'}")
    for c in chomps[1:]:
        out.append(f"{c.planner} (named variant): {c.success:.2f} %, "
                   f"{c.iterations_nontrivial:.1f} iterations on the problems not right at "
                   f"the start (thesis 80.3)")
    out.append(f"time per problem, means over the same problems, one problem per call: "
               f"{chomp.planner} {chomp.seconds * 1e3:.3f} ms, {httg.planner} "
               f"{httg.seconds * 1e3:.3f} ms: {results.speedup:.1f}x (thesis 26.9x); HTTG batched "
               f"{httg.seconds_batched * 1e3:.4f} ms per problem ({results.speedup_batched:.1f}x)"
               f"; per iteration {chomp.ms_per_iteration:.4f} ms vs per step "
               f"{httg.ms_per_iteration:.4f} ms")
    return tuple(out)


def format_chomp_report(results: ChompStudyResults) -> str:
    """Table 7.2 beside the thesis'."""
    lines = [f"Table 7.2: HTTG vs CHOMP on {results.rows[0].problems} random 2-agent problems"
             f"{' (QUICK run)' if results.quick else ''}; seed {results.seed}",
             f"  {'planner':<22} {'success %':>9} {'thesis':>6} {'sign %':>7} {'arrived %':>9} "
             f"{'no-overlap %':>12} {'at it. 0 %':>10} {'iterations':>10} {'non-trivial':>11} "
             f"{'thesis':>6} {'(all)':>6} {'ms mean':>9} {'thesis':>6} {'ms/it.':>7} "
             f"{'batched ms':>10}"]
    for r in results.rows:
        lines.append(f"  {r.planner:<22} {_f(r.success):>9} {_f(r.thesis_success, '.1f'):>6} "
                     f"{_f(r.sign_correct):>7} {_f(r.arrived):>9} "
                     f"{_f(r.success_collision_free):>12} {_f(r.already):>10} "
                     f"{_f(r.iterations, '.1f'):>10} {_f(r.iterations_nontrivial, '.1f'):>11} "
                     f"{_f(r.thesis_iterations, '.1f'):>6} {_f(r.iterations_all, '.1f'):>6} "
                     f"{_f(r.seconds * 1e3, '.3f'):>9} {_f(r.thesis_seconds * 1e3, '.1f'):>6} "
                     f"{_f(r.ms_per_iteration, '.4f'):>7} "
                     f"{_f(r.seconds_batched * 1e3, '.4f') if r.seconds_batched else '-':>10}")
    lines.append("  success: the thesis' criteria (CHOMP: desired side within 500 iterations, "
                 "the one stopping rule, iterations and time measured to it; HTTG: desired side "
                 "once everyone arrived); sign: desired side (HTTG: arrived or not); at it. 0: "
                 "CHOMP's straight initialisation already right; non-trivial: iterations over "
                 "the successes that needed a step; ms mean: per problem, one problem per call "
                 "(thesis: MATLAB, 2015 MacBook Pro)")
    lines.append("  CHOMP: the exact winding as the thesis ran it (F_top has no gradient); "
                 "CHOMP-surrogate l=...: a named variant of ours (sum-of-sines winding with a "
                 "gradient) at that lambda_top; CHOMP's eta and lambda_col were grid-searched "
                 "for the surrogate on tuning problems, HTTG's parameters on Table 7.1 tuning "
                 "scenes: not tuned alike")
    lines.append(f"  speed-up, means over the same problems: {results.speedup:.1f}x (one problem "
                 f"per call), {results.speedup_batched:.1f}x (HTTG batched); thesis 26.9x")
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    return "\n".join(lines)


def tanp_findings(results: TanpStudyResults) -> tuple[str, ...]:
    """Per measure: in how many configurations each TANP was significantly better / worse
    than ORCA; the collision episodes of the three planners."""
    out = []
    for metric in TANP_METRICS:
        for label, key in (("TANP", "tests"), ("TANP+additions", "tests_additions")):
            tests = [getattr(c, key).get(metric) for c in results.cells]
            if not all(tests):
                continue
            tanp = sum(t.better == "TANP" for t in tests)
            orca = sum(t.better == "ORCA" for t in tests)
            out.append(f"{metric}: {label} significantly better (p < 0.05) in {tanp}, ORCA in "
                       f"{orca} of {len(results.cells)} configurations; thesis: "
                       f"{THESIS_FIG_7_6[metric]}")
    labels = [label for label in results.planners]
    collisions = {label: sum(c.collisions[label] for c in results.cells) for label in labels}
    total = sum(c.scenarios for c in results.cells)
    out.append("episodes with a collision of a measured agent: " + ", ".join(
        f"{label} {collisions[label]}" for label in labels) + f" of {total} each")
    return tuple(out)


#: The community metrics printed per configuration, with units (all are in results.json).
_COMMUNITY_PRINTED = (("agent_success", ""), ("agent_spl", ""), ("time", "s"), ("jerk_avg", "m/s^3"),
                      ("personal_space_violation", ""), ("minimum_distance_to_person", "m"),
                      ("minimum_time_to_collision", "s"))


def _community_lines(results: TanpStudyResults) -> list[str]:
    """The community metric set, TANP / ORCA means per configuration."""
    if not results.cells or not results.cells[0].community:
        return []
    lines = ["Community metric set (Francis et al. 2023) of the measured agents, every scene "
             "with a value: TANP mean / ORCA mean",
             f"  {'n':>2} {'condition':<12}" + "".join(
                 f" {m + (' [' + u + ']' if u else ''):>26}" for m, u in _COMMUNITY_PRINTED)]
    for c in results.cells:
        lines.append(f"  {c.n:>2} {c.condition:<12}" + "".join(
            f" {_f(c.community['TANP'][m].mean) + ' / ' + _f(c.community['ORCA'][m].mean):>26}"
            for m, _ in _COMMUNITY_PRINTED))
    lines.append("  (agent_success / agent_spl: ADDITIONS ignoring wall contact: the scenes' starts "
                 "and goals lie on the workspace circle, so Francis et al.'s success and SPL read "
                 "0 by construction; all metrics are in results.json)")
    return lines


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
                     + "   collisions " + "/".join(str(c.collisions[label])
                                                   for label in results.planners))
    lines.append("  each cell: TANP mean / ORCA mean, paired t-test p (* < 0.05, ** < 0.001), "
                 ">X the significantly better planner; TANP: as the thesis writes it "
                 "(heading = velocity, arrived agents reactive); collisions: episodes with a "
                 "collision of a measured agent, " + " / ".join(results.planners))
    lines.append("  TANP+additions (this project's heading = goal, arrived agents ignored), "
                 "mean / ORCA mean:")
    for c in results.cells:
        if "TANP+additions" not in c.summaries:
            continue
        lines.append(f"  {c.n:>2} {c.condition:<12}" + "".join(
            f" {_f(c.summaries['TANP+additions'][m].mean, '.2f')}/"
            f"{_f(c.summaries['ORCA'][m].mean, '.2f')} p={_f(c.tests_additions[m].p, '.1e')}"
            f"{'>' + c.tests_additions[m].better if c.tests_additions[m].better else ''}"
            .rjust(37) for m in TANP_METRICS))
    lines.extend(_community_lines(results))
    lines.append("Findings:")
    lines.extend(f"  - {f}" for f in results.findings)
    if results.errors:
        lines.append(f"Errors ({len(results.errors)}): " + results.errors[0])
    return "\n".join(lines)
