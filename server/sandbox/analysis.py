"""The live topology of a running sandbox: braid word, complexity, windings, passing sides.

Per step the cost is small and bounded:

* winding numbers are accumulated incrementally, ``O(n^2)`` per step, with the same formula as
  :func:`planners.topology.winding_numbers` (the sum over steps of the smallest rotation of
  ``d_ij = p_j - p_i``), so at any time they equal the kernel's value on the trajectory so far;
* the braid word is recomputed from the whole trajectory so far with the kernel's vectorised
  :meth:`planners.topology.Braid.from_trajectories` (measured: about 0.5 ms for 10 agents and
  300 samples), so it is exactly the kernel's braid; its complexity index is recomputed only
  when the word changes.

Projection: the kernel's default, :data:`planners.topology.DEFAULT_PROJECTION_ANGLE` (the x
axis), see :data:`planners.topology.PROJECTION`. Collisions are counted with the kernel's
:func:`planners.metrics.collision_onsets`, step by step, as :class:`planners.sim.Simulation`
records them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from planners.errors import SocnavError
from planners.export_mcap import crossing_agents
from planners.metrics import collision_onsets
from planners.topology import DEFAULT_PROJECTION_ANGLE, Braid, complexity
from server.sandbox.translate import rounded


@dataclass
class BraidState:
    """The braid of the trajectory so far.

    Attributes:
        braid: the kernel's braid (``None`` while it is undefined, see ``error``).
        word: its generators.
        complexity: its complexity index (``None`` while undefined).
        error: why the braid is undefined (e.g. two agents at the same point), else ``None``.
        crossings: one ``(time_s, agent_a, agent_b, generator)`` per generator: the agents that
            exchange places (``a`` was on the left of the projection line's order).
    """

    braid: Optional[Braid] = None
    word: tuple[int, ...] = ()
    complexity: Optional[float] = 0.0
    error: Optional[str] = None
    crossings: list[tuple[float, int, int, int]] = field(default_factory=list)


class LiveAnalysis:
    """Incremental topology of ``n`` agents' trajectories.

    Args:
        n: number of agents.
        start: ``(n, 2)`` positions at time 0, metres.
        radii: ``(n,)`` disc radii, metres (for counting collisions as the kernel does: a
            collision is the onset of two discs overlapping); without them none is counted.
    """

    def __init__(self, n: int, start: np.ndarray, radii: Optional[np.ndarray] = None) -> None:
        self.n = int(n)
        self._iu, self._ju = np.triu_indices(self.n, 1)
        self._winding = np.zeros(self._iu.size)
        self._last_positions = np.array(start, dtype=float)
        self._last_d = self._pair_offsets(self._last_positions)
        self._radii = None if radii is None else np.asarray(radii, dtype=float)
        #: collisions so far (onsets of overlap, as :class:`planners.sim.Simulation` counts them)
        self.collisions = 0
        self._cached_word: Optional[tuple[int, ...]] = ()
        self._cached_complexity: Optional[float] = 0.0
        self.state = BraidState()

    def _pair_offsets(self, positions: np.ndarray) -> np.ndarray:
        return positions[self._ju] - positions[self._iu]

    def advance(self, positions: np.ndarray) -> None:
        """Add the step to ``positions`` ``(n, 2)`` to the winding numbers (``O(n^2)``)."""
        positions = np.array(positions, dtype=float)
        d = self._pair_offsets(positions)
        prev = self._last_d
        cross = prev[:, 0] * d[:, 1] - prev[:, 1] * d[:, 0]
        dot = np.einsum("pc,pc->p", prev, d)
        # a pair at the same point has no relative angle: skip the step (the kernel refuses it)
        self._winding += np.where((cross == 0) & (dot == 0), 0.0, np.arctan2(cross, dot))
        self._last_d = d
        if self._radii is not None:
            step = np.stack([self._last_positions, positions])
            self.collisions += int(collision_onsets(step, self._radii).shape[0])
        self._last_positions = positions

    @property
    def winding(self) -> np.ndarray:
        """``(n, n)`` symmetric winding numbers so far, revolutions (counter-clockwise > 0)."""
        out = np.zeros((self.n, self.n))
        w = self._winding / (2.0 * math.pi)
        out[self._iu, self._ju] = w
        out[self._ju, self._iu] = w
        return out

    def pairs(self) -> list[dict[str, Any]]:
        """Each pair ``i < j``: winding ``w`` (revolutions) and passing side, JSON-ready.

        The side follows :func:`planners.topology.passing_side`: ``"left"`` for ``w > 0``
        (``j`` passes on ``i``'s left-hand side), ``"right"`` for ``w < 0``, ``"none"`` for 0.
        """
        w = self._winding / (2.0 * math.pi)
        sides = np.where(w > 0, "left", np.where(w < 0, "right", "none"))
        return [{"i": int(i), "j": int(j), "w": rounded(x, 4), "side": str(s)}
                for i, j, x, s in zip(self._iu.tolist(), self._ju.tolist(), w.tolist(),
                                      sides.tolist())]

    def update_braid(self, times: np.ndarray, positions: np.ndarray) -> BraidState:
        """Recompute the braid of ``positions`` ``(T, n, 2)`` sampled at ``times`` ``(T,)``."""
        try:
            braid = Braid.from_trajectories(positions, times, DEFAULT_PROJECTION_ANGLE,
                                            perturb_on_coincidence=True)
        except SocnavError as error:
            self.state = BraidState(braid=None, word=self.state.word, complexity=None,
                                    error=str(error), crossings=self.state.crossings)
            return self.state
        word = braid.word
        if word != self._cached_word:
            self._cached_word = word
            self._cached_complexity = float(complexity(word, braid.n)) if braid.n > 1 else 0.0
        self.state = BraidState(braid=braid, word=word, complexity=self._cached_complexity,
                                error=None, crossings=crossing_agents(braid))
        return self.state
