"""The simulation loop: a two-phase step over all planners, recorded into an :class:`Episode`.

Phase one: every planner computes velocity commands for its agents from one read-only
:class:`~planners.snapshot.WorldSnapshot`. Phase two: all agents move by ``command * dt``.
No agent sees another's new state mid-step (as in RVO2's ``doStep``).

Arrived agents (within ``goal_tolerance`` of their goal) wait there until everyone has arrived
or the time limit is reached. Collisions (discs overlapping) are recorded, never hidden.
"""

from __future__ import annotations

import math
import time as _time
from typing import Callable

import numpy as np

from planners.episode import Episode
from planners.errors import SocnavError
from planners.policies import Planner
from planners.registry import get_planner
from planners.snapshot import WorldSnapshot
from planners.world import Scenario


class PlannerFailure(SocnavError):
    """A planner returned commands of the wrong shape or non-finite values."""


class Simulation:
    """Runs one :class:`Scenario`.

    Args:
        scenario: the validated scenario.
        rng: the only source of randomness; by default ``np.random.default_rng(scenario.seed)``.

    Attributes:
        planners: one planner instance per policy assignment of the scenario.
    """

    def __init__(self, scenario: Scenario, *, rng: np.random.Generator | None = None) -> None:
        self.scenario = scenario
        self.rng = rng if rng is not None else np.random.default_rng(scenario.seed)
        self.planners: list[Planner] = []
        for assignment in scenario.policies:
            cls = get_planner(assignment.planner)
            params = cls.validate_params(assignment.params)
            self.planners.append(cls(params, np.array(assignment.agents, dtype=int), scenario,
                                     self.rng))
        n = scenario.n
        capacity = int(math.ceil(scenario.time_limit / scenario.dt - 1e-9)) + 1
        self._times = np.zeros(capacity)
        self._positions = np.zeros((capacity, n, 2))
        self._velocities = np.zeros((capacity, n, 2))
        self._goals = np.zeros((capacity, n, 2))
        self._planner_seconds = np.zeros((capacity, len(self.planners)))
        self._positions[0] = scenario.starts
        self._goals[0] = scenario.goals
        self.step_index = 0
        self.arrival_times = np.full(n, np.nan)
        self.arrived = np.zeros(n, dtype=bool)
        self._collisions: list[tuple[int, int, int]] = []
        self._pending_changes = sorted(scenario.goal_changes, key=lambda change: change.time)
        self._contact_threshold = scenario.radii[:, None] + scenario.radii[None, :]
        self._upper = np.triu(np.ones((n, n), dtype=bool), 1)
        self._in_contact = self._contacts(scenario.starts)

    @property
    def time(self) -> float:
        """Seconds since the start."""
        return float(self._times[self.step_index])

    @property
    def done(self) -> bool:
        """Everyone has arrived, or the next step would pass the time limit."""
        return bool(self.arrived.all()) or self.step_index + 1 >= self._times.shape[0]

    def snapshot(self) -> WorldSnapshot:
        """The read-only world at the current step."""
        k = self.step_index
        s = self.scenario
        positions = self._positions[k]
        velocities = self._velocities[k]
        goals = self._goals[k]
        arrived = self.arrived.copy()
        for array in (positions, velocities, goals, arrived):
            array.setflags(write=False)
        return WorldSnapshot(time=self.time, dt=s.dt, positions=positions, velocities=velocities,
                             goals=goals, radii=s.radii, preferred_speeds=s.preferred_speeds,
                             arrived=arrived, workspace=s.workspace)

    def step(self, overrides: dict[int, np.ndarray] | None = None) -> WorldSnapshot:
        """Advance one step of ``dt`` seconds and return the new snapshot.

        Args:
            overrides: optional commanded velocities (m/s) that replace a planner's output for
                given agents (e.g. a teleoperated agent); they are applied in phase two.

        Raises:
            PlannerFailure: if a planner's output has the wrong shape or is not finite.
            SocnavError: if the run is already done.
        """
        if self.done:
            raise SocnavError("the simulation is done: every agent arrived or time ran out")
        snap = self.snapshot()
        k = self.step_index
        commands = np.zeros((self.scenario.n, 2))
        for p, planner in enumerate(self.planners):  # one call per planner group, not per agent
            started = _time.perf_counter()
            out = planner.compute(snap)
            self._planner_seconds[k + 1, p] = _time.perf_counter() - started
            if out.shape != (planner.agents.size, 2) or not np.all(np.isfinite(out)):
                raise PlannerFailure(f"planner {planner.name!r} returned {out.shape} commands "
                                     f"(expected ({planner.agents.size}, 2), finite) at t={snap.time:.2f}s")
            commands[planner.agents] = out
        if overrides:
            for agent, velocity in overrides.items():
                commands[agent] = velocity
        commands[self.arrived] = 0.0
        dt = self.scenario.dt
        positions = snap.positions + commands * dt
        self._positions[k + 1] = positions
        self._velocities[k + 1] = commands
        self._times[k + 1] = (k + 1) * dt
        self.step_index = k + 1
        goals = snap.goals.copy()
        self._apply_goal_changes(goals)
        self._goals[k + 1] = goals
        self._update_arrivals(positions, goals)
        self._record_collisions(positions)
        return self.snapshot()

    def run(self, *, progress: Callable[[float], None] | None = None) -> Episode:
        """Step until done and return the episode.

        Args:
            progress: called after each step with the fraction of the time limit elapsed.
        """
        while not self.done:
            self.step()
            if progress is not None:
                progress(self.time / self.scenario.time_limit)
        return self.episode()

    def episode(self) -> Episode:
        """The record so far (copies)."""
        end = self.step_index + 1
        collisions = np.array(self._collisions, dtype=np.int64).reshape(-1, 3)
        return Episode(scenario=self.scenario, times=self._times[:end].copy(),
                       positions=self._positions[:end].copy(),
                       velocities=self._velocities[:end].copy(), goals=self._goals[:end].copy(),
                       arrival_times=self.arrival_times.copy(), collisions=collisions,
                       planner_seconds=self._planner_seconds[:end].copy(),
                       planner_names=tuple(p.name for p in self.planners))

    def _apply_goal_changes(self, goals: np.ndarray) -> None:
        now = self.time + 1e-9
        while self._pending_changes and self._pending_changes[0].time <= now:
            change = self._pending_changes.pop(0)
            goals[change.agent] = change.goal
            self.arrived[change.agent] = False
            self.arrival_times[change.agent] = np.nan

    def _update_arrivals(self, positions: np.ndarray, goals: np.ndarray) -> None:
        offsets = goals - positions
        reached = np.hypot(offsets[:, 0], offsets[:, 1]) <= self.scenario.goal_tolerance
        newly = reached & ~self.arrived
        self.arrival_times[newly] = self.time
        self.arrived |= reached

    def _contacts(self, positions: np.ndarray) -> np.ndarray:
        """``(n, n)`` bool, upper triangle: pairs whose discs overlap."""
        diff = positions[:, None, :] - positions[None, :, :]
        distance = np.hypot(diff[..., 0], diff[..., 1])
        return (distance < self._contact_threshold) & self._upper

    def _record_collisions(self, positions: np.ndarray) -> None:
        contact = self._contacts(positions)
        onset = contact & ~self._in_contact
        if onset.any():
            for i, j in np.argwhere(onset).tolist():
                self._collisions.append((self.step_index, i, j))
        self._in_contact = contact


def simulate(scenario: Scenario, *, rng: np.random.Generator | None = None) -> Episode:
    """Run ``scenario`` to the end and return its :class:`Episode`."""
    return Simulation(scenario, rng=rng).run()
