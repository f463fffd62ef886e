"""Orders, minimal transposition paths, joint strategies and the Lower Bound."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import CoincidentProjection, InvalidBraid
from planners.topology import (
    Braid,
    complexity,
    count_minimal_paths,
    inversion_count,
    joint_strategies,
    lower_bound_braid,
    minimal_transposition_paths,
    order_permutation,
    path_orders,
    permutation_braid,
    relative_permutation,
)

LOG2_3 = math.log2(3)


def antipodal(n: int, radius: float = 4.0, offset: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """The chapter-5 scenario: agents evenly on a circle, each going to the antipodal point."""
    theta = offset + 2 * math.pi * np.arange(n) / n
    starts = radius * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return starts, -starts


def test_order_permutation_and_angle():
    pts = np.array([[2.0, 0.0], [-1.0, 5.0], [0.5, -3.0]])
    assert order_permutation(pts) == (1, 2, 0)
    assert order_permutation(pts, angle=math.pi / 2) == (2, 0, 1)  # by y
    with pytest.raises(CoincidentProjection, match="agents 0 and 1 .* change the projection angle"):
        order_permutation(np.array([[0.0, 0.0], [0.0, 1.0]]))
    with pytest.raises(InvalidBraid, match="shape"):
        order_permutation(np.zeros(3))


def test_relative_permutation_matches_braid_convention():
    s, e = (0, 1, 2), (1, 2, 0)
    r = relative_permutation(s, e)
    assert r == (2, 0, 1)
    assert permutation_braid(s, e).permutation() == r
    assert inversion_count(s, e) == 2
    with pytest.raises(InvalidBraid, match="same distinct agents"):
        relative_permutation((0, 1), (0, 2))


@pytest.mark.parametrize("n, expected", [(2, 1), (3, 2), (4, 16), (5, 768)])
def test_number_of_minimal_paths_of_the_full_reversal(n, expected):
    s, e = tuple(range(n)), tuple(reversed(range(n)))
    paths = list(minimal_transposition_paths(s, e))
    assert len(paths) == expected == len(set(paths)) == count_minimal_paths(s, e)
    assert all(len(p) == n * (n - 1) // 2 for p in paths)
    assert all(path_orders(s, p)[-1] == e for p in paths)


def test_count_for_six_agents_and_lazy_limit():
    s, e = tuple(range(6)), tuple(reversed(range(6)))
    # (15)! / prod(hook lengths of the staircase (5,4,3,2,1)) = 292864 reduced words of w0
    assert count_minimal_paths(s, e) == 292864
    assert len(list(minimal_transposition_paths(s, e, limit=5))) == 5


@settings(max_examples=40, deadline=None)
@given(st.permutations(range(5)), st.permutations(range(5)))
def test_minimal_paths_are_valid_geodesics(p_start, p_end):
    s, e = tuple(p_start), tuple(p_end)
    k = inversion_count(s, e)
    paths = list(minimal_transposition_paths(s, e))
    assert len(paths) == count_minimal_paths(s, e) == len(set(paths))
    for p in paths:
        orders = path_orders(s, p)
        assert len(p) == k and orders[-1] == e
        # every step is an adjacent transposition that removes exactly one inversion
        assert all(inversion_count(o, e) == k - j for j, o in enumerate(orders))


def _brute_force(s, e):
    """All words (minimal path x signs): min complexity and number of distinct braids."""
    n = len(s)
    words = set()
    for p in minimal_transposition_paths(s, e):
        for signs in itertools.product((1, -1), repeat=len(p)):
            words.add(tuple(g * x for g, x in zip(signs, p)))
    coords = {tuple(Braid(n, w).loop_coordinates().tolist()) for w in words}
    return min(complexity(w, n) for w in words), len(coords)


@pytest.mark.parametrize("n", [3, 4])
def test_layered_search_agrees_with_brute_force(n):
    s, e = tuple(range(n)), tuple(reversed(range(n)))
    best, distinct = _brute_force(s, e)
    strategies = joint_strategies(s, e)
    assert len(strategies) == distinct
    assert strategies[0][1] == pytest.approx(best)
    assert [c for _, c in strategies] == sorted(c for _, c in strategies)
    # distinct braids really are pairwise inequivalent and realise the permutation
    for b, c in strategies[:20]:
        assert b.permutation() == relative_permutation(s, e)
        assert b.complexity() == pytest.approx(c)
    starts, goals = antipodal(n)
    _, value = lower_bound_braid(starts, goals, method="exact")
    assert value == pytest.approx(best)


@pytest.mark.slow
def test_permutation_braid_is_minimal_for_all_small_permutations():
    """The observation behind method='auto' for large intervals, exhaustively for n <= 5."""
    for n in (2, 3, 4, 5):
        s = tuple(range(n))
        for e in itertools.permutations(range(n)):
            best = joint_strategies(s, e)[0][1]
            assert permutation_braid(s, e).complexity() == pytest.approx(best)
            assert permutation_braid(s, e, sign=-1).complexity() == pytest.approx(best)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_antipodal_lower_bound_is_log2_3(n):
    """Thesis section 5.3.1.3: the Lower Bound is 1.5850 for 3..6 agents (antipodal goals)."""
    starts, goals = antipodal(n)
    braid, value = lower_bound_braid(starts, goals)  # its speed: socnav bench speed
    assert value == pytest.approx(LOG2_3, abs=1e-12)
    assert f"{value:.4f}" == "1.5850"
    assert braid.complexity() == pytest.approx(value)
    # the braid realises the scenario: strands are the agents in start order along x
    assert braid.agent_order == order_permutation(starts)
    final = tuple(braid.agent_order[j] for j in np.argsort(braid.permutation()))
    assert final == order_permutation(goals)
    assert len(braid) == n * (n - 1) // 2


def test_antipodal_five_agents_exhaustive_equals_half_twist():
    starts, goals = antipodal(5)
    braid, value = lower_bound_braid(starts, goals, method="exact")
    assert value == pytest.approx(LOG2_3)
    assert Braid.half_twist(5).complexity() == pytest.approx(LOG2_3)
    perm_braid, perm_value = lower_bound_braid(starts, goals, method="permutation-braid")
    assert perm_value == pytest.approx(value)
    assert perm_braid.equivalent_to(Braid.half_twist(5))


def test_lower_bound_trivial_and_errors():
    starts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    braid, value = lower_bound_braid(starts, starts + [0.0, 3.0])
    assert braid.word == () and value == 0.0
    # a single exchange of two agents among three
    braid, value = lower_bound_braid(starts, np.array([[1.5, 0.0], [0.5, 0.0], [2.5, 0.0]]))
    assert len(braid) == 1 and value == pytest.approx(complexity((1,), 3))
    with pytest.raises(InvalidBraid, match="method="):
        lower_bound_braid(starts, starts, method="greedy")
    with pytest.raises(InvalidBraid, match="must match"):
        lower_bound_braid(starts, starts[:2])
    s, e = tuple(range(5)), tuple(reversed(range(5)))
    with pytest.raises(InvalidBraid, match="max_states=10"):
        joint_strategies(s, e, max_states=10)
