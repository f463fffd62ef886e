"""ORCA through the real RVO2 library."""

import numpy as np
import pytest

from planners.policies import get_planner
from planners.scenarios import antipodal, hallway
from planners.sim import simulate
from planners.world import PolicyAssignment


def test_it_is_the_rvo2_binding():
    import pyrvo

    planner = get_planner("orca")
    scenario = antipodal(3, seed=0, planner="orca")
    instance = planner(planner.validate_params({}), np.arange(3), scenario, np.random.default_rng(0))
    assert isinstance(instance._sim, pyrvo.RVOSimulator)
    assert instance._sim.get_num_agents() == 3


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_homogeneous_antipodal_is_collision_free(n):
    for seed in range(3):
        episode = simulate(antipodal(n, seed=seed, planner="orca"))
        assert episode.collisions.shape[0] == 0, (n, seed, episode.collisions)
        assert np.all(np.isfinite(episode.arrival_times)), (n, seed)


def test_hallway_is_collision_free():
    episode = simulate(hallway(6, seed=4, planner="orca"))
    assert episode.collisions.shape[0] == 0
    assert episode.success


def test_orca_avoids_a_non_reactive_agent():
    base = antipodal(2, seed=5, planner="orca")
    mixed = base.with_policies((PolicyAssignment("orca", (0,)), PolicyAssignment("straight", (1,))))
    episode = simulate(mixed)
    assert episode.collisions.shape[0] == 0
    assert np.isfinite(episode.arrival_times).all()
