"""The grid game of thesis section 3.4: collision check, SCN and GREEDY games."""

from __future__ import annotations

import numpy as np
import pytest

from planners.grid_game import (MOVES, GridScenario, collision_free_moves, play_game,
                                sample_grid_scenario)


def test_collision_check_forbids_tiles_next_to_others():
    pos = np.array([[2, 2], [4, 2]])
    ok = collision_free_moves(pos, 6)
    targets = pos[0] + MOVES
    for j, t in enumerate(targets):
        near = np.abs(t - pos[1]).max() <= 1
        assert ok[0, j] == (j == 0 or not near)
    assert ok[:, 0].all()  # staying is always allowed
    edge = collision_free_moves(np.array([[0, 0]]), 6)
    assert not edge[0, [5, 6, 7, 8, 4]].any()  # off the grid


@pytest.mark.parametrize("n", [3, 4])
def test_scenarios_are_on_opposite_sides_and_spread(n):
    for seed in range(20):
        s = sample_grid_scenario(n, np.random.default_rng(seed))
        for d in (s.starts, s.goals):
            cheb = np.abs(d[:, None] - d[None]).max(axis=2) + 99 * np.eye(n, dtype=int)
            assert cheb.min() >= 2
        travel = np.einsum("ic,ic->i", s.goals - s.starts, s.headings)
        assert np.all(travel == 5)


@pytest.mark.parametrize("planner", ["scn", "greedy"])
def test_games_end_with_everyone_at_goal_and_no_collision(planner):
    finished = 0
    for seed in range(6):
        scenario = sample_grid_scenario(3, np.random.default_rng(seed))
        rec = play_game(scenario, planner, np.random.default_rng(seed), max_rounds=40)
        assert rec.collisions == 0
        pos = rec.positions
        # one tile per round at most, never two agents on one tile
        assert np.abs(np.diff(pos, axis=0)).max() <= 1
        for frame in pos:
            assert len({tuple(p) for p in frame.tolist()}) == 3
        assert np.all(rec.entropy >= 0)
        if not rec.deadlock:
            finished += 1
            assert np.array_equal(pos[-1], scenario.goals)
            assert np.all(rec.arrival >= 1)
            assert np.all((rec.free >= 0) & (rec.free <= rec.arrival))
            assert np.all(rec.entropy[-1] == 0)
    assert finished >= 3


def test_greedy_moves_straight_when_alone():
    s = GridScenario(starts=np.array([[2, 0]]), goals=np.array([[2, 5]]), sides=np.array([0]))
    rec = play_game(s, "greedy", np.random.default_rng(0))
    assert rec.arrival[0] == 5 and not rec.deadlock
    scn = play_game(s, "scn", np.random.default_rng(0))
    assert scn.arrival[0] == 5  # no agent ahead: SCN acts efficiently


def test_same_seed_same_game():
    s = sample_grid_scenario(4, np.random.default_rng(5))
    a = play_game(s, "scn", np.random.default_rng(1))
    b = play_game(s, "scn", np.random.default_rng(1))
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.entropy, b.entropy)
