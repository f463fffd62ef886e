"""Figures of the SCN studies, matplotlib with Agg, each as PNG and SVG.

* Figs. 3.11 / 3.12 (``scn_games_n{N}``): entropy per round and progress per round, SCN (red) vs
  GREEDY (blue), with the per-round paired t-test marks ``*``/``**``/``***`` above the rounds.
* Fig. 3.13 (``scn_games_times``): mean time to destination and time to get free per ``n``,
  error bars from the 25th to the 75th percentile, marks of the paired t-tests. Both figures
  have a row per paired analysis (games both completed, the thesis'; all games).
* ``scn_games_actions_n{N}``: Figs. 3.11-3.13 of every action set side by side.
* Figs. 4.5 / 4.6 (``scn_crowd_time``, ``scn_crowd_entropy``): see :func:`plot_crowd`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from typing import Mapping

from studies.scn.records import ANALYSES, GamesResults

__all__ = ["plot_action_sets", "plot_games"]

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


def _profile(ax, analysis, which: str, ylabel: str) -> None:
    profile = getattr(analysis, f"{which}_profile")
    tests = getattr(analysis, f"{which}_tests")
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


def _times(ax, analysis, title: str) -> None:
    """Fig. 3.13's bars: time to destination and to get free, 25-75 percentile error bars."""
    for j, key in enumerate(("time", "free")):
        spreads = getattr(analysis, f"{key}_spread")
        for i, planner in enumerate(("scn", "greedy")):
            s = spreads[planner]
            if s.mean is None:
                continue
            x = 3 * j + i
            ax.bar(x, s.mean, color=COLOURS[planner], label=LABELS[planner] if j == 0 else None)
            ax.errorbar(x, s.mean, yerr=[[max(0.0, s.mean - s.p25)], [max(0.0, s.p75 - s.mean)]],
                        color="k", capsize=3)
        top = max((spreads[p].p75 or 0) for p in spreads)
        ax.text(3 * j + 0.5, top * 1.05, getattr(analysis, key).stars, ha="center")
    peak = max((getattr(analysis, f"{k}_spread")[p].p75 or 0) for k in ("time", "free")
               for p in ("scn", "greedy"))
    ax.set_ylim(top=peak * 1.2 + 1e-9)
    ax.set_xticks([0.5, 3.5], ["time to\ndestination", "time to\nget free"])
    ax.set_ylabel("rounds")
    ax.set_title(title, fontsize=9)
    ax.legend()


SAMPLE_TITLES = {"completed": "games both completed (thesis)", "all": "all games (unfinished censored)"}


def plot_games(results: GamesResults, out: Path) -> list[Path]:
    """Write Figs. 3.11-3.13 of the games study into ``out``, one row per paired analysis
    (the thesis': completed games; and all games); returns the paths."""
    plt = _pyplot()
    paths: list[Path] = []
    actions = results.config.actions
    for n, cell in results.cells.items():
        fig, axes = plt.subplots(len(ANALYSES), 2, figsize=(10, 3.8 * len(ANALYSES)), squeeze=False)
        for row, sample in zip(axes, ANALYSES):
            analysis = cell.analyses[sample]
            _profile(row[0], analysis, "entropy", "mean entropy per agent, bits")
            _profile(row[1], analysis, "progress", "mean progress per agent, tiles/round")
            row[0].set_title(f"{SAMPLE_TITLES[sample]}, {analysis.pairs} games", fontsize=9)
        fig.suptitle(f"SCN vs GREEDY, {n} agents, actions '{actions}' "
                     f"(lambda = {results.config.lam}, K = {results.config.k})")
        fig.tight_layout()
        paths += _save(fig, Path(out) / f"scn_games_n{n}")
        plt.close(fig)
    fig, axes = plt.subplots(len(ANALYSES), len(results.cells),
                             figsize=(4.5 * len(results.cells), 3.8 * len(ANALYSES)), squeeze=False)
    for j, (n, cell) in enumerate(results.cells.items()):
        for i, sample in enumerate(ANALYSES):
            a = cell.analyses[sample]
            _times(axes[i][j], a, f"{n} agents, {SAMPLE_TITLES[sample]} ({a.pairs})")
    fig.suptitle(f"actions '{actions}'")
    fig.tight_layout()
    paths += _save(fig, Path(out) / "scn_games_times")
    plt.close(fig)
    return paths


