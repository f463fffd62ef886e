"""Loop coordinates, generator action, complexity index and entropy."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import InvalidBraid, SocnavError
from planners.topology import (
    Braid,
    act,
    complexity,
    curve_diagram_norm,
    entropy,
    intersections_with_axis,
    log2_int,
    loop_coordinates_of_E,
)


def words(n_min: int = 3, n_max: int = 7, max_len: int = 25):
    """(n, word) pairs with valid generators."""
    return st.integers(n_min, n_max).flatmap(
        lambda n: st.tuples(
            st.just(n),
            st.lists(
                st.integers(1, n - 1).flatmap(lambda i: st.sampled_from((i, -i))),
                max_size=max_len,
            ),
        )
    )


# -- reference values --------------------------------------------------------------------


@pytest.mark.parametrize(
    "word, expected",
    [
        ((), 0.0),  # Fig. 5.3a: e
        ((-1,), 1.0),  # Fig. 5.3b: sigma_1^-1
        ((-2, -1), math.log2(3)),  # Fig. 5.3c: sigma_2^-1 sigma_1^-1 = 1.5850
        ((2, -1), 2.0),  # Fig. 5.3d: sigma_2 sigma_1^-1
    ],
)
def test_thesis_figure_5_3_values(word, expected):
    assert complexity(word, 3) == pytest.approx(expected, abs=1e-12)
    assert f"{complexity(word, 3):.4f}" == f"{expected:.4f}"


def test_canonical_loop_E_coordinates_and_norm():
    for n in range(2, 9):
        e = loop_coordinates_of_E(n)
        assert e.dtype == np.int64 and e.shape == (2 * (n - 1),)
        assert np.all(e[: n - 1] == 0) and np.all(e[n - 1 :] == -1)
        # BraidLab: intaxis(loop(n)) = 2(n-1); the curve diagram norm ||E|| = n-1.
        assert intersections_with_axis(e) == 2 * (n - 1)
        assert curve_diagram_norm((), n) == n - 1
    assert loop_coordinates_of_E(1).shape == (0,)


def _fib(count: int) -> list[int]:
    f = [1, 1]
    while len(f) < count:
        f.append(f[-1] + f[-2])
    return f


def test_powers_match_dynnikov_wiest_closed_forms():
    """Closed forms for (s2^-1 s1)^k and (s2 s1)^k on 3 strands (as in BraidLab's DW check)."""
    F = _fib(2 * 80 + 3)
    for k in range(0, 80):
        assert curve_diagram_norm((-2, 1) * k, 3) == 2 * (F[2 * k + 2] - 1)
        assert curve_diagram_norm((2, 1) * k, 3) == 2 * ((4 * k - 1) // 3) + 4


def test_exact_for_long_words_beyond_int64():
    # (s1 s2^-1)^k grows like phi^(2k): k = 200 needs ~ 280 bits.
    k = 200
    coords = act((1, -2) * k, 3)
    assert coords.dtype == object
    assert max(abs(int(c)) for c in coords) > 2**200
    # exact integers: acting with the inverse returns E exactly
    back = act((2, -1) * k, 3, coords)
    assert back.dtype == np.int64
    assert np.array_equal(back, loop_coordinates_of_E(3))
    # complexity of a power grows linearly with slope log2(phi^2) per period
    c1, c2 = complexity((1, -2) * 100, 3), complexity((1, -2) * 200, 3)
    slope = (c2 - c1) / 100
    assert slope == pytest.approx(2 * math.log2((1 + 5**0.5) / 2), rel=1e-9)


def test_log2_int_big_and_small():
    assert log2_int(1) == 0.0
    assert log2_int(1024) == 10.0
    big = 3 * 2**5000
    assert log2_int(big) == pytest.approx(5000 + math.log2(3), rel=1e-15)
    with pytest.raises(ValueError):
        log2_int(0)


def test_act_validates_generators_and_coords():
    with pytest.raises(InvalidBraid, match=r"word\[1\]=3.*\|g\| <= 2"):
        act((1, 3), 3)
    with pytest.raises(InvalidBraid, match="word\\[0\\]=0"):
        complexity((0,), 4)
    with pytest.raises(InvalidBraid, match="even length"):
        act((1,), 3, [0, 0, -1])
    with pytest.raises(SocnavError):
        complexity((1,), 1)


@settings(max_examples=60, deadline=None)
@given(st.integers(3, 6).flatmap(
    lambda n: st.tuples(st.just(n), st.lists(st.integers(-50, 50), min_size=2 * n - 4, max_size=2 * n - 4))
))
def test_relations_on_arbitrary_loops_without_basepoint(n_coords):
    """Every integer vector is a valid multiloop; on N = n punctures the last rule is used."""
    n, coords = n_coords
    if not any(coords):
        coords[0] = 1
    last = n - 1
    assert np.array_equal(act((last, -last), n, coords), np.array(coords))
    assert np.array_equal(act((-last, last), n, coords), np.array(coords))
    assert np.array_equal(act((last - 1, last, last - 1), n, coords),
                          act((last, last - 1, last), n, coords))
    assert np.array_equal(act((-1, -2, -1), n, coords), act((-2, -1, -2), n, coords))


# -- group properties ----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(words())
def test_braid_times_inverse_is_identity(nw):
    n, w = nw
    b = Braid(n, w)
    assert np.array_equal(act((b * ~b).word, n), loop_coordinates_of_E(n))
    assert complexity((b * ~b).word, n) == 0.0
    assert complexity((~b * b).word, n) == 0.0


@settings(max_examples=60, deadline=None)
@given(words(n_min=4), st.data())
def test_far_commutation_relation(nw, data):
    n, w = nw
    i = data.draw(st.integers(1, n - 1))
    j = data.draw(st.integers(1, n - 1).filter(lambda j: abs(j - i) > 1))
    si, sj = data.draw(st.sampled_from((1, -1))), data.draw(st.sampled_from((1, -1)))
    prefix = list(w)
    left = prefix + [si * i, sj * j]
    right = prefix + [sj * j, si * i]
    assert np.array_equal(act(left, n), act(right, n))


@settings(max_examples=60, deadline=None)
@given(words(), st.data())
def test_braid_relation(nw, data):
    n, w = nw
    i = data.draw(st.integers(1, n - 2))
    e = data.draw(st.sampled_from((1, -1)))
    suffix = data.draw(st.lists(st.integers(1, n - 1), max_size=5))
    left = list(w) + [e * i, e * (i + 1), e * i] + suffix
    right = list(w) + [e * (i + 1), e * i, e * (i + 1)] + suffix
    assert np.array_equal(act(left, n), act(right, n))
    assert complexity(left, n) == complexity(right, n)


@settings(max_examples=40, deadline=None)
@given(words())
def test_complexity_nonnegative_and_mirror_invariant(nw):
    n, w = nw
    c = complexity(w, n)
    assert c >= 0.0
    assert c == pytest.approx(complexity([-g for g in w], n), abs=1e-12)


# -- entropy -------------------------------------------------------------------------------


def test_entropy_of_pseudo_anosov_and_reducible_braids():
    golden2 = math.log((3 + 5**0.5) / 2)
    assert entropy((1, -2), 3) == pytest.approx(golden2, abs=1e-6)
    assert entropy((1, -2, 1, -2), 3) == pytest.approx(2 * golden2, abs=1e-6)
    assert entropy((1,), 3) == 0.0
    assert entropy((1, 2), 3) == 0.0  # finite order (periodic)
    assert entropy((), 4) == 0.0
