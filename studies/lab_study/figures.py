"""Figures of the lab study (thesis Figs. 6.4 and 6.5): the models' expected means per
condition with 95 % confidence intervals, matplotlib with Agg, written as PNG."""

from __future__ import annotations

from pathlib import Path

from studies.lab_study.protocol import MEASURES
from studies.lab_study.records import PilotResults

__all__ = ["plot_pilot"]

#: Symbols the default font lacks, spelled out.
_PLAIN = {"𝓔": "path eff.", "τ": "tau"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _panel(ax, model, title: str) -> None:
    labels = [m.condition for m in model.means]
    xs = list(range(len(labels)))
    for x, m in zip(xs, model.means):
        if m.mean is None:
            continue
        ax.errorbar([x], [m.mean], yerr=[[m.mean - m.low], [m.high - m.mean]], fmt="o",
                    color="#1f77b4", capsize=4)
    p = model.anova.p_value
    ax.set_title(f"{title}\n" + (f"F={model.anova.f_value:.3g}, p={p:.3g}" if p is not None
                                 else "no model"), fontsize=9)
    ax.set_xticks(xs, labels)
    ax.set_xlim(-0.5, len(labels) - 0.5)
    ax.grid(axis="y", alpha=0.3)


def _figure(results: PilotResults, keys: list[tuple[str, str]], title: str, path: Path) -> Path:
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(keys), figsize=(2.6 * len(keys), 3.2), squeeze=False)
    for ax, (dataset, measure) in zip(axes[0], keys):
        symbol, unit, _ = MEASURES[measure]
        symbol = _PLAIN.get(symbol, symbol)
        _panel(ax, results.model(dataset, measure), f"{dataset} {symbol} [{unit}]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_pilot(results: PilotResults, out: Path) -> list[Path]:
    """``fig_6_4.png`` (the robot's measures) and ``fig_6_5.png`` (the humans' measures and the
    group's TC) into ``out``."""
    robot = [(m.dataset, m.measure) for m in results.models if m.dataset == "robot"]
    human = [(m.dataset, m.measure) for m in results.models if m.dataset in ("human", "group")]
    note = "simulated pilot: expected means, 95% CI"
    return [_figure(results, robot, f"Fig. 6.4 (robot, close interactions) — {note}",
                    out / "fig_6_4.png"),
            _figure(results, human, f"Fig. 6.5 (humans near the robot; group) — {note}",
                    out / "fig_6_5.png")]
