"""The two-phase simulation loop and episode records."""

import numpy as np
import pytest

from planners.episode import Episode, EpisodeFileError
from planners.policies import Planner, register
from planners.scenarios import antipodal
from planners.sim import PlannerFailure, Simulation, simulate
from planners.world import CircleWorkspace, GoalChange, PolicyAssignment, Scenario, homogeneous


@register
class _Recorder(Planner):
    """Test planner: records the snapshots it sees and walks straight."""

    name = "_test_recorder"
    seen: list = []

    def compute(self, snapshot):
        type(self).seen.append((self.agents.tolist(), snapshot.positions.copy(),
                                snapshot.positions.flags.writeable))
        to_goal = snapshot.goals[self.agents] - snapshot.positions[self.agents]
        return np.clip(to_goal, -1.0, 1.0)


@register
class _Broken(Planner):
    name = "_test_broken"

    def compute(self, snapshot):
        return np.full((self.agents.size, 2), np.nan)


def two_agents(**overrides):
    fields = dict(workspace=CircleWorkspace(), starts=[[-2.0, 0.0], [2.0, 0.0]],
                  goals=[[2.0, 0.0], [-2.0, 0.0]], radii=0.3, preferred_speeds=1.0,
                  policies=(PolicyAssignment("_test_recorder", (0,)),
                            PolicyAssignment("_test_recorder", (1,))), time_limit=10.0)
    fields.update(overrides)
    return Scenario(**fields)


def test_two_phase_every_planner_sees_the_same_read_only_snapshot():
    _Recorder.seen.clear()
    sim = Simulation(two_agents())
    sim.step()
    (agents_a, seen_a, writable_a), (agents_b, seen_b, writable_b) = _Recorder.seen
    assert (agents_a, agents_b) == ([0], [1])
    np.testing.assert_array_equal(seen_a, seen_b)  # B did not see A's new position
    assert not writable_a and not writable_b


def test_straight_agents_collide_and_it_is_recorded():
    episode = simulate(two_agents())
    assert episode.collisions.shape[0] == 1
    sample, i, j = episode.collisions[0]
    assert (i, j) == (0, 1)
    gap = np.linalg.norm(episode.positions[sample, 0] - episode.positions[sample, 1])
    assert gap < 0.6
    assert not episode.success


def test_arrived_agents_wait_until_everyone_arrives():
    s = two_agents(starts=[[-2.0, 1.0], [2.0, -1.0]], goals=[[-1.0, 1.0], [-2.0, -1.0]])
    episode = simulate(s)
    assert episode.arrival_times[0] < episode.arrival_times[1]
    after = episode.times > episode.arrival_times[0] + 1e-9  # velocities[k] led into sample k
    np.testing.assert_allclose(episode.velocities[after, 0], 0.0)
    assert episode.duration == pytest.approx(episode.arrival_times[1])
    assert episode.success


def test_time_limit_stops_the_run():
    s = two_agents(time_limit=0.5)
    episode = simulate(s)
    assert episode.duration == pytest.approx(0.5)
    assert np.all(np.isnan(episode.arrival_times))


def test_goal_change_is_followed():
    s = two_agents(starts=[[-2.0, 1.0], [2.0, -1.0]], goals=[[-1.0, 1.0], [1.0, -1.0]],
                   goal_changes=(GoalChange(0, 0.5, (-1.0, -0.5)),))
    episode = simulate(s)
    np.testing.assert_allclose(episode.goals[-1, 0], [-1.0, -0.5])
    assert np.linalg.norm(episode.positions[-1, 0] - [-1.0, -0.5]) <= s.goal_tolerance


def test_planner_failure_is_reported():
    s = two_agents(policies=homogeneous("_test_broken", 2))
    with pytest.raises(PlannerFailure, match="_test_broken"):
        simulate(s)


def test_planner_time_is_recorded_per_group():
    episode = simulate(two_agents(time_limit=1.0))
    assert episode.planner_seconds.shape == (episode.times.size, 2)
    assert np.all(episode.planner_seconds[1:] > 0)


def test_episode_round_trip(tmp_path):
    episode = simulate(antipodal(4, seed=2, planner="orca"))
    path = episode.save(tmp_path / "sub" / "ep.npz")
    loaded = Episode.load(path)
    assert loaded == episode
    assert loaded.scenario == episode.scenario
    np.testing.assert_array_equal(loaded.arrival_times, episode.arrival_times)


def test_episode_load_errors(tmp_path):
    with pytest.raises(EpisodeFileError, match="no such file"):
        Episode.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, positions=np.zeros((2, 2, 2)))
    with pytest.raises(EpisodeFileError, match="not an episode"):
        Episode.load(bad)


def test_step_after_done_raises():
    sim = Simulation(two_agents(time_limit=0.2))
    sim.run()
    with pytest.raises(Exception, match="done"):
        sim.step()
