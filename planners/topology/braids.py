"""Braids on ``n`` strands: words in Artin generators, and braids extracted from trajectories.

Generators: ``+i`` is ``sigma_i`` and ``-i`` is ``sigma_i^-1`` for ``1 <= i <= n-1``; ``sigma_i``
exchanges the strands at positions ``i`` and ``i+1`` (1-based, counted along the projection
line in increasing projected coordinate). Words are read left to right in time: the first
generator is the earliest crossing.

The projection and the sign convention are BraidLab's ``braid(XY, projang)`` (and match its
loop action, so complexities agree with BraidLab's ``complexity``):
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from planners.errors import CoincidentProjection, InvalidBraid
from planners.topology import dynnikov

__all__ = ["Braid", "DEFAULT_PROJECTION_ANGLE", "POSITIVE_CROSSING", "PROJECTION",
           "PERTURBATION_ANGLES"]

#: The projection angle every braid of the project uses unless told otherwise, radians: the
#: x axis, as in the thesis (BraidLab's ``braid(XY, 0)``). See :data:`PROJECTION`.
DEFAULT_PROJECTION_ANGLE = 0.0

#: The projection used by :meth:`Braid.from_trajectories` (defined once, here).
PROJECTION = (
    "World coordinates (x, y) are rotated by -angle, angle in radians measured "
    "counterclockwise from the x axis: u = cos(angle) x + sin(angle) y is the coordinate "
    "along the projection line and v = -sin(angle) x + cos(angle) y the orthogonal one. "
    "angle=0 projects onto x. Time is the braid's vertical axis; strands are numbered by "
    "increasing u at the first sample."
)

#: The sign convention of a crossing (defined once, here; BraidLab's, GenRotDir = 1).
POSITIVE_CROSSING = (
    "A crossing of two adjacent strands is sigma_i (+i) when the strand that was on the "
    "left (smaller u) just before the crossing has the larger orthogonal coordinate v at "
    "the crossing time, and sigma_i^-1 (-i) when it has the smaller v. Equivalently "
    "sigma_i is a clockwise exchange of the two agents in the (u, v) plane seen from above "
    "(v to the left of the direction of u): the left agent passes on the +v side. "
    "i is the 1-based position of the left strand in the order just before the crossing. "
    "Depth: drawn with u to the right and time upward (a viewer on the -v side of the "
    "right-handed (u, v, t) frame), the left strand of a positive crossing passes behind; "
    "BraidLab's plots and the thesis's wording (section 3.1.2.1: the left string passes "
    "over) draw sigma_i with the opposite depth direction. Only the coordinate rule above "
    "is normative."
)

#: Angle offsets (radians) tried, in this order, by ``perturb_on_coincidence=True``.
PERTURBATION_ANGLES: tuple[float, ...] = tuple(
    s * k * 1e-6 for k in (1, 2, 3, 5, 8, 13, 21, 34) for s in (1, -1)
)

__doc__ = (__doc__ or "") + f"\n* Projection: {PROJECTION}\n* Sign: {POSITIVE_CROSSING}\n"


def _validate_word(n: int, word: Iterable[int]) -> tuple[int, ...]:
    out = []
    for pos, g in enumerate(word):
        if isinstance(g, (bool, np.bool_)) or not isinstance(g, (int, np.integer)):
            if isinstance(g, (float, np.floating)) and float(g).is_integer():
                g = int(g)
            else:
                raise InvalidBraid(
                    f"generator word[{pos}]={g!r} is not an integer (braid on n={n} strands)"
                )
        g = int(g)
        if g == 0 or abs(g) >= n:
            raise InvalidBraid(
                f"generator word[{pos}]={g} is invalid for a braid on n={n} strands: "
                f"generators must be nonzero with 1 <= |g| <= {n - 1}"
            )
        out.append(g)
    return tuple(out)


@dataclass(frozen=True)
class Braid:
    """An immutable braid word on ``n`` strands.

    Attributes:
        n: number of strands (``>= 1``).
        word: generators, a tuple of nonzero ints ``+-i`` with ``1 <= i <= n-1``.
        crossing_times: optional, one time (seconds, the trajectories' clock) per generator,
            present on braids built by :meth:`from_trajectories`; not part of equality.
        agent_order: optional, the agent index of each strand (strand ``k`` starts at
            position ``k``); present on braids built from trajectories or scenarios; not
            part of equality.

    ``==`` and ``hash`` compare ``(n, word)`` literally (no reduction, no braid relations):
    use :meth:`equivalent_to` for equality in the braid group.
    """

    n: int
    word: tuple[int, ...] = ()
    crossing_times: tuple[float, ...] | None = field(default=None, compare=False)
    agent_order: tuple[int, ...] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        n = self.n
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InvalidBraid(f"number of strands n must be an integer >= 1, got n={n!r}")
        object.__setattr__(self, "n", int(n))
        object.__setattr__(self, "word", _validate_word(int(n), self.word))
        if self.crossing_times is not None:
            times = tuple(float(t) for t in self.crossing_times)
            if len(times) != len(self.word):
                raise InvalidBraid(
                    f"crossing_times has {len(times)} entries but the word has "
                    f"{len(self.word)} generators"
                )
            object.__setattr__(self, "crossing_times", times)
        if self.agent_order is not None:
            order = tuple(int(a) for a in self.agent_order)
            if len(order) != self.n or len(set(order)) != self.n:
                raise InvalidBraid(
                    f"agent_order={order} must list {self.n} distinct agent indices"
                )
            object.__setattr__(self, "agent_order", order)

    # -- constructors -------------------------------------------------------------------

    @classmethod
    def identity(cls, n: int) -> Braid:
        """The trivial braid ``e`` on ``n`` strands."""
        return cls(n, ())

    @classmethod
    def half_twist(cls, n: int, sign: int = 1) -> Braid:
        """Garside's half twist ``Delta = (s1)(s2 s1)...(s_{n-1}...s1)`` (or its mirror)."""
        if sign not in (1, -1):
            raise InvalidBraid(f"sign must be +1 or -1, got sign={sign!r}")
        word = [sign * i for k in range(1, n) for i in range(k, 0, -1)]
        return cls(n, tuple(word))

    @classmethod
    def from_trajectories(
        cls,
        positions: np.ndarray,
        times: np.ndarray | Sequence[float],
        angle: float = DEFAULT_PROJECTION_ANGLE,
        *,
        perturb_on_coincidence: bool = False,
    ) -> Braid:
        """The braid of sampled planar trajectories (BraidLab ``braid(XY, projang)``).

        See :data:`PROJECTION` and :data:`POSITIVE_CROSSING`. Between consecutive samples
        agents move on straight lines; a crossing is a sign change of the projected
        difference ``u_j - u_i`` of a pair, timed by linear interpolation, its sign taken
        from the interpolated orthogonal coordinates. Crossings are applied in time order;
        within one sample interval, crossings whose computed times tie are applied in the
        first order in which each one exchanges adjacent strands.

        Args:
            positions: shape ``(T, n, 2)``, metres in the world frame; ``positions[t, i]`` is
                agent ``i`` at ``times[t]``.
            times: shape ``(T,)``, seconds, strictly increasing.
            angle: projection line angle in radians (counterclockwise from the x axis).
            perturb_on_coincidence: when two agents have exactly equal projected coordinates
                at a sample, retry at ``angle + d`` for ``d`` in :data:`PERTURBATION_ANGLES`.

        Returns:
            The braid, with ``crossing_times`` (seconds) and ``agent_order`` (the agent
            index of each strand: agents sorted by initial projected coordinate).

        Raises:
            InvalidBraid: bad shapes, non-finite values, non-increasing times, or crossings
                that cannot be ordered as adjacent transpositions.
            CoincidentProjection: equal projected coordinates at a sample (the message asks
                to change the angle), or two agents at the same point.
        """
        pos, t = _check_trajectories(positions, times)
        try:
            return _braid_at_angle(pos, t, float(angle))
        except CoincidentProjection as exc:
            if not perturb_on_coincidence or not getattr(exc, "retryable", False):
                raise
            first = exc
        for d in PERTURBATION_ANGLES:
            try:
                return _braid_at_angle(pos, t, float(angle) + d)
            except CoincidentProjection as exc:
                if not getattr(exc, "retryable", False):
                    raise
        raise CoincidentProjection(
            f"{first} (also at every perturbed angle angle+d, |d| <= "
            f"{max(abs(d) for d in PERTURBATION_ANGLES):g} rad; choose another angle)"
        )

    # -- group operations ---------------------------------------------------------------

    def __mul__(self, other: Braid) -> Braid:
        """Product ``self * other``: ``self`` first, then ``other`` (word concatenation)."""
        if not isinstance(other, Braid):
            return NotImplemented
        if other.n != self.n:
            raise InvalidBraid(
                f"cannot multiply braids on n={self.n} and n={other.n} strands"
            )
        return Braid(self.n, self.word + other.word)

    def inverse(self) -> Braid:
        """The inverse braid (reversed word, signs flipped)."""
        return Braid(self.n, tuple(-g for g in reversed(self.word)))

    def __invert__(self) -> Braid:
        return self.inverse()

    def __pow__(self, k: int) -> Braid:
        if not isinstance(k, (int, np.integer)):
            return NotImplemented
        base = self if k >= 0 else self.inverse()
        return Braid(self.n, base.word * abs(int(k)))

    def __len__(self) -> int:
        return len(self.word)

    def reduced(self) -> Braid:
        """Free reduction: cancel adjacent ``g, -g`` pairs until none remain."""
        stack: list[int] = []
        for g in self.word:
            if stack and stack[-1] == -g:
                stack.pop()
            else:
                stack.append(g)
        return Braid(self.n, tuple(stack))

    def mirror(self) -> Braid:
        """Mirror image: every generator's sign flipped (same complexity)."""
        return Braid(self.n, tuple(-g for g in self.word), self.crossing_times, self.agent_order)

    def permutation(self) -> tuple[int, ...]:
        """The permutation induced on strand positions, 0-based.

        Returns ``p`` with ``p[k]`` = final position of the strand that starts at position
        ``k`` (the thesis's ``X_k(1) = p(k)``, shifted to 0-based). The final order of
        agents is ``[agent_order[j] for j in argsort(p)]``.
        """
        order = list(range(self.n))  # order[pos] = starting position of the strand there
        for g in self.word:
            i = abs(g)
            order[i - 1], order[i] = order[i], order[i - 1]
        p = [0] * self.n
        for pos, strand in enumerate(order):
            p[strand] = pos
        return tuple(p)

    # -- invariants ---------------------------------------------------------------------

    def loop_coordinates(self) -> np.ndarray:
        """Dynnikov coordinates of ``self . E`` (BraidLab ``loopcoords``), shape ``(2(n-1),)``."""
        return dynnikov.act(self.word, self.n)

    def equivalent_to(self, other: Braid) -> bool:
        """Equality in the braid group ``B_n``.

        Compares the loop coordinates of the images of BraidLab's ``loop(n)`` (a nested
        generating set of the fundamental group with a basepoint puncture). This action is
        faithful (Dehornoy-Dynnikov-Rolfsen-Wiest, *Ordering braids*, ch. on Dynnikov
        coordinates), so it is a complete invariant: equal coordinates iff equal braids.
        """
        if not isinstance(other, Braid) or other.n != self.n:
            return False
        if self.word == other.word:
            return True
        return bool(np.array_equal(self.loop_coordinates(), other.loop_coordinates()))

    def complexity(self) -> float:
        """Dynnikov-Wiest complexity index, base 2 (see :func:`dynnikov.complexity`)."""
        return dynnikov.complexity(self.word, self.n)

    def entropy(self, iterations: int = 100) -> float:
        """Topological entropy estimate, nats per period (see :func:`dynnikov.entropy`)."""
        return dynnikov.entropy(self.word, self.n, iterations=iterations)

    def __str__(self) -> str:
        return "< " + " ".join(str(g) for g in self.word) + " >" if self.word else "< e >"


# -- trajectories -------------------------------------------------------------------------


def _check_trajectories(positions: np.ndarray, times: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    try:
        pos = np.asarray(positions, dtype=float)
        t = np.asarray(times, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidBraid(f"positions/times must be numeric arrays: {exc}") from None
    if pos.ndim != 3 or pos.shape[2] != 2 or pos.shape[0] < 1 or pos.shape[1] < 1:
        raise InvalidBraid(f"positions must have shape (T, n, 2) with T, n >= 1, got {pos.shape}")
    if t.shape != (pos.shape[0],):
        raise InvalidBraid(
            f"times must have shape (T,) = ({pos.shape[0]},) to match positions, got {t.shape}"
        )
    if not np.all(np.isfinite(pos)):
        ti, ai, ci = (int(v) for v in np.argwhere(~np.isfinite(pos))[0])
        raise InvalidBraid(
            f"positions[{ti}, {ai}, {ci}] = {float(pos[ti, ai, ci])} is not finite "
            f"(sample {ti}, agent {ai})"
        )
    if not np.all(np.isfinite(t)):
        bad = int(np.argwhere(~np.isfinite(t))[0][0])
        raise InvalidBraid(f"times[{bad}] = {float(t[bad])} is not finite")
    steps = np.diff(t)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise InvalidBraid(
            f"times must be strictly increasing: times[{bad}]={float(t[bad])} >= "
            f"times[{bad + 1}]={float(t[bad + 1])}"
        )
    return pos, t


def _coincidence(message: str, retryable: bool) -> CoincidentProjection:
    exc = CoincidentProjection(message)
    exc.retryable = retryable  # type: ignore[attr-defined]
    return exc


@functools.lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, read-only and cached (data generation asks for it once per
    window: 11 % of its time)."""
    iu, ju = np.triu_indices(n, 1)
    iu.flags.writeable = False
    ju.flags.writeable = False
    return iu, ju


def _braid_at_angle(pos: np.ndarray, t: np.ndarray, angle: float) -> Braid:
    """Braid of checked trajectories ``pos`` (T, n, 2) at ``t`` (T,) for one projection angle."""
    T, n, _ = pos.shape
    c, s = math.cos(angle), math.sin(angle)
    u = c * pos[:, :, 0] + s * pos[:, :, 1]  # (T, n) along the projection line
    v = -s * pos[:, :, 0] + c * pos[:, :, 1]  # (T, n) orthogonal coordinate
    iu, ju = _pairs(n)  # pairs (i < j), P = n(n-1)/2
    du = u[:, ju] - u[:, iu]  # (T, P)
    dv = v[:, ju] - v[:, iu]
    zero = du == 0.0
    if zero.any():
        same = zero & (dv == 0.0)
        if same.any():
            k, p = (int(x) for x in np.argwhere(same)[0])
            raise _coincidence(
                f"agents {iu[p]} and {ju[p]} are at the same point {pos[k, iu[p]].tolist()} at "
                f"sample {k} (time {float(t[k]):g} s): the braid is undefined",
                retryable=False,
            )
        k, p = (int(x) for x in np.argwhere(zero)[0])
        raise _coincidence(
            f"agents {iu[p]} and {ju[p]} have the same projected coordinate at sample {k} "
            f"(time {float(t[k]):g} s) for the projection angle {angle!r} rad; change the projection "
            f"angle (or pass perturb_on_coincidence=True)",
            retryable=True,
        )
    order0 = np.argsort(u[0], kind="stable")
    if n < 2 or T < 2:
        return Braid(n, (), crossing_times=(), agent_order=tuple(int(a) for a in order0))
    positive = du > 0.0
    ks, ps = np.nonzero(positive[1:] != positive[:-1])  # crossing in interval [t_k, t_k+1]
    if ks.size == 0:
        return Braid(n, (), crossing_times=(), agent_order=tuple(int(a) for a in order0))
    d0, d1 = du[ks, ps], du[ks + 1, ps]
    frac = d0 / (d0 - d1)  # in (0, 1): linear interpolation of the zero of u_j - u_i
    tc = t[ks] + frac * (t[ks + 1] - t[ks])
    dvc = dv[ks, ps] + frac * (dv[ks + 1, ps] - dv[ks, ps])  # v_j - v_i at the crossing
    i_left_before = d0 > 0.0  # u_j > u_i before the crossing: i is on the left
    left = np.where(i_left_before, iu[ps], ju[ps])
    right = np.where(i_left_before, ju[ps], iu[ps])
    v_left_minus_right = np.where(i_left_before, -dvc, dvc)
    met = v_left_minus_right == 0.0
    if met.any():
        q = int(np.argmax(met))
        raise _coincidence(
            f"agents {left[q]} and {right[q]} meet at time {float(tc[q]):g} s (linear interpolation "
            f"between samples {ks[q]} and {ks[q] + 1}): the crossing sign is undefined",
            retryable=False,
        )
    sign = np.where(v_left_minus_right > 0.0, 1, -1)
    idx = np.lexsort((tc, ks))
    return _sequence_crossings(
        n, order0, ks[idx], tc[idx], left[idx], right[idx], sign[idx]
    )


def _sequence_crossings(
    n: int,
    order0: np.ndarray,
    ks: np.ndarray,
    tc: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    sign: np.ndarray,
) -> Braid:
    """Turn time-sorted pair crossings into generators by tracking the order of agents."""
    order = [int(a) for a in order0]
    where = [0] * n
    for p, a in enumerate(order):
        where[a] = p
    word: list[int] = []
    times: list[float] = []
    ks_l, tc_l = ks.tolist(), tc.tolist()
    left_l, right_l, sign_l = left.tolist(), right.tolist(), sign.tolist()
    m = len(ks_l)
    start = 0
    while start < m:
        stop = start + 1
        while stop < m and ks_l[stop] == ks_l[start]:
            stop += 1
        pending = list(range(start, stop))
        while pending:
            for slot, q in enumerate(pending):
                pl, pr = where[left_l[q]], where[right_l[q]]
                if pr == pl + 1:
                    break
            else:
                q = pending[0]
                raise InvalidBraid(
                    f"crossing of agents {left_l[q]} and {right_l[q]} at time {tc_l[q]:g} s "
                    f"(samples {ks_l[q]}-{ks_l[q] + 1}) is not between adjacent strands "
                    f"(order {order}); sample the trajectories more finely or change the angle"
                )
            pending.pop(slot)
            a, b = left_l[q], right_l[q]
            order[pl], order[pr] = b, a
            where[a], where[b] = pr, pl
            word.append(sign_l[q] * (pl + 1))
            times.append(tc_l[q])
        start = stop
    return Braid(
        n,
        tuple(word),
        crossing_times=tuple(times),
        agent_order=tuple(int(a) for a in order0),
    )
