"""Pairwise winding numbers of planar trajectories (thesis section 7.1.2).

For agents ``i`` and ``j`` the relative position ``d_ij(t) = p_j(t) - p_i(t)`` has polar angle
``theta_ij(t)``; the winding number is the real part of eq. (7.5),
``w_ij = (theta_ij(T) - theta_ij(0)) / (2 pi)``, with ``theta`` unwrapped along the samples.
Positive ``w`` is a counterclockwise relative rotation (in the world x-y frame, seen from
above). ``d_ji = -d_ij`` turns by the same angle, so the matrix is **symmetric**
(``w_ij = w_ji``) with a zero diagonal.

Relation to braids (see :data:`planners.topology.braids.POSITIVE_CROSSING`): a pair that
crosses once in projection with a positive generator exchanged clockwise, so its winding is
about ``-1/2``; a negative generator corresponds to about ``+1/2``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from planners.errors import InvalidBraid

__all__ = ["winding_numbers", "passing_side"]


def _check_positions(positions: np.ndarray, times: np.ndarray | None) -> np.ndarray:
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 2 or pos.shape[0] < 1:
        raise InvalidBraid(f"positions must have shape (T, n, 2) with T >= 1, got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        ti, ai, _ = (int(v) for v in np.argwhere(~np.isfinite(pos))[0])
        raise InvalidBraid(f"positions[{ti}, {ai}] is not finite: {pos[ti, ai].tolist()}")
    if times is not None:
        t = np.asarray(times, dtype=float)
        if t.shape != (pos.shape[0],):
            raise InvalidBraid(
                f"times must have shape ({pos.shape[0]},) to match positions, got {t.shape}"
            )
        if np.any(np.diff(t) <= 0):
            bad = int(np.argmax(np.diff(t) <= 0))
            raise InvalidBraid(f"times must be strictly increasing (times[{bad}] >= times[{bad + 1}])")
    return pos


def winding_numbers(positions: np.ndarray, times: np.ndarray | None = None) -> np.ndarray:
    """Pairwise winding numbers of ``n`` trajectories.

    The angle increment between consecutive samples is taken as the smallest rotation
    (``atan2(cross, dot)`` in ``(-pi, pi]``), so samples must be fine enough that no pair
    turns by half a revolution or more between two samples.

    Args:
        positions: shape ``(T, n, 2)``, metres, world frame.
        times: optional, shape ``(T,)``, seconds, strictly increasing; only validated (the
            winding number depends on the sequence of positions, not on the clock).

    Returns:
        Symmetric ``(n, n)`` float array of winding numbers (revolutions, counterclockwise
        positive), zero on the diagonal.

    Raises:
        InvalidBraid: bad shapes, non-finite values, or two agents at the same point (the
            relative angle is undefined there).
    """
    pos = _check_positions(positions, times)
    T, n, _ = pos.shape
    out = np.zeros((n, n))
    if n < 2 or T < 2:
        return out
    iu, ju = np.triu_indices(n, 1)
    d = pos[:, ju, :] - pos[:, iu, :]  # (T, P, 2)
    zero = np.all(d == 0.0, axis=2)
    if zero.any():
        k, p = (int(v) for v in np.argwhere(zero)[0])
        raise InvalidBraid(
            f"agents {iu[p]} and {ju[p]} are at the same point at sample {k}: "
            f"the winding number is undefined"
        )
    cross = d[:-1, :, 0] * d[1:, :, 1] - d[:-1, :, 1] * d[1:, :, 0]
    dot = np.sum(d[:-1] * d[1:], axis=2)
    w = np.arctan2(cross, dot).sum(axis=0) / (2.0 * np.pi)
    out[iu, ju] = w
    out[ju, iu] = w
    return out


def passing_side(positions: np.ndarray, i: int, j: int) -> Literal["left", "right", "none"]:
    """On which side of agent ``i`` agent ``j`` was passed, from the sign of ``w_ij``.

    Counterclockwise relative rotation (``w_ij > 0``) is ``"left"``: ``j`` stays on ``i``'s
    left-hand side while they pass (for two agents walking head-on this means both keep to the
    right, and by symmetry ``j`` also sees ``i`` on its left). Clockwise (``w_ij < 0``) is
    ``"right"``. Exactly zero winding returns ``"none"``.

    Args:
        positions: shape ``(T, n, 2)``, metres, world frame.
        i, j: distinct agent indices in ``0..n-1``.
    """
    pos = _check_positions(positions, None)
    n = pos.shape[1]
    for name, k in (("i", i), ("j", j)):
        if not 0 <= int(k) < n:
            raise InvalidBraid(f"agent index {name}={k} is out of range 0..{n - 1}")
    if int(i) == int(j):
        raise InvalidBraid(f"passing_side needs two distinct agents, got i=j={i}")
    w = winding_numbers(pos[:, [int(i), int(j)], :])[0, 1]
    if w > 0:
        return "left"
    if w < 0:
        return "right"
    return "none"
