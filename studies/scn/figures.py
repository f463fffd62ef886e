"""Figures of the SCN studies, matplotlib with Agg, each as PNG and SVG.

* Figs. 3.11 / 3.12 (``scn_games_n{N}``): entropy per round and progress per round, SCN (red) vs
  GREEDY (blue), with the per-round paired t-test marks ``*``/``**``/``***`` above the rounds.
* Fig. 3.13 (``scn_games_times``): mean time to destination and time to get free per ``n``,
  error bars from the 25th to the 75th percentile, marks of the paired t-tests.
* Figs. 4.5 / 4.6 (``scn_crowd_time``, ``scn_crowd_entropy``): see :func:`plot_crowd`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from studies.scn.records import GamesResults

__all__ = ["plot_games"]

COLOURS = {"scn": "#d62728", "greedy": "#1f77b4"}
LABELS = {"scn": "SCN", "greedy": "GREEDY"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, stem: Path) -> list[Path]:
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for p in paths:
        fig.savefig(p, dpi=120, bbox_inches="tight")
    return paths


def _profile(ax, cell, which: str, ylabel: str) -> None:
    profile = getattr(cell, f"{which}_profile")
    tests = getattr(cell, f"{which}_tests")
    first = 0 if which == "entropy" else 1
    top = 0.0
    for planner in ("greedy", "scn"):
        y = np.asarray(profile[planner])
        x = np.arange(first, first + y.size)
        ax.plot(x, y, "o-", color=COLOURS[planner], label=LABELS[planner], ms=3)
        top = max(top, float(y.max()) if y.size else 0.0)
    for t in tests:
        if t.stars:
            ax.text(t.round, top * 1.04, t.stars, rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set_ylim(top=top * 1.25 + 1e-9)
    ax.set_xlabel("round")
    ax.set_ylabel(ylabel)
    ax.legend()


def plot_games(results: GamesResults, out: Path) -> list[Path]:
    """Write Figs. 3.11-3.13 of the games study into ``out``; returns the paths."""
    plt = _pyplot()
    paths: list[Path] = []
    for n, cell in results.cells.items():
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        _profile(axes[0], cell, "entropy", "mean entropy per agent, bits")
        _profile(axes[1], cell, "progress", "mean progress per agent, tiles/round")
        fig.suptitle(f"SCN vs GREEDY, {n} agents, {cell.pairs} paired games "
                     f"(lambda = {results.config.lam}, K = {results.config.k})")
        paths += _save(fig, Path(out) / f"scn_games_n{n}")
        plt.close(fig)
    fig, axes = plt.subplots(1, len(results.cells), figsize=(4.5 * len(results.cells), 3.8),
                             squeeze=False)
    for ax, (n, cell) in zip(axes[0], results.cells.items()):
        for j, (key, label) in enumerate((("time", "time to destination"),
                                          ("free", "time to get free"))):
            spreads = getattr(cell, f"{key}_spread")
            for i, planner in enumerate(("scn", "greedy")):
                s = spreads[planner]
                if s.mean is None:
                    continue
                x = 3 * j + i
                ax.bar(x, s.mean, color=COLOURS[planner], label=LABELS[planner] if j == 0 else None)
                ax.errorbar(x, s.mean, yerr=[[max(0.0, s.mean - s.p25)], [max(0.0, s.p75 - s.mean)]], color="k",
                            capsize=3)
            test = getattr(cell, key)
            top = max((spreads[p].p75 or 0) for p in spreads)
            ax.text(3 * j + 0.5, top * 1.05, test.stars, ha="center")
        ax.set_xticks([0.5, 3.5], ["time to\ndestination", "time to\nget free"])
        ax.set_ylabel("rounds")
        ax.set_title(f"{n} agents ({cell.pairs} games)")
        ax.legend()
    paths += _save(fig, Path(out) / "scn_games_times")
    plt.close(fig)
    return paths
