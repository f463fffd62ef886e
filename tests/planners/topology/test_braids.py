"""Braid words and braids extracted from trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import CoincidentProjection, InvalidBraid, SocnavError
from planners.topology import POSITIVE_CROSSING, PROJECTION, Braid, winding_numbers


def braids(n_min: int = 2, n_max: int = 6, max_len: int = 20):
    return st.integers(n_min, n_max).flatmap(
        lambda n: st.lists(
            st.integers(1, n - 1).flatmap(lambda i: st.sampled_from((i, -i))), max_size=max_len
        ).map(lambda w: Braid(n, w))
    )


# -- the word type -----------------------------------------------------------------------


def test_construction_validates_generators_with_clear_messages():
    with pytest.raises(InvalidBraid, match=r"word\[2\]=3 is invalid for a braid on n=3 strands"):
        Braid(3, (1, -2, 3))
    with pytest.raises(InvalidBraid, match=r"word\[0\]=0"):
        Braid(4, [0])
    with pytest.raises(InvalidBraid, match=r"word\[0\]=-5"):
        Braid(5, [-5])
    with pytest.raises(InvalidBraid, match="n=0"):
        Braid(0, ())
    with pytest.raises(InvalidBraid, match="not an integer"):
        Braid(3, (1.5,))
    assert issubclass(InvalidBraid, SocnavError) and issubclass(InvalidBraid, ValueError)


def test_word_normalised_to_tuple_of_ints_and_immutable():
    b = Braid(4, np.array([1, -3, 2]))
    assert b.word == (1, -3, 2) and all(type(g) is int for g in b.word)
    with pytest.raises(AttributeError):
        b.word = (1,)  # type: ignore[misc]
    assert len(b) == 3
    assert str(b) == "< 1 -3 2 >" and str(Braid(3)) == "< e >"


def test_product_inverse_reduced_power():
    a, b = Braid(3, (1, 2)), Braid(3, (-1,))
    assert (a * b).word == (1, 2, -1)
    assert (~a).word == (-2, -1) and a.inverse() == ~a
    assert Braid(4, (1, 2, -2, 3, -3, -1, 2)).reduced().word == (2,)
    assert (a**3).word == (1, 2) * 3 and (a**-1) == ~a
    with pytest.raises(InvalidBraid, match="n=3 and n=4"):
        a * Braid(4, (1,))


def test_equality_is_literal_and_ignores_metadata():
    assert Braid(3, (1, 2)) == Braid(3, [1, 2], crossing_times=(0.5, 1.0), agent_order=(2, 0, 1))
    assert Braid(3, (1, 2, 1)) != Braid(3, (2, 1, 2))
    assert hash(Braid(3, (1, 2))) == hash(Braid(3, (1, 2), crossing_times=(0.0, 1.0)))
    assert Braid(3, (1,)) != Braid(4, (1,))


def test_equivalent_to_is_group_equality():
    assert Braid(3, (1, 2, 1)).equivalent_to(Braid(3, (2, 1, 2)))
    assert Braid(5, (1, 3)).equivalent_to(Braid(5, (3, 1)))
    assert not Braid(3, (1, 2)).equivalent_to(Braid(3, (2, 1)))
    assert not Braid(3, (1, -2)).equivalent_to(Braid(3, (-2, 1)))
    # the full twist Delta^2 is central
    d2 = Braid.half_twist(4) ** 2
    for g in (1, 2, 3, -2):
        s = Braid(4, (g,))
        assert (d2 * s).equivalent_to(s * d2)
    assert not (Braid.half_twist(4) * Braid(4, (1,))).equivalent_to(Braid(4, (1,)) * Braid.half_twist(4))


@settings(max_examples=60, deadline=None)
@given(braids())
def test_reduced_and_inverse_properties(b):
    r = b.reduced()
    assert len(r) <= len(b)
    assert all(r.word[k] != -r.word[k + 1] for k in range(len(r) - 1))
    assert r.equivalent_to(b)
    assert (b * ~b).equivalent_to(Braid.identity(b.n))
    assert (b * ~b).reduced().word == ()
    assert b.complexity() == pytest.approx(r.complexity(), abs=1e-12)


def test_permutation_convention():
    # sigma_1 on 3 strands: strand at position 0 ends at 1, 1 ends at 0.
    assert Braid(3, (1,)).permutation() == (1, 0, 2)
    assert Braid(3, (-1,)).permutation() == (1, 0, 2)
    # s1 then s2: strand 0 -> 1 -> 2; strand 2 -> 1; strand 1 -> 0.
    assert Braid(3, (1, 2)).permutation() == (2, 0, 1)
    assert Braid.half_twist(5).permutation() == (4, 3, 2, 1, 0)
    assert Braid(4).permutation() == (0, 1, 2, 3)


@settings(max_examples=60, deadline=None)
@given(braids(), braids())
def test_permutation_of_product_composes(a, b):
    b = Braid(a.n, [g for g in b.word if abs(g) < a.n])
    pa, pb = a.permutation(), b.permutation()
    assert (a * b).permutation() == tuple(pb[pa[k]] for k in range(a.n))


def test_complexity_method_and_docs_constants():
    assert Braid(3, (-2, -1)).complexity() == pytest.approx(math.log2(3))
    assert Braid.half_twist(3).complexity() == pytest.approx(math.log2(3))
    assert Braid(3, (1, -2)).entropy() == pytest.approx(math.log((3 + 5**0.5) / 2), abs=1e-6)
    assert "larger orthogonal coordinate" in POSITIVE_CROSSING
    assert "angle=0 projects onto x" in PROJECTION


# -- from trajectories -------------------------------------------------------------------


def _swap_over_top():
    """Agent 0 goes left->right passing at y=+1, agent 1 right->left at y=-1 (clockwise)."""
    pos = np.array(
        [
            [[-1.0, 0.0], [1.0, 0.0]],
            [[0.1, 1.0], [-0.1, -1.0]],
            [[1.0, 0.0], [-1.0, 0.0]],
        ]
    )
    return pos, np.array([0.0, 1.0, 2.0])


def test_two_agent_clockwise_exchange_is_positive():
    pos, t = _swap_over_top()
    b = Braid.from_trajectories(pos, t)
    assert b.word == (1,)
    assert b.agent_order == (0, 1)
    # crossing when u_1 - u_0 = 2 - 2.2 s = 0, s = 1/1.1 of the first interval
    assert b.crossing_times == pytest.approx((1 / 1.1,))
    assert winding_numbers(pos)[0, 1] < 0  # clockwise relative rotation
    mirrored = pos * np.array([1.0, -1.0])
    assert Braid.from_trajectories(mirrored, t).word == (-1,)


def test_projection_angle_rotates_the_frame():
    pos, t = _swap_over_top()
    # Rotating the data by +90 degrees and projecting at angle=pi/2 gives the same braid.
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    assert Braid.from_trajectories(pos @ rot.T, t, angle=math.pi / 2).word == (1,)
    # Projecting onto y: u = y, v = -x. Agent 0 walks up the y axis past agent 1 at x = 1.
    pos2 = np.array([[[0.0, -1.0], [1.0, 0.0]], [[0.0, 1.0], [1.0, 0.0]]])
    t2 = np.array([0.0, 1.0])
    assert Braid.from_trajectories(pos2, t2, angle=math.pi / 2).word == (1,)
    assert Braid.from_trajectories(pos2, t2, angle=0.0).word == ()
    assert Braid.from_trajectories(pos2, t2, angle=-math.pi / 2).word == (1,)


def test_strands_numbered_by_initial_order_and_index_is_left_position():
    # Three agents; agent 2 starts leftmost. Agent 0 (middle) overtakes agent 1 on the right.
    t = np.array([0.0, 1.0])
    pos = np.array(
        [
            [[0.0, 0.0], [1.0, 0.5], [-1.0, 0.0]],
            [[2.0, 2.0], [1.0, 0.5], [-1.0, 0.0]],
        ]
    )
    b = Braid.from_trajectories(pos, t)
    assert b.agent_order == (2, 0, 1)
    # agent 0 (position 2) was left of agent 1 and has the larger v at crossing -> +2
    assert b.word == (2,)
    assert b.crossing_times == pytest.approx((0.5,))


def test_coincident_projection_raises_and_perturbation_resolves_it():
    t = np.array([0.0, 1.0, 2.0])
    pos = np.array(
        [
            [[0.0, 0.0], [0.0, 1.0]],  # same x at the first sample
            [[0.5, 0.0], [-0.5, 1.0]],
            [[1.0, 0.0], [-1.0, 1.0]],
        ]
    )
    with pytest.raises(CoincidentProjection, match="change the projection angle") as info:
        Braid.from_trajectories(pos, t)
    assert "agents 0 and 1" in str(info.value) and "sample 0" in str(info.value)
    b = Braid.from_trajectories(pos, t, perturb_on_coincidence=True)
    # at angle +1e-6 agent 0 (y=0) projects left of agent 1 (y=1); they exchange immediately
    assert b == Braid.from_trajectories(pos, t, angle=1e-6)
    assert b.agent_order == (0, 1) and len(b) == 1


def test_same_point_is_not_retried():
    t = np.array([0.0, 1.0])
    pos = np.array([[[0.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]]])
    with pytest.raises(CoincidentProjection, match="same point"):
        Braid.from_trajectories(pos, t, perturb_on_coincidence=True)


def test_meeting_at_a_crossing_is_an_error():
    t = np.array([0.0, 1.0])
    pos = np.array([[[-1.0, 0.0], [1.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]]])
    with pytest.raises(CoincidentProjection, match="meet at time 0.5"):
        Braid.from_trajectories(pos, t)


@pytest.mark.parametrize(
    "positions, times, pattern",
    [
        (np.zeros((3, 2)), np.arange(3.0), r"shape \(T, n, 2\)"),
        (np.zeros((3, 2, 2)), np.arange(2.0), r"times must have shape"),
        (np.array([[[0.0, 0.0], [1.0, np.nan]]]), [0.0], r"positions\[0, 1, 1\] = nan"),
        (np.zeros((2, 1, 2)), [0.0, 0.0], "strictly increasing"),
    ],
)
def test_bad_trajectory_inputs(positions, times, pattern):
    with pytest.raises(InvalidBraid, match=pattern):
        Braid.from_trajectories(positions, times)


def test_simultaneous_triple_crossing_is_a_half_twist():
    # u_i(t) = c_i (t - 1/2) with c = (2, 1, -1): all three pairs cross at t = 1/2 at u = 0,
    # at distinct v = 0, 1, 2 (the left strand always has the smaller v: negative crossings).
    t = np.array([0.0, 1.0])
    c = np.array([2.0, 1.0, -1.0])
    v = np.array([0.0, 1.0, 2.0])
    pos = np.stack([np.stack([c * (tk - 0.5), v], axis=1) for tk in t])
    b = Braid.from_trajectories(pos, t)
    assert len(b) == 3
    assert b.equivalent_to(Braid.half_twist(3, sign=-1))
    assert b.crossing_times == pytest.approx((0.5, 0.5, 0.5))


def test_disjoint_simultaneous_crossings():
    t = np.array([0.0, 1.0])
    start = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])
    end = np.array([[1.0, 0.0], [0.0, 1.0], [3.0, 0.0], [2.0, 1.0]])
    b = Braid.from_trajectories(np.stack([start, end]), t)
    assert sorted(b.word) == [-3, -1]
    assert b.equivalent_to(Braid(4, (-1, -3)))


# -- property tests on random piecewise-linear trajectories --------------------------------

trajectories = st.tuples(st.integers(2, 5), st.integers(2, 14), st.integers(0, 2**32 - 1))


def _random_trajectories(n: int, T: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    steps = rng.normal(scale=1.0, size=(T, n, 2))
    pos = np.cumsum(steps, axis=0) + rng.uniform(-3, 3, size=(1, n, 2))
    times = np.cumsum(rng.uniform(0.1, 1.0, size=T))
    return pos, times


@settings(max_examples=80, deadline=None)
@given(trajectories, st.floats(-math.pi, math.pi))
def test_from_trajectories_properties(spec, angle):
    pos, t = _random_trajectories(*spec)
    b = Braid.from_trajectories(pos, t, angle)
    n = pos.shape[1]
    c, s = math.cos(angle), math.sin(angle)
    u = c * pos[..., 0] + s * pos[..., 1]
    # strands: initial order; final order follows from the permutation
    assert b.agent_order == tuple(np.argsort(u[0]))
    p = b.permutation()
    final = tuple(b.agent_order[j] for j in np.argsort(p))
    assert final == tuple(np.argsort(u[-1]))
    # crossing times sorted inside the recording
    ct = np.asarray(b.crossing_times)
    assert len(ct) == len(b)
    assert np.all(np.diff(ct) >= 0) and (len(ct) == 0 or (ct[0] >= t[0] and ct[-1] <= t[-1]))
    # time reversal gives the inverse word
    rev = Braid.from_trajectories(pos[::-1], t[-1] - t[::-1], angle)
    assert rev.word == b.inverse().word
    # reflection across the projection line gives the mirror image
    normal = np.array([-s, c])
    reflected = pos - 2 * (pos @ normal)[..., None] * normal
    assert Braid.from_trajectories(reflected, t, angle).word == b.mirror().word
    assert b.complexity() >= 0.0 and n == b.n


@settings(max_examples=60, deadline=None)
@given(trajectories, st.data())
def test_splitting_trajectories_concatenates_braids(spec, data):
    pos, t = _random_trajectories(*spec)
    k = data.draw(st.integers(0, len(t) - 1))
    whole = Braid.from_trajectories(pos, t)
    first = Braid.from_trajectories(pos[: k + 1], t[: k + 1])
    second = Braid.from_trajectories(pos[k:], t[k:])
    # strands of the second part are numbered by the order at sample k
    assert first.agent_order == whole.agent_order
    assert (first * Braid(whole.n, second.word)).word == whole.word


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 40), st.integers(0, 2**32 - 1))
def test_two_agent_exponent_sum_matches_winding(T, seed):
    pos, t = _random_trajectories(2, T, seed)
    # refine samples so no relative half-turn happens between samples
    fine_t = np.linspace(t[0], t[-1], 20 * T)
    fine = np.stack([np.stack([np.interp(fine_t, t, pos[:, i, d]) for d in (0, 1)], -1) for i in (0, 1)], 1)
    b = Braid.from_trajectories(fine, fine_t)
    w = winding_numbers(fine)[0, 1]
    # each positive crossing is a clockwise half turn: w = -sum/2 + (endpoint part in (-1/2, 1/2))
    assert abs(w + sum(np.sign(b.word)) / 2) < 0.5 + 1e-9
