"""CHOMP for two agents and a passing side (the Table 7.2 baseline)."""

from __future__ import annotations

import numpy as np
import pytest

from planners.chomp import ChompParams, chomp, desired_winding, winding_of

STARTS = np.array([[-2.5, 0.0], [2.5, 0.0]])
GOALS = -STARTS
SPEEDS = np.array([1.0, 0.8])


def _initial_side() -> int:
    from planners.chomp import _initial

    path = _initial(STARTS + [[0, 0.1], [0, 0]], GOALS, SPEEDS, 0.1)
    return int(np.sign(winding_of(path[:, 1] - path[:, 0])))


def test_the_two_passing_sides_differ_by_one_revolution():
    rel_start, rel_goal = np.array([1.0, 0.2]), np.array([-1.0, 0.1])
    plus, minus = desired_winding(rel_start, rel_goal, 1), desired_winding(rel_start, rel_goal, -1)
    assert 0 < plus <= 1 and plus - minus == pytest.approx(1.0)


def test_chomp_flips_the_passing_side_and_lowers_its_objective():
    starts = STARTS + [[0, 0.1], [0, 0]]
    wrong = -_initial_side()  # the side the straight-line initialisation does not have
    result = chomp(starts, GOALS, SPEEDS, wrong)
    assert result.success and result.topology_success
    assert np.sign(result.winding) == wrong
    assert result.min_clearance >= 0.0
    assert result.objective[-1] < result.objective[0]
    np.testing.assert_allclose(result.positions[0], starts)
    np.testing.assert_allclose(result.positions[-1], GOALS)


def test_objective_decreases_over_many_small_steps():
    # with a large step regulariser every covariant step is a descent step
    params = ChompParams(eta=1e5, max_iterations=40)
    result = chomp(STARTS + [[0, 0.1], [0, 0]], GOALS, SPEEDS, -_initial_side(), params=params)
    assert np.all(np.diff(result.objective) <= 1e-9)


def test_iterations_are_capped():
    params = ChompParams(lambda_top=0.0, max_iterations=7)
    result = chomp(STARTS + [[0, 0.1], [0, 0]], GOALS, SPEEDS, -_initial_side(), params=params)
    assert not result.success and result.iterations == 7
