"""Mixed populations: each planner drives its own agents and reacts to everyone else."""

from __future__ import annotations

import numpy as np
import pytest

from planners.scenarios import antipodal
from planners.sim import Simulation, simulate
from planners.world import PolicyAssignment


def _mixed(first: str, rest: str, seed: int):
    policies = (PolicyAssignment(first, (0,)), PolicyAssignment(rest, (1, 2, 3)))
    return antipodal(4, seed=seed, policies=policies)


@pytest.mark.parametrize("first, rest", [("sm", "sf"), ("orca", "sf"), ("sm", "straight")])
def test_mixed_population_runs_to_completion(first, rest):
    for seed in (0, 1):
        scenario = _mixed(first, rest, seed)
        sim = Simulation(scenario)
        assert [p.name for p in sim.planners] == [first, rest]
        assert [p.agents.tolist() for p in sim.planners] == [[0], [1, 2, 3]]
        episode = sim.run()
        assert episode.planner_names == (first, rest)
        # both groups were asked for commands every step
        assert np.all(episode.planner_seconds[1:] > 0)
        assert np.all(np.isfinite(episode.arrival_times)), (first, rest, seed,
                                                            episode.arrival_times)
        hits = episode.collisions
        if rest == "straight":  # the straight walkers ignore each other; agent 0 avoids them
            hits = hits[(hits[:, 1] == 0) | (hits[:, 2] == 0)]
        assert hits.shape[0] == 0, (first, rest, seed, episode.collisions)


def test_sm_agent_avoids_non_reactive_straight_walkers():
    # the straight walkers meet at the centre; only the SM agent can avoid them
    for seed in range(4):
        episode = simulate(_mixed("sm", "straight", seed))
        hits = episode.collisions
        assert not np.any(hits[:, 1:] == 0), (seed, hits)  # agent 0 never touches anyone


def test_sf_agents_react_to_an_agent_of_another_planner():
    # the same SF agents, with agent 0 straight vs. SF: agent 0's motion changes theirs
    base = simulate(_mixed("straight", "sf", 3))
    other = simulate(_mixed("sm", "sf", 3))
    k = min(base.times.size, other.times.size)
    assert not np.allclose(base.positions[:k, 1:], other.positions[:k, 1:])


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_orca_homogeneous_antipodal_is_collision_free(n):
    for seed in range(3):
        episode = simulate(antipodal(n, seed=seed, planner="orca"))
        assert episode.collisions.shape[0] == 0, (n, seed, episode.collisions)
