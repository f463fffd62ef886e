"""Figures of the chapter-7 studies (matplotlib, Agg, PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from studies.tanp.protocol import TANP_METRICS, TANP_UNITS
from studies.tanp.records import ChompStudyResults, HttgStudyResults, TanpStudyResults

__all__ = ["plot_httg", "plot_chomp", "plot_tanp"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_httg(results: HttgStudyResults, out: Path) -> list[Path]:
    """``table_7_1.png``: realised rollouts per n, each policy beside the thesis'."""
    plt = _pyplot()
    labels = list(dict.fromkeys(r.planner for r in results.rows))
    sizes = list(dict.fromkeys(r.n for r in results.rows))
    x = np.arange(len(sizes))
    width = 0.8 / (len(labels) + 1)
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    for k, label in enumerate(labels):
        rows = {r.n: r for r in results.rows if r.planner == label}
        ax.bar(x + (k - len(labels) / 2) * width, [rows[n].classes_realised for n in sizes],
               width, label=f"{label}: rollouts realised")
    thesis = {r.n: r.thesis_success for r in results.rows}
    ax.bar(x + (len(labels) / 2) * width, [thesis[n] for n in sizes], width,
           label="thesis Table 7.1")
    ax.set_xticks(x, [f"n={n}" for n in sizes])
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("HTTG: generating every topology")
    fig.tight_layout()
    path = out / "table_7_1.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def plot_chomp(results: ChompStudyResults, out: Path) -> list[Path]:
    """``table_7_2.png``: success and seconds per problem, ours beside the thesis'."""
    plt = _pyplot()
    rows = results.rows
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    x = np.arange(len(rows))
    axes[0].bar(x - 0.2, [r.success for r in rows], 0.4, label="ours")
    axes[0].bar(x + 0.2, [r.thesis_success for r in rows], 0.4, label="thesis")
    axes[0].set_xticks(x, [r.planner for r in rows], rotation=30, ha="right", fontsize=7)
    axes[0].set_ylabel("success (%)")
    axes[0].legend(fontsize=8)
    axes[1].bar(x - 0.2, [r.seconds for r in rows], 0.4, label="ours")
    axes[1].bar(x + 0.2, [r.thesis_seconds for r in rows], 0.4, label="thesis (MATLAB)")
    axes[1].set_yscale("log")
    axes[1].set_xticks(x, [r.planner for r in rows], rotation=30, ha="right", fontsize=7)
    axes[1].set_ylabel("seconds per problem")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    path = out / "table_7_2.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def plot_tanp(results: TanpStudyResults, out: Path) -> list[Path]:
    """``fig_7_6.png``: the four measures per configuration, TANP and ORCA (mean +- sd),
    significance marked (o: p < 0.001, *: p < 0.05)."""
    plt = _pyplot()
    cells = results.cells
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    x = np.arange(len(cells))
    for ax, metric in zip(axes.ravel(), TANP_METRICS):
        for offset, label, colour in ((-0.18, "TANP", "tab:red"),
                                      (0.0, "TANP+additions", "tab:orange"),
                                      (0.18, "ORCA", "tab:blue")):
            if label not in cells[0].summaries:
                continue
            mean = np.array([np.nan if c.summaries[label][metric].mean is None
                             else c.summaries[label][metric].mean for c in cells], dtype=float)
            sd = np.array([np.nan if c.summaries[label][metric].sd is None
                           else c.summaries[label][metric].sd for c in cells], dtype=float)
            ax.errorbar(x + offset, mean, yerr=sd, fmt="o", color=colour, label=label, ms=4,
                        capsize=2)
        for k, c in enumerate(cells):
            p = c.tests[metric].p
            if p is not None and np.isfinite(p) and p < 0.05:
                ax.annotate("o" if p < 0.001 else "*", (k, 1.0), xycoords=("data", "axes fraction"),
                            ha="center", va="top")
        ax.set_xticks(x, [f"{c.n}\n{c.condition[:5]}" for c in cells], fontsize=7)
        unit = TANP_UNITS[metric]
        ax.set_title(metric.replace("_", " ") + (f" ({unit})" if unit else ""), fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(f"TANP vs ORCA ({results.scenarios} scenes per configuration)")
    fig.tight_layout()
    path = out / "fig_7_6.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]
