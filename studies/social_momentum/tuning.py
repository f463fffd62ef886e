"""What separates this Social Momentum from the thesis': a sweep on tuning seeds only.

The chapter-5 study draws its scenarios from study seed 0 (and 1 for confirmation); this
module draws them from study seed :data:`TUNING_SEED` (10000) through the same
:func:`~.protocol.scenario_seed`, so nothing measured here is tuned on the study's scenarios.

Each *configuration* is a planner (registry name and parameters) and scenario overrides (the
time step, the preferred speed). :func:`sweep` runs every configuration on the same antipodal
scenarios and returns, per configuration and ``n``, the per-scene complexity and whether the
episode completed (every agent arrived). :func:`distance_to_table_5_1` compares an SM
configuration with the baselines run on the same scenes: paired t over the scenes every one of
them completed, rescaled to the thesis' 200 scenes (``t * sqrt(200 / N)``), against the
complexity column of Table 5.1.

    >>> rows = sweep(literal_grid(), scenarios=40)  # doctest: +SKIP

``python -m studies.social_momentum.tuning [SCENES]`` runs the whole sweep (the 32 + 8 literal
configurations, ``sm-kr`` and the baselines; about 10 minutes on one core at 40 scenes) and
prints the ranking. Measured on 2026-12-16 with 40 scenes per n (t rescaled to 200 scenes,
SM-SF and SM-ORCA for n = 3..6; thesis -2.5 -0.6 / -8.0 -5.7 / -9.4 -5.4 / -11.6 -5.2; ORCA
with its noise held 1 s):

- ``ch4/lam0.6/max/all`` (now ``sm-thesis``): RMS 6.1, signs 4 of 8; t -3.5 +3.7 / -0.3 +1.1 /
  -6.0 +4.0 / -15.5 +2.3; SM complexity 1.67 / 1.66 / 1.68 / 1.94 (ORCA 1.60-1.85); collisions
  in 0-17 % of the episodes. ``default/lam0.8/max/all`` is as close (RMS 6.1, signs 6 of 8).
  No literal configuration is significantly below ORCA's complexity for n >= 4;
- the default ``sm`` (``default/lam0.3/max/reactive``): RMS 17.2, SM 1.89 / 2.40 / 2.47 / 2.74;
- the thesis' speeds and step (SM 1.2 m/s, SF 1.6 m/s, dt 0.2 s): RMS 8 at best, collisions
  in 17-60 % of the episodes; raw (unnormalised) E and L: RMS 10.5 at best;
- ``sm-kr`` (keep-right, not literal): RMS 5.2, signs 8 of 8, SM 1.58 / 1.58 / 1.60 / 1.61.
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from studies.social_momentum.protocol import SCENARIO, THESIS_TABLE_5_1, scenario_seed

__all__ = ["TUNING_SEED", "Configuration", "literal_grid", "lambda_grid", "baselines", "sweep",
           "distance_to_table_5_1", "rank", "main"]

#: The study seed of the tuning scenarios (the chapter-5 study uses 0 and 1).
TUNING_SEED = 10000
#: Chapter 4's action set (section 4.5: 31 straight segments over pi, 3 waypoints at dt 0.2 s).
CHAPTER_4_ACTIONS = {"n_headings": 31, "heading_span": 90.0, "n_speeds": 1, "horizon": 0.4}
#: The thesis' speeds and step: dt 0.2 s, SM 1.2 m/s (chapter 4), SF v0 1.6 m/s, v_max 1.7.
THESIS_DT = 0.2
THESIS_SM_SPEED = 1.2
THESIS_SF = {"desired_speed": 1.6, "v_max": 1.7}


class Configuration(NamedTuple):
    """A planner as swept: ``label``, registry ``planner``, ``params``, scenario ``overrides``."""

    label: str
    planner: str
    params: Mapping[str, Any]
    overrides: Mapping[str, Any]


def literal_grid() -> list[Configuration]:
    """Every literal SM (``unestablished="zero"``) over the choices the thesis leaves open:
    action set (defaults / chapter 4's), lambda (0.3 / the thesis' 0.6), normalisation
    (max / none), sign filter (R / all agents), speeds (1 m/s at dt 0.1 s / the thesis' 1.2 m/s
    at 0.2 s): 32 configurations."""
    out = []
    for actions, lam, normalise, agents, speeds in itertools.product(
            ("default", "ch4"), (0.3, 0.6), ("max", "none"), ("reactive", "all"),
            ("default", "thesis")):
        params: dict[str, Any] = {"lam": lam, "normalise": normalise, "momentum_agents": agents}
        if actions == "ch4":
            params.update(CHAPTER_4_ACTIONS)
        overrides: dict[str, Any] = {}
        if speeds == "thesis":
            params["speed"] = THESIS_SM_SPEED
            overrides["dt"] = THESIS_DT
        label = f"{actions}/lam{lam}/{normalise}/{agents}/{speeds}"
        out.append(Configuration(label, "sm", params, overrides))
    return out


def lambda_grid() -> list[Configuration]:
    """Around the best of :func:`literal_grid`: lambda 0.5-0.9, both action sets, max
    normalisation, sign filter over all agents, default speeds: 8 configurations."""
    out = []
    for lam in (0.5, 0.7, 0.8, 0.9):
        for actions in ("default", "ch4"):
            params: dict[str, Any] = {"lam": lam, "normalise": "max", "momentum_agents": "all"}
            if actions == "ch4":
                params.update(CHAPTER_4_ACTIONS)
            out.append(Configuration(f"{actions}/lam{lam}/max/all/default", "sm", params, {}))
    return out


def baselines(speeds: str = "default") -> list[Configuration]:
    """SF and ORCA with their defaults; ``speeds="thesis"``: dt 0.2 s and SF at 1.6 m/s."""
    if speeds == "thesis":
        return [Configuration("SF/thesis", "sf", dict(THESIS_SF), {"dt": THESIS_DT}),
                Configuration("ORCA/thesis", "orca", {}, {"dt": THESIS_DT})]
    return [Configuration("SF/default", "sf", {}, {}),
            Configuration("ORCA/default", "orca", {}, {})]


def _run_one(task: tuple[Configuration, int, list[int]]
             ) -> tuple[str, int, list[float], list[bool], list[int]]:
    from planners.metrics import topological_complexity
    from planners.scenarios import antipodal
    from planners.sim import simulate

    config, n, indices = task
    options = {k: v for k, v in SCENARIO.items() if k != "generator"}
    options.update(config.overrides)
    complexity, completed, collisions = [], [], []
    for s in indices:
        scenario = antipodal(n, seed=scenario_seed(TUNING_SEED, n, s), planner=config.planner,
                             params=dict(config.params), **options)
        episode = simulate(scenario)
        complexity.append(topological_complexity(episode.positions, episode.times))
        completed.append(bool(np.isfinite(episode.arrival_times).all()))
        collisions.append(int(episode.collisions.shape[0]))
    return config.label, n, complexity, completed, collisions


def sweep(configs: Sequence[Configuration], *, scenarios: int = 40,
          agents: Sequence[int] = (3, 4, 5, 6), workers: int = 1
          ) -> dict[str, dict[int, dict[str, list]]]:
    """Run every configuration on the tuning scenes ``s < scenarios`` for every ``n``.

    Returns:
        ``{label: {n: {"complexity": [S floats], "completed": [S bools], "collisions": [S
        ints]}}}`` (collisions: contact onsets per episode).
    """
    tasks = [(c, n, list(range(scenarios))) for c in configs for n in agents]
    if workers > 1:
        with multiprocessing.get_context().Pool(workers) as pool:
            results = pool.map(_run_one, tasks)
    else:
        results = [_run_one(t) for t in tasks]
    out: dict[str, dict[int, dict[str, list]]] = {}
    for label, n, complexity, completed, collisions in results:
        out.setdefault(label, {})[n] = {"complexity": complexity, "completed": completed,
                                        "collisions": collisions}
    return out


def distance_to_table_5_1(runs: Mapping[str, Mapping[int, Mapping[str, list]]], sm: str,
                          sf: str, orca: str) -> dict[str, Any]:
    """How close SM configuration ``sm`` comes to Table 5.1's complexity column.

    For each ``n`` and pair (SM-SF, SM-ORCA): the paired t over the scenes all three completed,
    rescaled to 200 scenes, and the thesis' t. ``rms`` is the root-mean-square difference of
    the rescaled t from the thesis' over the 8 cells; ``signs`` counts the cells whose sign
    agrees; ``means`` gives SM's, SF's and ORCA's mean complexity over those scenes.
    """
    from scipy import stats

    thesis = {(r["n"], r["pair"]): r["t"] for r in THESIS_TABLE_5_1 if r["metric"] == "complexity"}
    cells, diffs, signs = {}, [], 0
    for n in sorted(runs[sm]):
        c = {k: np.asarray(runs[k][n]["complexity"]) for k in (sm, sf, orca)}
        done = np.all([np.asarray(runs[k][n]["completed"]) for k in (sm, sf, orca)], axis=0)
        for other, pair in ((sf, "SM-SF"), (orca, "SM-ORCA")):
            a, b = c[sm][done], c[other][done]
            if done.sum() < 2 or np.all(a == b):
                t = 0.0
            else:
                t = float(stats.ttest_rel(a, b).statistic)
            scaled = t * math.sqrt(200.0 / max(done.sum(), 1))
            ref = thesis.get((n, pair), math.nan)
            cells[f"{pair} n={n}"] = {"t": t, "t_200": scaled, "thesis_t": ref,
                                      "scenes": int(done.sum())}
            diffs.append(scaled - ref)
            signs += int(np.sign(scaled) == np.sign(ref))
        cells[f"means n={n}"] = {k: float(c[k][done].mean()) if done.any() else math.nan
                                 for k in (sm, sf, orca)}
        cells[f"completion n={n}"] = {k: float(np.mean(runs[k][n]["completed"]))
                                      for k in (sm, sf, orca)}
    return {"rms": float(np.sqrt(np.mean(np.square(diffs)))), "signs": signs, "cells": cells}


def rank(runs: Mapping[str, Mapping[int, Mapping[str, list]]],
         configs: Sequence[Configuration]) -> list[tuple[str, dict[str, Any]]]:
    """Every SM configuration with its :func:`distance_to_table_5_1` against the baselines of
    its speeds (``SF/default``, ``ORCA/default`` or ``SF/thesis``, ``ORCA/thesis``), closest
    first."""
    out = []
    for config in configs:
        speeds = "thesis" if config.overrides.get("dt") == THESIS_DT else "default"
        out.append((config.label, distance_to_table_5_1(runs, config.label, f"SF/{speeds}",
                                                        f"ORCA/{speeds}")))
    return sorted(out, key=lambda item: item[1]["rms"])


def main(scenarios: int = 40) -> None:
    """Run the whole sweep on the tuning scenes and print the ranking."""
    configs = (literal_grid() + lambda_grid()
               + [Configuration("sm-kr/default", "sm-kr", {}, {})])
    runs = sweep(configs + baselines("default") + baselines("thesis"), scenarios=scenarios)
    for label, result in rank(runs, configs):
        cells = result["cells"]
        t = " ".join(f"{cells[f'{p} n={n}']['t_200']:+6.1f}" for n in (3, 4, 5, 6)
                     for p in ("SM-SF", "SM-ORCA"))
        means = " ".join(f"{cells[f'means n={n}'][label]:.2f}" for n in (3, 4, 5, 6))
        print(f"{label:36s} rms {result['rms']:5.2f} signs {result['signs']} t200 {t} | "
              f"SM {means}")


if __name__ == "__main__":
    import sys

    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
