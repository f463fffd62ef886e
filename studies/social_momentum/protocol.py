"""The protocol of the section 5.3.1 study: planners, scenario settings, measures, thesis values.

Constants only (and :func:`scenario_seed`, the one rule that maps a study seed to scenarios):
every other module of the study reads them from here.
"""

from __future__ import annotations

import json
from typing import Any, NamedTuple

import numpy as np

from planners.errors import SocnavError
from planners.social_metrics import CROWD_METRICS

__all__ = ["PLANNERS", "DEFAULT_PLANNERS", "PlannerSpec", "parse_planner_spec", "TESTED_METRICS",
           "PATH_IRREGULARITY_READINGS", "THESIS_COLUMN", "POPULATION",
           "SENSITIVITY_HORIZONS", "SENSITIVITY_NOISE", "SENSITIVITY_SCENARIOS",
           "QUICK_SCENARIOS", "ALPHA", "THESIS_LOWER_BOUND", "THESIS_TABLE_5_1",
           "THESIS_SCENARIOS", "THESIS_AGENTS", "SCENARIO", "METRICS", "FIELDS", "EXTRA_METRICS",
           "DESCRIPTIONS", "COMMUNITY_FIELDS", "COMMUNITY_REPORTED", "StudyError",
           "scenario_seed"]

#: Study labels of the planners and their registry names (a bare label maps through this).
PLANNERS: dict[str, str] = {"SM": "sm", "SM-KR": "sm-kr", "SM-THESIS": "sm-thesis", "SF": "sf",
                            "ORCA": "orca"}
#: The thesis' three planners, as ``--planner`` specs: the study's default.
DEFAULT_PLANNERS = ("SM=sm", "SF=sf", "ORCA=orca")


class PlannerSpec(NamedTuple):
    """A planner of the study: its ``label``, registry ``name`` and parameters (as given)."""

    label: str
    name: str
    params: dict[str, Any]


