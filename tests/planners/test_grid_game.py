"""The grid game of thesis section 3.4: collision check, SCN and GREEDY games."""

from __future__ import annotations

import numpy as np
import pytest

from planners.grid_game import (FROZEN_ROUNDS, MOVES, GameRecord, GridScenario,
                                collision_free_moves, play_game, sample_grid_scenario)


@pytest.mark.parametrize("actions", ["thesis", "stay"])
def test_collision_check_forbids_tiles_next_to_others(actions):
    pos = np.array([[2, 2], [4, 2]])
    ok = collision_free_moves(pos, 6, actions)
    targets = pos[0] + MOVES
    for j, t in enumerate(targets[1:], start=1):
        near = np.abs(t - pos[1]).max() <= 1
        assert ok[0, j] == (not near)
    # the thesis: staying only without a free neighbouring square; the variant: always
    assert ok[0, 0] == (actions == "stay")
    edge = collision_free_moves(np.array([[0, 0]]), 6, actions)
    assert not edge[0, [5, 6, 7, 8, 4]].any()  # off the grid


def test_thesis_actions_stay_only_when_boxed_in():
    # agent 0 in a corner, agents 1 and 2 beside it: every neighbour of 0 is next to one of them
    pos = np.array([[0, 0], [2, 1], [1, 2]])
    ok = collision_free_moves(pos, 6, "thesis")
    assert not ok[0, 1:].any() and ok[0, 0]
    assert ok[1, 1:].any() and not ok[1, 0]
    with pytest.raises(ValueError, match="action set"):
        collision_free_moves(pos, 6, "wait")


def test_head_on_greedy_freezes_only_with_the_stay_variant():
    # two agents on one column, face to face: staying beats a sideways step on distance
    s = GridScenario(starts=np.array([[2, 0], [2, 5]]), goals=np.array([[2, 5], [2, 0]]),
                     sides=np.array([0, 2]))
    stay = play_game(s, "greedy", np.random.default_rng(0), actions="stay")
    assert stay.outcome == "deadlock" and not stay.finished
    thesis = play_game(s, "greedy", np.random.default_rng(0), actions="thesis")
    assert thesis.outcome == "completed"


def _record(positions, finished):
    positions = np.asarray(positions)
    r, n = positions.shape[:2]
    zeros = np.zeros((r, n))
    return GameRecord(planner="greedy", positions=positions, entropy=zeros, distance=zeros,
                      arrival=np.full(n, -1), free=np.full(n, -1), finished=finished,
                      collisions=0)


def test_outcome_rules():
    still = [[[0, 0]]] * (FROZEN_ROUNDS + 3)
    assert _record(still, False).outcome == "deadlock"
    moving = still[:-1] + [[[1, 0]]]
    assert _record(moving, False).outcome == "livelock"
    # an agent that moved before the last FROZEN_ROUNDS rounds, then froze: a deadlock
    early = [[[1, 0]]] + still
    assert _record(early, False).outcome == "deadlock"
    assert _record(moving, True).outcome == "completed"


@pytest.mark.parametrize("n", [3, 4])
def test_scenarios_are_on_opposite_sides_and_spread(n):
    for seed in range(20):
        s = sample_grid_scenario(n, np.random.default_rng(seed))
        for d in (s.starts, s.goals):
            cheb = np.abs(d[:, None] - d[None]).max(axis=2) + 99 * np.eye(n, dtype=int)
            assert cheb.min() >= 2
        travel = np.einsum("ic,ic->i", s.goals - s.starts, s.headings)
        assert np.all(travel == 5)


@pytest.mark.parametrize("actions", ["thesis", "stay"])
@pytest.mark.parametrize("planner", ["scn", "greedy"])
def test_games_end_with_everyone_at_goal_and_no_collision(planner, actions):
    finished = 0
    for seed in range(6):
        scenario = sample_grid_scenario(3, np.random.default_rng(seed))
        rec = play_game(scenario, planner, np.random.default_rng(seed), max_rounds=40,
                        actions=actions)
        assert rec.collisions == 0
        pos = rec.positions
        # one tile per round at most, never two agents on one tile
        assert np.abs(np.diff(pos, axis=0)).max() <= 1
        for frame in pos:
            assert len({tuple(p) for p in frame.tolist()}) == 3
        assert np.all(rec.entropy >= 0)
        if actions == "thesis":  # a round without a move only for an agent boxed in
            for before, after in zip(pos[:-1], pos[1:]):
                ok = collision_free_moves(before, scenario.size, "thesis")
                stayed = (before == after).all(axis=1) & (before != scenario.goals).any(axis=1)
                assert not (stayed & ok[:, 1:].any(axis=1)).any()
        if rec.finished:
            finished += 1
            assert np.array_equal(pos[-1], scenario.goals)
            assert np.all(rec.arrival >= 1)
            assert np.all((rec.free >= 0) & (rec.free <= rec.arrival))
            assert np.all(rec.entropy[-1] == 0)
    assert finished >= 3


def test_greedy_moves_straight_when_alone():
    s = GridScenario(starts=np.array([[2, 0]]), goals=np.array([[2, 5]]), sides=np.array([0]))
    rec = play_game(s, "greedy", np.random.default_rng(0))
    assert rec.arrival[0] == 5 and rec.outcome == "completed"
    scn = play_game(s, "scn", np.random.default_rng(0))
    assert scn.arrival[0] == 5  # no agent ahead: SCN acts efficiently


def test_same_seed_same_game():
    s = sample_grid_scenario(4, np.random.default_rng(5))
    a = play_game(s, "scn", np.random.default_rng(1))
    b = play_game(s, "scn", np.random.default_rng(1))
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.entropy, b.entropy)
