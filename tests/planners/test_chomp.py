"""CHOMP for two agents and a passing side (the Table 7.2 baseline)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.chomp import ChompParams, _initial, _objective, chomp, desired_winding, winding_of

STARTS = np.array([[-2.5, 0.0], [2.5, 0.0]])
GOALS = -STARTS
SPEEDS = np.array([1.0, 0.8])
OFFSET_STARTS = STARTS + [[0, 0.1], [0, 0]]
SURROGATE = ChompParams(topology="surrogate")


def _initial_side() -> int:
    path = _initial(OFFSET_STARTS, GOALS, SPEEDS, 0.1)
    return int(np.sign(winding_of(path[:, 1] - path[:, 0])))


def test_the_two_passing_sides_differ_by_one_revolution():
    rel_start, rel_goal = np.array([1.0, 0.2]), np.array([-1.0, 0.1])
    plus, minus = desired_winding(rel_start, rel_goal, 1), desired_winding(rel_start, rel_goal, -1)
    assert 0 < plus <= 1 and plus - minus == pytest.approx(1.0)


def test_the_surrogate_flips_the_passing_side_and_lowers_its_objective():
    wrong = -_initial_side()  # the side the straight-line initialisation does not have
    result = chomp(OFFSET_STARTS, GOALS, SPEEDS, wrong, params=SURROGATE)
    assert result.success and not result.already and result.iterations >= 1
    assert np.sign(result.winding) == wrong
    assert result.objective[-1] < result.objective[0]
    np.testing.assert_allclose(result.positions[0], OFFSET_STARTS)
    np.testing.assert_allclose(result.positions[-1], GOALS)


def test_the_exact_winding_has_no_gradient():
    # the thesis' CHOMP: the angle increments telescope, so F_top moves nothing
    path = _initial(OFFSET_STARTS, GOALS, SPEEDS, 0.1)
    path[1:-1, 0, 1] += 0.3 * np.sin(np.linspace(0.0, math.pi, path.shape[0] - 2))  # a bend
    w_des = desired_winding(path[0, 1] - path[0, 0], path[-1, 1] - path[-1, 0], -_initial_side())
    exact = _objective(ChompParams(), w_des, 0.6)
    without = _objective(ChompParams(lambda_top=0.0), w_des, 0.6)
    value, grad = exact(path)
    np.testing.assert_array_equal(grad, without(path)[1])
    # and a finite difference of the exact objective at an interior sample agrees: zero top part
    bumped = path.copy()
    bumped[10, 1, 0] += 1e-6
    top_only = lambda p: exact(p)[0] - without(p)[0]  # noqa: E731
    assert top_only(bumped) == pytest.approx(top_only(path), abs=1e-12)
    assert top_only(path) > 0.0  # the wrong side: the cost is there, its gradient is not


def test_the_exact_winding_cannot_flip_a_well_separated_pass():
    result = chomp(OFFSET_STARTS + [[0, 1.0], [0, 0]], GOALS, SPEEDS, -_initial_side(),
                   params=ChompParams(max_iterations=30))
    assert not result.success and result.iterations == 30


def test_a_problem_right_at_the_start_stops_at_iteration_zero():
    result = chomp(OFFSET_STARTS, GOALS, SPEEDS, _initial_side())
    assert result.success and result.already and result.iterations == 0
    assert result.objective.shape == (1,)


def test_objective_decreases_over_many_small_steps():
    # with a large step regulariser every covariant step is a descent step
    params = ChompParams(topology="surrogate", eta=1e5, max_iterations=40)
    result = chomp(OFFSET_STARTS, GOALS, SPEEDS, -_initial_side(), params=params)
    assert np.all(np.diff(result.objective) <= 1e-9)


def test_iterations_are_capped_and_the_topology_is_checked():
    params = ChompParams(topology="surrogate", lambda_top=0.0, max_iterations=7)
    result = chomp(OFFSET_STARTS, GOALS, SPEEDS, -_initial_side(), params=params)
    assert not result.success and result.iterations == 7
    with pytest.raises(ValueError, match="topology"):
        chomp(OFFSET_STARTS, GOALS, SPEEDS, -_initial_side(), params=ChompParams(topology="x"))
