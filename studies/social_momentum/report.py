"""The printed report of the section 5.3.1 study."""

from __future__ import annotations

from studies.social_momentum.formatting import fmt, fmt_p
from studies.social_momentum.protocol import METRICS, THESIS_LOWER_BOUND, THESIS_TABLE_5_1
from studies.social_momentum.records import StudyResults

__all__ = ["format_report"]

#: Further measures in the report's "Other measures" lines, in order.
_OTHER_MEASURES = ("turning_rate", "path_efficiency", "minimum_clearance", "mean_time_to_goal")


def format_report(results: StudyResults) -> str:
    """A plain-text report: means and sds, t-tests beside Table 5.1, bounds, claims, time.

    Sizes are listed in increasing ``n``; planners in study order. A saved ``results.json``
    can be reported with ``format_report(StudyResults.from_dict(json.load(handle)))``.
    """
    config = results.config
    labels = results.labels
    sizes = sorted(results.sizes)
    cells = results.cells
    lines = []
    lines.append(f"Social Momentum simulation study (thesis section 5.3.1): {config.scenarios} "
                 f"antipodal scenarios per size, n = {', '.join(map(str, sizes))}, planners "
                 f"{', '.join(labels)}, seed {config.seed}"
                 + (" [quick mode]" if config.quick else ""))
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
                cell = results.summary(metric, label, n)
                row += f"{fmt(cell.mean):>10} ({fmt(cell.sd)})"
            if metric == "complexity":
                row += f"{fmt(results.lower_bounds[n].mean, 4):>14}"
            lines.append(row)
        lines.append("")
    lines.append("Other measures, means per planner: turning rate (rad/m) / path efficiency / "
                 "minimum clearance (m) / time to goal (s)")
    for n in sizes:
        parts = []
        for label in labels:
            values = [results.summary(m, label, n).mean for m in _OTHER_MEASURES]
            parts.append(f"{label} " + " / ".join(fmt(v, 2) for v in values))
        lines.append(f"  {n:>3}   " + ";  ".join(parts))
    lines.append("")
    lines.append("Complexity index over the episodes in which every agent arrived: "
                 "mean (episodes)")
    lines.append(f"  {'n':>3}" + "".join(f"{label:>18}" for label in labels))
    for n in sizes:
        arrived = [cells[label][n].complexity_all_arrived for label in labels]
        lines.append(f"  {n:>3}" + "".join(f"{fmt(a.mean):>10} ({a.episodes:>5})"
                                           for a in arrived))
    lines.append("")
    lines.append("Paired t-tests (dof = N - 1), measured vs thesis Table 5.1 (N = 200)")
    width = max([9] + [len(r.pair) for r in results.ttests])
    lines.append(f"  {'n':>3} {'pair':<{width}} {'metric':<18} {'t':>9} {'p':>8}   "
                 f"{'thesis t':>9} {'thesis p':>9}")
    thesis = {(r["metric"], r["n"], r["pair"]): r for r in THESIS_TABLE_5_1}
    for metric in METRICS:
        for row in (r for r in results.ttests if r.metric == metric):
            ref = thesis.get((metric, row.n, row.pair))
            ref_t = f"{ref['t']:.3f}" if ref else "-"
            ref_p = ("< 0.001" if ref["p_below"] else f"{ref['p']:.3f}") if ref else "-"
            lines.append(f"  {row.n:>3} {row.pair:<{width}} {metric:<18} {fmt(row.t):>9} "
                         f"{fmt_p(row.p):>8}   {ref_t:>9} {ref_p:>9}")
    lines.append("")
    lines.append(f"Lower Bound (thesis: {THESIS_LOWER_BOUND:.4f} for every n): " + ", ".join(
        f"n={n}: {fmt(results.lower_bounds[n].mean, 4)}" for n in sizes))
    lines.append("")
    lines.append("Collisions (contact onsets) / episodes with a collision / agents arrived "
                 "/ successful episodes")
    for label in labels:
        parts = [f"n={n}: {c.collisions} / {c.collision_episodes} / {c.arrivals} / {c.success}"
                 for n, c in ((n, cells[label][n]) for n in sizes)]
        lines.append(f"  {label:<{max(5, *map(len, labels))}} " + "; ".join(parts))
    failed = sum(cell.failed_episodes for per_size in cells.values() for cell in per_size.values())
    if failed:
        lines.append(f"  {failed} episodes failed (NaN), e.g.: "
                     + " | ".join(results.errors[:3]))
    lines.append("")
    lines.append("Claims of section 5.3.1.3:")
    for claim in results.claims:
        verdict = {True: "REPRODUCED", False: "NOT REPRODUCED", None: "NOT TESTED"}[
            claim.reproduced]
        lines.append(f"  [{verdict}] {claim.claim}")
        lines.append(f"      {claim.detail}")
    if config.quick:
        lines.append("  (quick mode: too few scenarios for the thesis' significance levels)")
    lines.append("")
    lines.append(f"Wall time: {results.wall_seconds:.1f} s with {config.workers} "
                 f"worker process(es)")
    return "\n".join(lines)