def plot_action_sets(runs: Mapping[str, GamesResults], out: Path) -> list[Path]:
    """Figs. 3.11-3.13 of every action set side by side (the thesis' analysis): per ``n`` one
    figure, a row per action set, columns entropy, progress, times; returns the paths."""
    plt = _pyplot()
    paths: list[Path] = []
    first = next(iter(runs.values()))
    for n in first.cells:
        fig, axes = plt.subplots(len(runs), 3, figsize=(15, 3.8 * len(runs)), squeeze=False)
        for row, (actions, res) in zip(axes, runs.items()):
            a = res.cells[n].completed
            _profile(row[0], a, "entropy", "mean entropy per agent, bits")
            _profile(row[1], a, "progress", "mean progress per agent, tiles/round")
            _times(row[2], a, f"actions '{actions}': {a.pairs} games both completed")
            row[0].set_title(f"actions '{actions}'", fontsize=9)
        fig.suptitle(f"Figs. 3.11-3.13, {n} agents, by action set (lambda = {first.config.lam})")
        fig.tight_layout()
        paths += _save(fig, Path(out) / f"scn_games_actions_n{n}")
        plt.close(fig)
    return paths


CROWD_COLOURS = {"4SF": "#1f77b4", "1SCNv3SF": "#d62728", "3SF": "#2ca02c",
                 "1SCNv3SF-1SCN": "#ff7f0e"}


def plot_crowd(results, out: Path) -> list[Path]:
    """Figs. 4.5 (times, 25-75 percentile bars) and 4.6 (entropy profiles; black circles where
    1SCNv3SF, squares where the 1SCNv3SF-1SCN playback, is significantly below 3SF,
    p <= 0.022) of the crowd study."""
    plt = _pyplot()
    paths: list[Path] = []
    fig, ax = plt.subplots(figsize=(5, 3.8))
    for x, e in enumerate(("4SF", "1SCNv3SF", "3SF")):
        s = results.times[e]
        if s.mean is None:
            continue
        ax.bar(x, s.mean, color=CROWD_COLOURS[e])
        ax.errorbar(x, s.mean, yerr=[[max(0.0, s.mean - s.p25)], [max(0.0, s.p75 - s.mean)]],
                    color="k", capsize=3)
    ax.set_xticks([0, 1, 2], ["4SF", "1SCNv3SF", "3SF"])
    ax.set_ylabel("time to destination, s (agents 1-3)")
    t4, t3 = results.time_tests["1SCNv3SF-4SF"], results.time_tests["1SCNv3SF-3SF"]
    ax.set_title(f"p vs 4SF = {t4.p if t4.p is None else f'{t4.p:.2g}'}, "
                 f"vs 3SF = {t3.p if t3.p is None else f'{t3.p:.2g}'}", fontsize=9)
    paths += _save(fig, Path(out) / "scn_crowd_time")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for e, prof in results.entropy_profile.items():
        t = np.arange(len(prof))
        ax.plot(t, prof, "-", color=CROWD_COLOURS[e], label=e)
    for name, key, marker in (("1SCNv3SF", "1SCNv3SF-3SF", "o"),
                              ("1SCNv3SF-1SCN", "1SCNv3SF-1SCN-3SF", "s")):
        prof = np.asarray(results.entropy_profile[name])
        for r in results.entropy_tests[key]:
            if r.p is not None and r.p <= 0.022 and r.mean_a < r.mean_b:
                ax.plot(r.round, prof[r.round], marker, mfc="none", mec="k")
    ax.axvspan(0, 5, color="0.85", zorder=0)
    live = [i for prof in results.entropy_profile.values() for i, h in enumerate(prof) if h > 0.01]
    if live:
        ax.set_xlim(0, max(live) + 5)
    ax.set_xlabel("time step (0.2 s)")
    ax.set_ylabel("mean entropy, bits (agents 1-3)")
    ax.legend(fontsize=8)
    paths += _save(fig, Path(out) / "scn_crowd_entropy")
    plt.close(fig)
    return paths
