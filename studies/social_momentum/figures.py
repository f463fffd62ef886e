"""Figures of the section 5.3.1 study (thesis Figures 5.5 and 5.6), matplotlib with Agg.

Each figure is written as PNG and SVG. Points are planner means per number of agents with 95%
confidence intervals of the mean (t distribution, ``N - 1`` dof) over the scenes every planner
completed; the reference planner's
points (SM) are marked black where it is significantly better (complexity: lower; path
irregularity: different, as in the thesis' caption) than every other planner, green where it is
significantly better than some of them only (paired t-tests, ``alpha``).
"""

from __future__ import annotations

import math
from pathlib import Path

from studies.social_momentum.records import StudyResults

__all__ = ["plot_study", "plot_complexity", "plot_path_irregularity", "plot_community_metrics"]

#: Line colours by planner label.
COLOURS = {"SM": "#d62728", "SF": "#1f77b4", "ORCA": "#ff7f0e", "LB": "#555555"}
_FALLBACK = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _ci95(sd: float | None, count: int) -> float:
    from scipy import stats

    if sd is None or count < 2 or not math.isfinite(sd):
        return 0.0
    return float(stats.t.ppf(0.975, count - 1) * sd / math.sqrt(count))


def _significance(results: StudyResults, metric: str, n: int, alpha: float,
                  direction: int | None) -> tuple[list[str], list[str]]:
    """Which other planners the reference differs from significantly for ``metric`` at ``n``
    (``direction`` -1: lower only; ``None``: either way), and which were tested."""
    significant, tested = [], []
    reference = results.labels[0]
    for row in results.ttests:
        if row.metric != metric or row.n != n or row.reference != reference:
            continue
        tested.append(row.other)
        if row.t is None or row.p is None:
            continue
        if row.p < alpha and (direction is None or row.t * direction > 0):
            significant.append(row.other)
    return significant, tested


def _plot_metric(results: StudyResults, metric: str, stem: Path, *, title: str,
                 ylabel: str, direction: int | None, lower_bound: bool) -> list[Path]:
    plt = _pyplot()
    count = results.config.scenarios
    alpha = results.config.alpha
    labels = results.labels
    sizes = sorted(results.sizes)
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    offsets = {label: (k - (len(labels) - 1) / 2) * 0.06 for k, label in enumerate(labels)}
    for k, label in enumerate(labels):
        colour = COLOURS.get(label, _FALLBACK[k % len(_FALLBACK)])
        means, errs, xs = [], [], []
        for n in sizes:
            cell = results.summary(metric, label, n)
            if cell.mean is None:
                continue
            xs.append(n + offsets[label])
            means.append(cell.mean)
            errs.append(_ci95(cell.sd, cell.episodes))
        ax.errorbar(xs, means, yerr=errs, color=colour, marker="o", markersize=5, capsize=3,
                    linewidth=1.5, label=label)
    reference = labels[0]
    marked_all = marked_some = False
    for n in sizes:
        cell = results.summary(metric, reference, n)
        if cell.mean is None:
            continue
        significant, tested = _significance(results, metric, n, alpha, direction)
        if not significant:
            continue
        full = set(significant) == set(tested)
        ax.plot([n + offsets[reference]], [cell.mean], marker="o", markersize=9,
                color="black" if full else "green", zorder=5, linestyle="none",
                label=None)
        marked_all |= full
        marked_some |= not full
    if lower_bound:
        values = [(n, results.lower_bounds[n].mean) for n in sizes
                  if results.lower_bounds[n].mean is not None]
        if values:
            ax.plot([n for n, _ in values], [v for _, v in values], color=COLOURS["LB"],
                    linestyle="--", marker="s", markersize=4, label="Lower Bound")
    what = "lower" if direction == -1 else "different"
    if marked_all:
        ax.plot([], [], marker="o", color="black", linestyle="none", markersize=9,
                label=f"{reference} significantly {what} than all (p < {alpha:g})")
    if marked_some:
        ax.plot([], [], marker="o", color="green", linestyle="none", markersize=9,
                label=f"{reference} significantly {what} than some (p < {alpha:g})")
    ax.set_xticks(sizes)
    ax.set_xlabel("number of agents")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}\nscenes every planner completed (of {count} per size), mean with "
                 f"95% CI", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    paths = []
    for suffix in (".png", ".svg"):
        path = stem.with_suffix(suffix)
        fig.savefig(path, dpi=150)
        paths.append(path)
    plt.close(fig)
    return paths


def plot_complexity(results: StudyResults, out: Path) -> list[Path]:
    """Figure 5.5: mean complexity index per planner and n, with the Lower Bound."""
    return _plot_metric(results, "complexity", Path(out) / "fig_5_5_complexity",
                        title="Fig. 5.5: average Complexity Index", ylabel="complexity index",
                        direction=-1, lower_bound=True)


def plot_path_irregularity(results: StudyResults, out: Path) -> list[Path]:
    """Figure 5.6: mean path irregularity per agent, per planner and n."""
    return _plot_metric(results, "path_irregularity", Path(out) / "fig_5_6_path_irregularity",
                        title="Fig. 5.6: average Path Irregularity per agent",
                        ylabel="path irregularity (rad/m)", direction=None, lower_bound=False)


def plot_community_metrics(results: StudyResults, out: Path) -> list[Path]:
    """The community metric set (Francis et al. 2023) of the printed report, one panel per
    metric: planner means per n with 95% CIs over the common scenes. ``[]`` for results that
    predate the metric set."""
    from studies.social_momentum.protocol import COMMUNITY_REPORTED

    labels, sizes = results.labels, sorted(results.sizes)
    if "community_agent_success" not in results.cells[labels[0]][sizes[0]].summaries:
        return []
    plt = _pyplot()
    columns = 4
    rows = math.ceil(len(COMMUNITY_REPORTED) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows), squeeze=False)
    offsets = {label: (k - (len(labels) - 1) / 2) * 0.08 for k, label in enumerate(labels)}
    for ax, (name, unit) in zip(axes.flat, COMMUNITY_REPORTED):
        for k, label in enumerate(labels):
            cells = [(n, results.summary(f"community_{name}", label, n)) for n in sizes]
            cells = [(n, c) for n, c in cells if c.mean is not None]
            ax.errorbar([n + offsets[label] for n, _ in cells], [c.mean for _, c in cells],
                        yerr=[_ci95(c.sd, c.episodes) for _, c in cells], marker="o",
                        markersize=3, capsize=2, linewidth=1.2, label=label,
                        color=COLOURS.get(label, _FALLBACK[k % len(_FALLBACK)]))
        ax.set_title(f"{name.replace('_', ' ')} ({unit})", fontsize=9)
        ax.set_xticks(sizes)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(COMMUNITY_REPORTED):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Community metric set (Francis et al. 2023) per agent, mean with 95% CI over "
                 "the scenes every planner completed; x: number of agents\n(agent success / "
                 "SPL are additions ignoring wall contact: antipodal goals lie on the circle)",
                 fontsize=9)
    fig.tight_layout()
    paths = []
    for suffix in (".png", ".svg"):
        path = Path(out) / f"community_metrics{suffix}"
        fig.savefig(path, dpi=130)
        paths.append(path)
    plt.close(fig)
    return paths


def plot_study(results: StudyResults, out: Path) -> list[Path]:
    """Every figure into ``out`` (created): Figs. 5.5 and 5.6 and the community metric set;
    returns their paths (PNG and SVG each)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return (plot_complexity(results, out) + plot_path_irregularity(results, out)
            + plot_community_metrics(results, out))
