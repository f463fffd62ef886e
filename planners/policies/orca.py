"""ORCA through the real RVO2 library (the ``pyrvo`` binding).

One ``RVOSimulator`` holds *every* agent of the scenario. Each step it is loaded with the
snapshot's positions and velocities of all agents; agents this planner drives get a preferred
velocity straight to their goal (RVO2 knows nothing of goals, as in its examples), the others a
preferred velocity equal to their current velocity, so RVO2 sees them where they really are and
how they really move. After RVO2's ``do_step`` only the new velocities of our agents are read;
positions are integrated by :class:`planners.sim.Simulation`.

RVO2 assumes every neighbour shares the avoidance effort (reciprocity); in a mixed population
that assumption is wrong for non-ORCA agents, exactly as in the thesis' comparisons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.registry import register
from planners.policies.base import Planner, param
from planners.snapshot import WorldSnapshot, preferred_velocities
from planners.world import Scenario


@dataclass(frozen=True)
class OrcaParams:
    """Parameters of RVO2's ``RVOSimulator`` agents (names as in RVO2's ``addAgent``)."""

    neighbor_dist: float = param(5.0, "metres within which other agents are considered", low=0.0)
    max_neighbors: int = param(10, "how many neighbours are considered at most", low=1, high=1000)
    time_horizon: float = param(2.0, "seconds over which velocities are made collision-free",
                                low=1e-3)
    time_horizon_obst: float = param(2.0, "seconds, the same for static obstacles", low=1e-3)
    max_speed_factor: float = param(1.3, "max speed as a multiple of the preferred speed", low=1.0,
                                    high=5.0)
    radius_margin: float = param(0.02, "metres added to each radius inside RVO2 (safety)",
                                 low=0.0, high=1.0)


@register
class Orca(Planner):
    """Optimal Reciprocal Collision Avoidance (van den Berg et al. 2011) via RVO2."""

    name = "orca"
    summary = "ORCA: reciprocal velocity obstacles, the real RVO2 library (pyrvo)"
    Params = OrcaParams

    def __init__(self, params: OrcaParams, agents: np.ndarray, scenario: Scenario,
                 rng: np.random.Generator) -> None:
        super().__init__(params, agents, scenario, rng)
        import pyrvo  # a required dependency, imported here to keep `import planners` light

        p = params
        self._sim = pyrvo.RVOSimulator(scenario.dt, p.neighbor_dist, p.max_neighbors,
                                       p.time_horizon, p.time_horizon_obst,
                                       float(np.max(scenario.radii)), 1.0)
        for i in range(scenario.n):
            x, y = scenario.starts[i]
            index = self._sim.add_agent((float(x), float(y)))
            self._sim.set_agent_radius(index, float(scenario.radii[i] + p.radius_margin))
            self._sim.set_agent_max_speed(index,
                                          float(scenario.preferred_speeds[i] * p.max_speed_factor))
        self._others = np.setdiff1d(np.arange(scenario.n), self.agents)

    def compute(self, snapshot: WorldSnapshot) -> np.ndarray:
        sim = self._sim
        sim.set_time_step(snapshot.dt)
        positions = snapshot.positions.tolist()
        velocities = snapshot.velocities.tolist()
        for i in range(snapshot.n):  # RVO2's API takes one agent per call
            sim.set_agent_position(i, positions[i])
            sim.set_agent_velocity(i, velocities[i])
        preferred = preferred_velocities(snapshot, self.agents).tolist()
        for i, v in zip(self.agents.tolist(), preferred):
            sim.set_agent_pref_velocity(i, v)
        for i in self._others.tolist():
            sim.set_agent_pref_velocity(i, velocities[i])
        sim.do_step()
        out = np.empty((self.agents.size, 2))
        for row, i in enumerate(self.agents.tolist()):
            v = sim.get_agent_velocity(i)
            out[row, 0] = v.x
            out[row, 1] = v.y
        return out
