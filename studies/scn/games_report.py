"""Text reports of the section 3.4.2 games study: one action set, and the action sets side by side."""

from __future__ import annotations

from typing import Mapping

from studies.scn.records import ANALYSES, GameCell, GamesResults

__all__ = ["format_action_sets", "format_games_report"]

#: The measures of the table: key, label, the thesis' direction (section 3.4.2, Figs. 3.11-3.13).
MEASURES = (("entropy", "entropy, bits (travelling rounds)", "SCN lower"),
            ("progress", "progress, tiles/round", "SCN higher"),
            ("time", "time to destination, rounds", "SCN lower, p < 0.001"),
            ("free", "time to get free, rounds", "SCN lower, p < 0.001"))
#: How each analysis is described in the reports.
ANALYSIS_LABELS = {
    "completed": "the thesis' analysis: games both planners completed (unfinished discarded)",
    "all": "all games: an unfinished agent counts max_rounds as time to destination / to get "
           "free, its progress is the distance gained over max_rounds",
}
#: The rules of the outcomes, as printed.
OUTCOME_RULES = ("completed: every agent at its goal within max_rounds; deadlock: unfinished and "
                 "no agent moved in the last 10 rounds; livelock: unfinished, some agent still "
                 "moving")
ACTION_LABELS = {"thesis": "thesis (stay only when no neighbouring square is free)",
                 "stay": "NAMED VARIANT 'stay' (ours: staying always allowed)"}


def _num(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _p(x: float | None) -> str:
    return "-" if x is None else f"{x:.2g}"


def _outcome_lines(cell: GameCell) -> list[str]:
    lines = []
    for planner, label in (("scn", "SCN"), ("greedy", "GREEDY")):
        o = cell.outcomes[planner]
        lines.append(f"   {label:<6} completed {o['completed']:>3} ({cell.rate(planner, 'completed'):.0%}), "
                     f"deadlock {o['deadlock']:>3} ({cell.rate(planner, 'deadlock'):.0%}), "
                     f"livelock {o['livelock']:>3} ({cell.rate(planner, 'livelock'):.0%}) "
                     f"of {cell.games}; collisions {cell.collisions[planner]}")
    return lines


def _analysis_lines(n: int, cell: GameCell, sample: str) -> list[str]:
    a = cell.analyses[sample]
    lines = []
    for key, label, _ in MEASURES:
        t = getattr(a, key)
        lines.append(f"{n:>2} {label:<34} {_num(t.mean_a):>8} {_num(t.mean_b):>8} "
                     f"{_num(t.t):>7} {_p(t.p):>8}{t.stars:<3} {t.pairs}")
    for name, tests in (("entropy", a.entropy_tests), ("progress", a.progress_tests)):
        marks = " ".join(f"{r.round}{r.stars}{'+' if r.mean_a > r.mean_b else '-'}"
                         for r in tests if r.stars)
        lines.append(f"   {name} rounds with p < 0.05 (+: SCN higher, -: SCN lower): "
                     f"{marks or 'none'}")
    return lines


def format_games_report(results: GamesResults) -> str:
    """The study's outcome rates, both paired analyses' tables and the thesis' claims."""
    c = results.config
    lines = [f"SCN vs GREEDY, {c.grid} x {c.grid} grid game (thesis section 3.4.2): {c.games} games "
             f"per n, lambda = {c.lam}, K = {c.k}, eps = {c.eps} tiles, max_rounds = "
             f"{c.max_rounds}, seed {c.seed}" + (" [quick]" if c.quick else ""),
             f"actions: {ACTION_LABELS.get(c.actions, c.actions)}", "",
             f"Outcomes ({OUTCOME_RULES}):"]
    for n, cell in results.cells.items():
        lines.append(f"n = {n}")
        lines += _outcome_lines(cell)
    header = f"{'n':>2} {'measure':<34} {'SCN':>8} {'GREEDY':>8} {'t':>7} {'p':>8}  pairs"
    for sample in ANALYSES:
        lines += ["", f"Paired analysis, {ANALYSIS_LABELS[sample]}:", header, "-" * len(header)]
        for n, cell in results.cells.items():
            lines += _analysis_lines(n, cell, sample)
    lines += ["", "Thesis claims (section 3.4.2):"]
    for claim in results.claims:
        lines.append(f"  [{'reproduced' if claim.reproduced else 'NOT reproduced'}] {claim.text}: "
                     f"{claim.measured}")
    lines.append(f"\n{results.wall_seconds:.1f} s")
    return "\n".join(lines)


def _cellpair(results: GamesResults, n: int, sample: str, key: str) -> str:
    t = getattr(results.cells[n].analyses[sample], key)
    return f"{_num(t.mean_a)} vs {_num(t.mean_b)} p={_p(t.p)}{t.stars} ({t.pairs})"


def format_action_sets(runs: Mapping[str, GamesResults]) -> str:
    """Figs. 3.11-3.13 as a table: per ``n`` and measure, SCN vs GREEDY (p, pairs) for every
    action set and both analyses, beside the thesis' direction; completion rates first."""
    names = list(runs)
    first = runs[names[0]]
    lines = [f"Figs. 3.11-3.13 side by side: {first.config.games} games per n, lambda = "
             f"{first.config.lam}, seed {first.config.seed}; cells: SCN vs GREEDY, paired p, "
             "(pairs)", ""]
    for n in first.cells:
        lines.append(f"n = {n}: completion SCN / GREEDY: " + "; ".join(
            f"{a}: {runs[a].cells[n].rate('scn', 'completed'):.0%} / "
            f"{runs[a].cells[n].rate('greedy', 'completed'):.0%}" for a in names))
        for key, label, thesis in MEASURES:
            lines.append(f"  {label} (thesis: {thesis})")
            for a in names:
                lines.append(f"    {a:<7} " + " | ".join(
                    f"{s}: {_cellpair(runs[a], n, s, key)}" for s in ANALYSES))
    lines += ["", "actions: " + "; ".join(f"{a} = {ACTION_LABELS.get(a, a)}" for a in names),
              "analyses: " + "; ".join(f"{s} = {ANALYSIS_LABELS[s]}" for s in ANALYSES)]
    return "\n".join(lines)
