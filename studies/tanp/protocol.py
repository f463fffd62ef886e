"""Protocols of the chapter-7 studies: constants, the thesis' numbers, seeds, scene generators.

Three studies (thesis section 7.2):

- **Table 7.1** (:func:`httg_scene`): HTTG generating every topology of random challenging
  scenes of 2-5 agents in a circle of radius 2.5 m, agents of radius 0.3 m. The thesis'
  scenes are "challenging multi-agent encounters" without further detail; here starts are
  uniform on the circle, redrawn until every two neighbouring starts are at least ``pi / n``
  apart in angle (so every pair's straight paths cross inside the circle), goals are the
  antipodal points, starts and goals perturbed by N(0, 0.15 m) as the kernel's
  :func:`planners.scenarios.random_crossing`, speeds N(1, 0.1) m/s clipped at 0.3 m/s.
- **Table 7.2** (:func:`chomp_problem`): 500 two-agent problems (5 m circle): starts uniform on
  the circumference, goals on the opposing side (antipodal), speeds "normally distributed
  between 0.3 m/s and 1.5 m/s" (here N(0.9, 0.3) truncated to [0.3, 1.5] by redrawing: the
  thesis gives the range, not the mean and sd), a passing side drawn uniformly.
- **Figure 7.6** (:func:`tanp_scenario`): TANP against ORCA on the same 200
  :func:`planners.scenarios.random_crossing` scenes (5 m circle, 0.6 m agents) for 2, 3 and 4
  agents under three conditions: ``homogeneous`` (all agents run the planner),
  ``straight`` (agent 0 runs it, the others walk straight to their goals without avoiding
  anyone) and ``intent`` (as ``straight``, but each other agent changes its destination twice:
  at times drawn from U(1, 3) s and U(3, 5) s its goal moves to a point of the circumference
  45-90 degrees, either way, from its current goal).

Evaluation seeds derive from the study seed (default :data:`EVAL_SEED`) by
:func:`scenario_seed`; every parameter chosen without a published value was chosen on scenes of
:data:`TUNING_SEED`, never on evaluation scenes.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from planners.errors import SocnavError

#: The default study seed of every evaluation run.
EVAL_SEED = 0
#: The study seed of the scenes parameters were chosen on (never evaluated).
TUNING_SEED = 10_000

#: Workspace radius (m) and agent radius (m) of every chapter-7 study.
WORKSPACE_RADIUS = 2.5
AGENT_RADIUS = 0.3

#: Table 7.1: numbers of agents, scenes per number, and the thesis' success rates (%). The
#: thesis' table lists 6 outcomes for 3 agents although its text gives 2^(n choose 2) = 8;
#: we generate all 8.
HTTG_AGENTS = (2, 3, 4, 5)
HTTG_SCENARIOS = 100
HTTG_QUICK_SCENARIOS = 3
THESIS_TABLE_7_1 = {2: {"outcomes": 2, "success": 100.0}, 3: {"outcomes": 6, "success": 99.75},
                    4: {"outcomes": 64, "success": 89.70}, 5: {"outcomes": 1024, "success": 65.48}}

#: Table 7.2: problems, and the thesis' numbers (MATLAB, 2015 MacBook Pro).
CHOMP_PROBLEMS = 500
CHOMP_QUICK_PROBLEMS = 12
SPEED_RANGE = (0.3, 1.5)
SPEED_MEAN_SD = (0.9, 0.3)
THESIS_TABLE_7_2 = {"CHOMP": {"success": 78.80, "iterations": 80.3325, "seconds": 0.1291},
                    "HTTG": {"success": 98.40, "iterations": 86.8862, "seconds": 0.0048}}

#: Figure 7.6: numbers of agents, conditions, scenarios per number of agents.
TANP_AGENTS = (2, 3, 4)
CONDITIONS = ("homogeneous", "straight", "intent")
TANP_SCENARIOS = 200
TANP_QUICK_SCENARIOS = 3
TANP_TIME_LIMIT = 30.0
#: The measures of Fig. 7.6 (a-d), their units, and the direction that is better.
TANP_METRICS = ("experiment_time", "safety", "path_efficiency", "acceleration")
TANP_UNITS = {"experiment_time": "s", "safety": "m", "path_efficiency": "",
              "acceleration": "m/s^2"}
#: What the thesis reports qualitatively (section 7.2.3), for the printed comparison.
THESIS_FIG_7_6 = {
    "experiment_time": "TANP faster than ORCA for almost all configurations",
    "safety": "TANP keeps a consistently high clearance under the homogeneous condition; ORCA "
              "stably safe across all conditions",
    "path_efficiency": "TANP lower than ORCA under the homogeneous condition; ORCA's advantage "
                       "fades under the heterogeneous conditions",
    "acceleration": "TANP higher than ORCA (the price of adapting)",
}
#: The planners of Fig. 7.6 and their parameters. ORCA is "tuned similarly to ensure a fair
#: comparison": its speed capped at the preferred speed (TANP moves at exactly its preferred
#: speed), no clearance margin beyond the true radii (TANP plans with the true radii), and its
#: time horizon 3 s (TANP's prediction horizon before its rollouts ran to the destinations).
TANP_PARAMS: dict[str, Any] = {}
#: The named variant shown beside the thesis-literal TANP: this project's two additions, the
#: goal direction as the heading and agents waiting at their goals not reactive.
TANP_ADDITIONS: dict[str, Any] = {"heading": "goal", "ignore_arrived": True}
ORCA_PARAMS: dict[str, Any] = {"max_speed_factor": 1.0, "radius_margin": 0.0,
                               "time_horizon": 3.0}


#: Seconds of simulated time after which an HTTG rollout stops (600 steps of 0.1 s, ours).
HTTG_TIME_CAP = 60.0


def httg_variants(dt: float | None = None) -> dict[str, "object"]:
    """The HTTG policies the tables report: ``"HTTG"`` (the kernel's defaults: eqs. 7.11-7.13
    with the settling reading, :class:`planners.httg.HTTGParams`) and ``"HTTG-always-on"``
    (the earlier reading: every vortex on inside ``R_c``, arrived agents still vortices).

    Args:
        dt: the integration step, seconds (default the kernel's 0.1 s); ``max_steps`` follows
            so that the cap stays :data:`HTTG_TIME_CAP` seconds.
    """
    from dataclasses import replace

    from planners.httg import HTTGParams

    variants = {"HTTG": HTTGParams(),
                "HTTG-always-on": HTTGParams(passed_pairs_off=False, arrived_inert=False)}
    if dt is None:
        return variants
    steps = int(math.ceil(HTTG_TIME_CAP / dt - 1e-9))
    return {label: replace(v, dt=float(dt), max_steps=steps) for label, v in variants.items()}


def chomp_variants() -> dict[str, "object"]:
    """The CHOMP rows of Table 7.2: ``"CHOMP"`` as the thesis ran it (the exact winding, whose
    gradient is zero) and the named variant ``"CHOMP-surrogate"`` (the sum-of-sines winding
    with a gradient) at ``lambda_top`` 100, 300, 1000 (the default) and 3000."""
    from planners.chomp import ChompParams

    out = {"CHOMP": ChompParams()}
    for weight in CHOMP_LAMBDA_TOP_SWEEP:
        out[f"CHOMP-surrogate l={weight:g}"] = ChompParams(topology="surrogate",
                                                           lambda_top=weight)
    return out


#: The ``lambda_top`` values of the surrogate sweep of Table 7.2.
CHOMP_LAMBDA_TOP_SWEEP = (100.0, 300.0, 1000.0, 3000.0)


class StudyError(SocnavError):
    """Bad arguments of a chapter-7 study."""


_STUDY_CODES = {"httg": 71, "chomp": 72, "tanp": 76}


def scenario_seed(seed: int, study: str, n: int, index: int) -> int:
    """The seed of scene ``index`` with ``n`` agents of ``study`` (``"httg"``, ``"chomp"``,
    ``"tanp"``) in a run seeded ``seed``: independent streams, the same for every planner."""
    sequence = np.random.SeedSequence([int(seed), _STUDY_CODES[study], int(n), int(index)])
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def _clamp(points: np.ndarray, radius: float) -> np.ndarray:
    distance = np.hypot(points[:, 0], points[:, 1])
    scale = np.minimum(1.0, radius / np.maximum(distance, 1e-12))
    return points * scale[:, None]


def httg_scene(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A challenging scene of Table 7.1: ``(starts (n, 2), goals (n, 2), speeds (n,))``, m and
    m/s (see the module docstring)."""
    rng = np.random.default_rng(seed)
    gap_min = math.pi / n
    for _ in range(100_000):
        angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        gaps = np.diff(np.r_[angles, angles[0] + 2.0 * math.pi])
        if gaps.min() >= gap_min:
            break
    rim = WORKSPACE_RADIUS * np.column_stack([np.cos(angles), np.sin(angles)])
    starts = _clamp(rim + rng.normal(0.0, 0.15, (n, 2)), WORKSPACE_RADIUS)
    goals = _clamp(-rim + rng.normal(0.0, 0.15, (n, 2)), WORKSPACE_RADIUS)
    speeds = np.maximum(rng.normal(1.0, 0.1, n), 0.3)
    return starts, goals, speeds


def chomp_problem(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """A problem of Table 7.2: ``(starts (2, 2), goals (2, 2), speeds (2,), side)``; ``side``
    is the desired sign of the winding (``+1`` counter-clockwise)."""
    rng = np.random.default_rng(seed)
    while True:
        angles = rng.uniform(0.0, 2.0 * math.pi, 2)
        starts = WORKSPACE_RADIUS * np.column_stack([np.cos(angles), np.sin(angles)])
        if np.linalg.norm(starts[0] - starts[1]) >= 2 * AGENT_RADIUS:
            break
    speeds = np.empty(2)
    low, high = SPEED_RANGE
    for i in range(2):
        while True:
            value = rng.normal(*SPEED_MEAN_SD)
            if low <= value <= high:
                speeds[i] = value
                break
    side = int(rng.choice((-1, 1)))
    return starts, -starts, speeds, side


def tanp_scenario(n: int, seed: int, condition: str, planner: str,
                  params: Mapping[str, Any] | None = None):
    """The scene of Fig. 7.6 with ``n`` agents under ``condition``, driven by ``planner``.

    The same ``seed`` gives the same starts, goals, speeds and goal changes for every planner.
    """
    from planners.scenarios import random_crossing
    from planners.world import GoalChange, PolicyAssignment, Scenario

    if condition not in CONDITIONS:
        raise StudyError(f"unknown condition {condition!r} (expected one of {CONDITIONS})")
    params = dict(params or {})
    if condition == "homogeneous":
        policies = (PolicyAssignment(planner, tuple(range(n)), params),)
    else:
        policies = (PolicyAssignment(planner, (0,), params),)
        if n > 1:
            policies += (PolicyAssignment("straight", tuple(range(1, n)), {}),)
    base = random_crossing(n, seed=seed, policies=policies, diameter=2 * WORKSPACE_RADIUS,
                           agent_diameter=2 * AGENT_RADIUS, time_limit=TANP_TIME_LIMIT)
    if condition != "intent" or n < 2:
        return base
    rng = np.random.default_rng([seed, 7])
    changes = []
    for agent in range(1, n):
        goal = base.goals[agent]
        angle = math.atan2(goal[1], goal[0])
        for low, high in ((1.0, 3.0), (3.0, 5.0)):
            angle += rng.choice((-1.0, 1.0)) * rng.uniform(math.pi / 4, math.pi / 2)
            point = (WORKSPACE_RADIUS * math.cos(angle), WORKSPACE_RADIUS * math.sin(angle))
            changes.append(GoalChange(agent, float(rng.uniform(low, high)), point))
    fields = {name: getattr(base, name) for name in base.__dataclass_fields__}
    return Scenario(**{**fields, "goal_changes": tuple(changes), "name": "random_crossing_intent"})
