"""A conformance check every registered planner passes (after Gymnasium's ``check_env``).

:func:`check_planner` runs a planner on short seeded episodes and checks what the simulation
and the rest of the tool rely on:

* determinism: the same scenario and seed give the same episode, sample for sample;
* bounds: no NaN or infinity in positions or velocities; no speed above the planner's
  ``speed_limit`` (the preferred speed unless the planner declares its own cap, plus
  ``speed_tolerance``); every position inside the workspace;
* parameters: described (name, default, documentation), the defaults validate, an unknown
  parameter and a wrong type are refused with :class:`~planners.errors.InvalidScenario`;
* the episode survives save and load unchanged.

It raises :class:`PlannerNonConformance` naming the first broken promise, so a new planner's
author learns what to fix, and returns a short report otherwise.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from planners.episode import Episode
from planners.errors import InvalidScenario, SocnavError
from planners.registry import get_planner
from planners.scenarios import antipodal, random_crossing
from planners.sim import simulate

__all__ = ["PlannerNonConformance", "check_planner"]


class PlannerNonConformance(SocnavError, AssertionError):
    """A planner broke one of the promises :func:`check_planner` checks (the message says which)."""


def _fail(name: str, what: str) -> None:
    raise PlannerNonConformance(f"planner {name!r}: {what}")


def _check_params(name: str) -> int:
    """The parameters are described, their defaults valid, bad ones refused; their count."""
    cls = get_planner(name)
    described = cls.describe()
    fields = {f.name: f for f in dataclasses.fields(cls.Params)}
    if {p["name"] for p in described["params"]} != set(fields):
        _fail(name, "describe() does not list exactly its Params fields")
    for param in described["params"]:
        if not param["doc"]:
            _fail(name, f"parameter {param['name']!r} has no documentation")
    cls.validate_params({p["name"]: p["default"] for p in described["params"]})
    for bad in ({"no_such_parameter": 1}, *({key: object()} for key in list(fields)[:1])):
        try:
            cls.validate_params(bad)
        except InvalidScenario:
            continue
        _fail(name, f"validate_params accepted {bad!r}")
    return len(fields)


def _check_episode(name: str, episode: Episode, scenario: Any, speed_tolerance: float) -> None:
    if not (np.isfinite(episode.positions).all() and np.isfinite(episode.velocities).all()):
        _fail(name, "a position or velocity is not finite")
    cls = get_planner(name)
    params = cls.validate_params(dict(scenario.policies[0].params))
    speeds = np.linalg.norm(episode.velocities, axis=-1)
    limit = cls.speed_limit(params, np.asarray(scenario.preferred_speeds, float))
    limit = limit * (1.0 + speed_tolerance)
    if (speeds > limit[None, :] + 1e-9).any():
        worst = float((speeds - limit[None, :]).max())
        _fail(name, f"an agent moved {worst:.3g} m/s faster than its speed_limit allows")
    inside = scenario.workspace.contains(episode.positions.reshape(-1, 2))
    if not np.all(inside):
        _fail(name, "an agent left the workspace")


def check_planner(name: str, *, agents: int = 3, seeds: tuple[int, ...] = (0, 1),
                  time_limit: float = 4.0, speed_tolerance: float = 0.01) -> dict[str, Any]:
    """Check the registered planner ``name`` (see the module docstring).

    Args:
        name: a registered planner name (:func:`planners.registry.available`).
        agents: agents in each scenario, every one driven by ``name``.
        seeds: scenario seeds; each is run on an antipodal and a random-crossing scene.
        time_limit: seconds of each episode (short: the check is about promises, not success).
        speed_tolerance: the fraction above the preferred speed a command may reach.

    Returns:
        ``{"planner", "params", "episodes", "steps"}``: what was checked.

    Raises:
        PlannerNonConformance: the first promise broken, in words.
        UnknownPlanner: ``name`` is not registered.
    """
    params = _check_params(name)
    episodes = steps = 0
    for seed in seeds:
        for generator in (antipodal, random_crossing):
            scenario = generator(agents, seed=seed, planner=name, time_limit=time_limit)
            first, second = simulate(scenario), simulate(scenario)
            if not first.same_run(second):
                _fail(name, f"two runs of {generator.__name__} seed {seed} differ")
            _check_episode(name, first, scenario, speed_tolerance)
            with tempfile.TemporaryDirectory() as scratch:
                back = Episode.load(first.save(Path(scratch) / "episode.npz"))
            if not back.same_run(first):
                _fail(name, "an episode changed through save and load")
            episodes += 1
            steps += int(first.times.size) - 1
    if episodes == 0 or not math.isfinite(steps):
        _fail(name, "no episode was run")
    return {"planner": name, "params": params, "episodes": episodes, "steps": steps}
