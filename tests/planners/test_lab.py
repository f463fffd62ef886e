"""The lab study's protocol (thesis §6.2): room, stations, gong cycle."""

import numpy as np
import pytest

from planners.errors import InvalidScenario
from planners.lab import (ROBOT, STATIONS, LabProtocol, LabTrial, adjacent, lab_room,
                          non_adjacent, run_lab_trial)


def test_room_and_stations():
    room = lab_room()
    assert room.width * room.height == pytest.approx(16.0)
    assert STATIONS.shape == (6, 2) and not STATIONS.flags.writeable
    radius = LabProtocol().radius
    assert np.all(room.signed_distance(STATIONS) >= radius)  # a disc fits at every station
    assert non_adjacent(0).tolist() == [2, 3, 4] and non_adjacent(5).tolist() == [1, 2, 3]
    assert adjacent(0, 5) and adjacent(2, 3) and not adjacent(0, 3)
    gaps = np.hypot(*(STATIONS - np.roll(STATIONS, 1, axis=0)).T)
    assert np.allclose(gaps, gaps[0])  # a regular ring


@pytest.fixture(scope="module")
def trial():
    return run_lab_trial(LabProtocol(robot_planner="orca", duration=40.0), seed=4)


def test_trial_lasts_its_duration_and_the_robot_gongs(trial):
    e = trial.episode
    assert e.times[-1] == pytest.approx(40.0)
    assert trial.gongs[0] == 0.0 and trial.gongs.size >= 3
    assert trial.humans == (1, 2, 3)


def test_gongs_only_when_the_robot_has_reached_its_station(trial):
    e = trial.episode
    tol = LabProtocol().goal_tolerance
    for gong in trial.gongs[1:]:
        k = int(round(gong / e.scenario.dt))
        robot_goal_before = e.goals[k - 1, ROBOT]
        assert np.hypot(*(e.positions[k, ROBOT] - robot_goal_before)) <= tol + 1e-9


def test_departures_keep_the_rules(trial):
    e = trial.episode
    # no two agents ever head for (or wait at) the same station
    for k in range(e.times.size):
        assert np.unique(np.round(e.goals[k], 9), axis=0).shape[0] == e.n
    for visit in trial.visits:
        if visit.origin >= 0 and not visit.rule_break:
            assert visit.station in non_adjacent(visit.origin)
        assert visit.station != visit.origin
    # humans leave only after a gong
    gongs = trial.gongs
    for visit in trial.visits:
        assert np.any(gongs <= visit.time + 1e-9)
    assert trial.rule_breaks <= len(trial.visits) // 4


def test_the_same_seed_repeats_the_trial():
    a = run_lab_trial(LabProtocol(robot_planner="sf", duration=10.0), seed=2)
    b = run_lab_trial(LabProtocol(robot_planner="sf", duration=10.0), seed=2)
    assert a.episode.same_run(b.episode) and a.visits == b.visits


def test_people_can_drive_the_humans():
    held = LabTrial(LabProtocol(robot_planner="sm", duration=8.0), seed=1,
                    human_control=lambda trial, snap: {1: np.zeros(2)})
    record = held.run()
    assert np.allclose(record.episode.positions[:, 1], record.episode.positions[0, 1])


def test_bad_protocols_are_refused():
    with pytest.raises(InvalidScenario):
        LabProtocol(humans=6)
    with pytest.raises(InvalidScenario):
        LabProtocol(task_time=(5.0, 1.0))
