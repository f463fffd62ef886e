"""Pairwise winding numbers and passing sides."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.errors import InvalidBraid
from planners.topology import passing_side, winding_numbers


def _orbit(turns: float, samples: int = 200) -> np.ndarray:
    """Agent 1 orbits agent 0 (at the origin) counterclockwise by ``turns`` revolutions."""
    theta = np.linspace(0.0, 2 * math.pi * turns, samples)
    p1 = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return np.stack([np.zeros_like(p1), p1], axis=1)


@pytest.mark.parametrize("turns", [1.0, 2.5, -0.75, 0.0])
def test_orbit_winding(turns):
    w = winding_numbers(_orbit(turns))
    assert w[0, 1] == pytest.approx(turns, abs=1e-9)
    assert w[1, 0] == w[0, 1]  # symmetric
    assert np.all(np.diag(w) == 0)


def test_head_on_passing_sides():
    t = np.linspace(0.0, 1.0, 50)
    # i walks +x at y=-0.5, j walks -x at y=+0.5: j passes on i's left (both keep right)
    pi = np.stack([-5 + 10 * t, -0.5 + 0 * t], axis=1)
    pj = np.stack([5 - 10 * t, 0.5 + 0 * t], axis=1)
    pos = np.stack([pi, pj], axis=1)
    assert 0.4 < winding_numbers(pos, t)[0, 1] < 0.5
    assert passing_side(pos, 0, 1) == "left" and passing_side(pos, 1, 0) == "left"
    mirrored = pos * np.array([1.0, -1.0])
    assert passing_side(mirrored, 0, 1) == "right"
    still = np.stack([np.zeros((3, 2)), np.ones((3, 2))], axis=1)
    assert passing_side(still, 0, 1) == "none"


def test_errors():
    with pytest.raises(InvalidBraid, match="shape"):
        winding_numbers(np.zeros((4, 2)))
    with pytest.raises(InvalidBraid, match="same point at sample 1"):
        winding_numbers(np.array([[[0, 0], [1, 0]], [[0, 0], [0, 0]]], dtype=float))
    with pytest.raises(InvalidBraid, match="out of range"):
        passing_side(_orbit(1.0), 0, 2)
    with pytest.raises(InvalidBraid, match="distinct"):
        passing_side(_orbit(1.0), 1, 1)
    with pytest.raises(InvalidBraid, match="strictly increasing"):
        winding_numbers(_orbit(1.0, 3), times=[0.0, 1.0, 1.0])


@settings(max_examples=50, deadline=None)
@given(st.integers(2, 6), st.integers(2, 30), st.integers(0, 2**32 - 1), st.floats(-math.pi, math.pi))
def test_winding_is_rotation_invariant_additive_and_reversible(n, T, seed, phi):
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(scale=0.2, size=(T, n, 2)), axis=0) + rng.uniform(-5, 5, (1, n, 2))
    w = winding_numbers(pos)
    assert np.allclose(w, w.T)
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    assert np.allclose(winding_numbers(pos @ rot.T), w, atol=1e-9)
    assert np.allclose(winding_numbers(pos[::-1]), -w, atol=1e-12)
    k = T // 2
    assert np.allclose(winding_numbers(pos[: k + 1]) + winding_numbers(pos[k:]), w, atol=1e-12)
    # the net rotation equals the angle between the end vectors, modulo whole turns
    iu, ju = np.triu_indices(n, 1)
    d0, d1 = pos[0, ju] - pos[0, iu], pos[-1, ju] - pos[-1, iu]
    ang = (np.arctan2(d1[:, 1], d1[:, 0]) - np.arctan2(d0[:, 1], d0[:, 0])) / (2 * math.pi)
    frac = (w[iu, ju] - ang) % 1.0
    assert np.all(np.minimum(frac, 1 - frac) < 1e-9)
