"""Candidate joint strategies (Yen's K shortest paths) and the analytic inference of section 3.2."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import InvalidBraid
from planners.topology import (
    Braid,
    analytic_belief,
    angular_momentum_eq_3_20,
    generator_probabilities_eq_3_17,
    goal_probabilities_eq_3_14,
    inversion_count,
    k_shortest_transposition_paths,
    path_orders,
    permutohedron_graph,
    plan_strategies,
    score_permutations_algorithm_1,
    signed_words,
    strategy_entropy_eq_3_23,
    strategy_probabilities_eq_3_8,
    swap_probabilities_eq_3_18,
)

orders4 = st.permutations(list(range(4))).map(tuple)


def test_permutohedron_sizes():
    for n in (2, 3, 4):
        g = permutohedron_graph(n)
        assert g.number_of_nodes() == math.factorial(n)
        assert g.number_of_edges() == math.factorial(n) * (n - 1) // 2
        assert all(d == n - 1 for _, d in g.degree())


@settings(max_examples=40, deadline=None)
@given(orders4, orders4, st.integers(1, 5))
def test_yen_paths_are_shortest_distinct_and_reach_the_target(start, end, k):
    paths = k_shortest_transposition_paths(start, end, k)
    assert 1 <= len(paths) <= k
    assert len(set(paths)) == len(paths)
    lengths = [len(p) for p in paths]
    assert lengths == sorted(lengths)
    assert lengths[0] == inversion_count(start, end)
    for p in paths:
        visited = path_orders(start, p)
        assert visited[-1] == tuple(end)
        assert len(set(visited)) == len(visited)  # simple paths
    # against networkx' own enumeration of all simple paths (exhaustive on n = 4)
    if start != end and k <= 2:
        graph = permutohedron_graph(4)
        s = tuple(range(4))
        where = {a: i for i, a in enumerate(start)}
        t = tuple(where[a] for a in end)
        best = sorted(len(q) - 1 for q in nx.all_simple_paths(graph, s, t, cutoff=8))[:k]
        assert lengths == best


def test_yen_on_the_hexagon_and_identity():
    assert k_shortest_transposition_paths((0, 1, 2), (2, 1, 0), 3) == [(1, 2, 1), (2, 1, 2)]
    assert k_shortest_transposition_paths((0, 1, 2), (1, 0, 2), 2) == [(1,), (2, 1, 2, 1, 2)]
    assert k_shortest_transposition_paths((2, 0, 1), (2, 0, 1)) == [()]
    with pytest.raises(InvalidBraid):
        k_shortest_transposition_paths((0, 1), (0, 2))


def test_signed_words_are_all_sign_assignments():
    w = signed_words((1, 2, 1))
    assert w.shape == (8, 3)
    assert len({tuple(r) for r in w}) == 8
    assert np.all(np.abs(w) == [1, 2, 1])
    assert signed_words(()).shape == (1, 0)


def test_strategy_set_counts():
    s = plan_strategies((0, 1, 2), [(2, 1, 0), (0, 1, 2)], k=3)
    assert s.size == 8 + 8 + 1
    assert s.counts.sum() == s.size
    assert s.counts[1, -1] == 1  # T^m = {e} when p_t == p^d
    for word, m in zip(s.words, s.final_of_word):
        # each word's moves take the start order to its final order
        assert path_orders(s.start_order, [abs(g) for g in word])[-1] == s.final_orders[m]


@settings(max_examples=30, deadline=None)
@given(st.floats(-3, 3), st.floats(0.1, 3), st.integers(2, 5))
def test_swap_probabilities_sum_to_one_and_prefer_close_pairs(a, b, n):
    dx = np.full(n - 1, abs(a) + 2.0)
    dx[0] = b * 0.1
    p = swap_probabilities_eq_3_18(dx, eps=1.0)
    assert p.sum() == pytest.approx(1.0)
    assert np.all(p > 0)
    if n > 2:
        assert p[0] == p.max()


def test_goal_probabilities_favour_the_goal_approached():
    starts = np.array([[0.0, 0.0]])
    landmarks = np.array([[5.0, 0.0], [-5.0, 0.0]])
    p = goal_probabilities_eq_3_14(starts, np.array([[1.0, 0.0]]), landmarks)
    assert p.sum() == pytest.approx(1.0)
    assert p[0, 0] > 0.8


def test_final_permutations_are_compatible_and_normalised():
    rng = np.random.default_rng(3)
    starts = rng.uniform(-3, 3, (4, 2))
    landmarks = -starts
    orders, probs = score_permutations_algorithm_1(starts, 0.9 * starts, landmarks, 0, 0.0)
    assert probs.sum() == pytest.approx(1.0)
    assert len(orders) == math.factorial(3)  # M = (n - 1)!
    # participant 0 always ends at the position of its own landmark
    rank = np.argsort(np.argsort(landmarks[:, 0]))
    for o in orders:
        assert list(o).index(0) == rank[0]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 4))
def test_belief_is_a_distribution_with_bounded_entropy(seed, m):
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-3, 3, (m, 2))
    pos = starts + rng.normal(0, 0.3, (m, 2))
    belief = analytic_belief(starts, pos, -starts, 0, angle=rng.uniform(0, math.pi))
    pos_a = pos + rng.normal(0, 0.2, (7, m, 2))
    vel_a = rng.normal(0, 1, (7, m, 2))
    p = belief.probabilities(pos_a, vel_a)
    assert p.shape == (7, belief.strategies.size)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    assert np.all(p >= 0)
    h = belief.entropy(pos_a, vel_a)
    direct = -(p * np.log2(np.where(p > 0, p, 1.0))).sum(axis=1)
    np.testing.assert_allclose(h, direct, atol=1e-9)
    assert np.all(h >= -1e-12)
    assert np.all(h <= math.log2(belief.strategies.size) + 1e-9)


def test_momentum_predicts_the_extracted_crossing_sign():
    """Eq. 3.21's sign, mapped to the project's convention, is the sign Braid.from_trajectories finds."""
    times = np.linspace(0, 2, 40)
    for side in (+1, -1):
        # two agents swap x: the left one passes on the +v side (side=+1) or the -v side
        left = np.stack([-1 + times, side * 0.5 * np.sin(np.pi * times / 2)], axis=1)
        right = np.stack([1 - times, -side * 0.5 * np.sin(np.pi * times / 2)], axis=1)
        traj = np.stack([left, right], axis=1)
        word = Braid.from_trajectories(traj, times).word
        pos = traj[2][None]
        vel = (traj[3] - traj[1])[None] / (times[3] - times[1])
        g = generator_probabilities_eq_3_17(pos, vel)[0]
        predicted = 1 if g[0] > g[1] else -1
        assert word == (predicted,)
        lz = angular_momentum_eq_3_20(pos[0, 0] - pos[0, 1], vel[0, 0] - vel[0, 1])
        assert np.sign(lz) == -predicted  # a positive generator is a clockwise exchange


def test_entropy_is_zero_for_a_certain_outcome():
    s = plan_strategies((0, 1), [(0, 1)])
    gen = np.array([[0.3, 0.7, 0.0]])
    assert strategy_entropy_eq_3_23(s, np.array([1.0]), gen)[0] == pytest.approx(0.0)
    s2 = plan_strategies((0, 1), [(1, 0)], k=1)
    p = strategy_probabilities_eq_3_8(s2, np.array([1.0]), np.array([[0.5, 0.5, 0.0]]))
    np.testing.assert_allclose(p, [[0.5, 0.5]])
    assert strategy_entropy_eq_3_23(s2, np.array([1.0]), np.array([[0.5, 0.5, 0.0]]))[0] \
        == pytest.approx(1.0)


def test_all_orders_of_three_have_yen_paths():
    for end in itertools.permutations(range(3)):
        paths = k_shortest_transposition_paths((0, 1, 2), end, 3)
        assert paths


@settings(max_examples=20, deadline=None)
@given(orders4, st.lists(orders4, min_size=1, max_size=4, unique=True), st.integers(1, 3))
def test_closed_form_counts_match_the_enumerated_words(start, finals, k):
    s = plan_strategies(start, finals, k)
    counts = np.zeros_like(s.counts)
    np.add.at(counts, (s.final_of_word, s.first_of_word), 1)
    np.testing.assert_array_equal(counts, s.counts)
    assert len(set(s.words)) == s.size  # distinct words


def test_eps_of_eq_3_19_cancels_in_eq_3_18():
    dx = np.array([0.3, 2.0, -0.5, 1.1])
    expected = np.exp(-dx) / np.exp(-dx).sum()
    for eps in (0.1, 1.0, 5.0):
        np.testing.assert_allclose(swap_probabilities_eq_3_18(dx, eps), expected)