def _value(text: str) -> Any:
    """``"0.6"`` -> 0.6, ``"31"`` -> 31, ``"true"`` -> True, anything else stays a string."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_planner_spec(text: str) -> PlannerSpec:
    """``"LABEL=NAME[:key=value,...]"`` (or a bare label such as ``"SM"``) -> a spec.

    Values are JSON scalars where they parse as one (``0.6``, ``31``, ``true``), else strings.

        >>> parse_planner_spec("SMT=sm:n_headings=31,lam=0.6")
        PlannerSpec(label='SMT', name='sm', params={'n_headings': 31, 'lam': 0.6})

    Raises:
        StudyError: for an empty label or name, or a parameter without ``=``.
    """
    text = str(text).strip()
    if "=" not in text.split(":", 1)[0]:
        label, rest = text, ""
        name = PLANNERS.get(label, label.lower())
        if ":" in label:
            raise StudyError(f"planner {text!r}: parameters need LABEL=NAME:key=value")
    else:
        label, rest = text.split("=", 1)
        name, _, rest = rest.partition(":")
    label, name = label.strip(), name.strip()
    if not label or not name:
        raise StudyError(f"planner {text!r}: expected LABEL=NAME[:key=value,...]")
    params: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise StudyError(f"planner {text!r}: parameter {item!r} is not key=value")
        params[key.strip()] = _value(value.strip())
    return PlannerSpec(label, name, params)


#: Scenarios per size in quick mode.
QUICK_SCENARIOS = 10
#: Significance level of the figures' markers.
ALPHA = 0.05
#: The thesis' Lower Bound for every n (section 5.3.1.3): log2(3).
THESIS_LOWER_BOUND = 1.5850
#: The thesis' design: scenarios per size and numbers of agents.
THESIS_SCENARIOS = 200
THESIS_AGENTS = (3, 4, 5, 6)
#: Table 5.1 of the thesis: paired t-tests of SM against SF and ORCA, N = 200 scenarios.
#: ``p_below`` marks the entries printed as "< 0.001" (``p`` then holds 0.001).
THESIS_TABLE_5_1: list[dict[str, Any]] = [
    {"n": n, "pair": pair, "metric": metric, "t": t, "p": p, "p_below": below}
    for n, pair, ct, cp, cb, it, ip, ib in (
        (3, "SM-SF", -2.497, 0.013, False, -26.397, 0.001, True),
        (3, "SM-ORCA", -0.593, 0.553, False, 9.197, 0.001, True),
        (4, "SM-SF", -7.963, 0.001, True, -34.514, 0.001, True),
        (4, "SM-ORCA", -5.740, 0.001, True, 17.336, 0.001, True),
        (5, "SM-SF", -9.424, 0.001, True, -41.400, 0.001, True),
        (5, "SM-ORCA", -5.395, 0.001, True, 7.934, 0.001, True),
        (6, "SM-SF", -11.561, 0.001, True, -51.430, 0.001, True),
        (6, "SM-ORCA", -5.250, 0.001, True, 0.152, 0.879, False),
    )
    for metric, t, p, below in (("complexity", ct, cp, cb), ("path_irregularity", it, ip, ib))
]
#: Scenario generator settings (section 5.3.1.1), passed to ``planners.scenarios.antipodal``;
#: lengths in m, speeds in m/s, times in s.
SCENARIO = {"generator": "antipodal", "diameter": 5.0, "agent_diameter": 0.6,
            "preferred_speed": 1.0, "dt": 0.1, "time_limit": 30.0}
#: The thesis' two measures (Table 5.1): complexity index and path irregularity (rad/m).
METRICS = ("complexity", "path_irregularity")
#: The three readings of path irregularity (:data:`planners.metrics.PATH_IRREGULARITY_READINGS`)
#: by the study's field: ``path_irregularity`` is the divergence variation.
PATH_IRREGULARITY_READINGS = {"path_irregularity": "divergence_variation",
                              "turning_rate": "excess_turning",
                              "mean_divergence": "mean_divergence"}
#: The measures every pair of planners is tested on: complexity and the three readings.
TESTED_METRICS = ("complexity", "path_irregularity", "turning_rate", "mean_divergence")
#: The Table 5.1 column each tested measure is compared with.
THESIS_COLUMN = {"complexity": "complexity", "path_irregularity": "path_irregularity",
                 "turning_rate": "path_irregularity", "mean_divergence": "path_irregularity"}
#: The community's metric set (Francis et al. 2023) of every episode, each agent scored as the
#: robot among the others and averaged over agents
#: (:func:`planners.social_metrics.crowd_navigation_metrics`): fields ``community_<metric>``.
COMMUNITY_FIELDS = tuple(f"community_{name}" for name in CROWD_METRICS)
#: The community metrics in the printed report's table, with their units (all are in
#: ``results.json``).
COMMUNITY_REPORTED = (("agent_success", "1"), ("agent_spl", "1"), ("failure_to_progress", "1"),
                      ("stalled_time", "s"), ("time", "s"), ("path_length", "m"),
                      ("velocity_avg", "m/s"), ("acceleration_avg", "m/s^2"),
                      ("jerk_avg", "m/s^3"), ("personal_space_violation", "1"),
                      ("minimum_distance_to_person", "m"), ("minimum_time_to_collision", "s"))
#: Per-episode numbers sent back by the workers, in this order (columns of the sample arrays).
FIELDS = ("complexity", "path_irregularity", "turning_rate", "collisions", "arrivals", "success",
          "experiment_time", "path_efficiency", "average_acceleration", "energy",
          "minimum_clearance", "mean_time_to_goal", "mean_divergence") + COMMUNITY_FIELDS
#: Means reported under ``"metrics"`` (besides the two measures of the thesis).
EXTRA_METRICS = ("turning_rate", "mean_divergence", "path_efficiency", "average_acceleration",
                 "energy", "minimum_clearance", "mean_time_to_goal",
                 "experiment_time") + COMMUNITY_FIELDS
#: The population every mean and test is computed over, per ``n``.
POPULATION = ("the scenes in which every planner of the study completed (all agents arrived "
              "before the time limit)")
#: The ORCA sensitivity sweep: time horizons (s) x preferred-velocity noise (m/s).
SENSITIVITY_HORIZONS = (0.5, 1.0, 2.0, 5.0)
SENSITIVITY_NOISE = (0.0, 0.2, 0.5)
#: Scenes per ``n`` of the sensitivity sweep (fewer than the study's: 12 ORCA runs per scene).
SENSITIVITY_SCENARIOS = 25
#: How the study computes what it reports, written into ``results.json`` under ``"config"``.
DESCRIPTIONS = {
    "scenario_seed": "numpy.random.SeedSequence([seed, n, s]).generate_state(1)[0]",
    "braid_projection": "global x-t plane (angle 0)",
    "ttest": "scipy.stats.ttest_rel, paired over the scenes every planner completed, "
             "dof = N - 1 (t = 0, p = 1 when every paired difference is exactly 0, where "
             "scipy gives NaN)",
    "wilcoxon": "scipy.stats.wilcoxon (two-sided, zero differences dropped; p = 1 when "
                "every difference is 0) over the same scenes",
    "effect_size": "Cohen's d_z: mean paired difference / its sample sd (ddof = 1)",
    "population": POPULATION,
    "figure_error_bars": "95% confidence interval of the mean (t distribution)",
    "community_metrics": "Francis et al. 2023's metric set per agent (the agent as the robot, "
                         "the others as people), averaged over the episode's agents, then over "
                         "the common scenes; agent_success and agent_spl are additions that "
                         "ignore wall contact, since the antipodal starts and goals lie on the "
                         "workspace circle",
}


class StudyError(SocnavError, ValueError):
    """A study that cannot run as asked (an unregistered planner, a bad size, ...)."""


def scenario_seed(seed: int, n: int, index: int) -> int:
    """The seed of scenario ``index`` with ``n`` agents in a study seeded ``seed``.

    Deterministic and collision-free in practice (``numpy.random.SeedSequence``); the same for
    every planner, so all planners meet the same scenario. Returns an int in ``[0, 2**32)``.
    """
    state = np.random.SeedSequence([int(seed), int(n), int(index)]).generate_state(1)
    return int(state[0])
