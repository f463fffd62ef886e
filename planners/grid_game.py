"""The discrete coordination game of thesis section 3.4: SCN (Algorithm 2) against GREEDY (Algorithm 3).

Setup (section 3.4.1). ``n`` agents on a square grid of ``size x size`` tiles (the thesis: 6 x 6),
tile centres at integer coordinates ``(x, y)``, ``0 <= x, y < size`` (unit: one tile). Agent ``i``
starts on side :data:`SIDE_OF_AGENT` ``[i]`` (bottom, left, top, right) and goes to a tile of the
opposite side; the tiles along the two sides are drawn uniformly at random (the space of
``size^n x size^n`` scenarios of the thesis), rejecting draws whose starts or whose goals lie on
the same or on neighbouring tiles (two goals on neighbouring tiles deadlock by the rule below:
the second agent could never step next to the first, who stays at its goal).

Rounds are simultaneous. **Action sets** (:data:`ACTION_SETS`):

* ``"thesis"`` (the default, section 3.4.1: an action "corresponds to a neighboring, unoccupied
  square"): the 8 neighbouring tiles (straight and diagonal) that pass the collision check; an
  agent stays on its tile only when none of them does (it has nothing else to do).
* ``"stay"`` (a NAMED VARIANT, ours, the rule of earlier versions): staying is always allowed
  besides the free neighbouring tiles. Two agents that meet head-on then freeze GREEDY for
  ever (every forward tile is forbidden and staying beats a sideways step on distance).

**Collision check** (shared by both planners, :func:`collision_free_moves`): a move must stay on
the grid, and its target tile must not be a tile occupied by another agent nor a tile adjacent
(8-neighbourhood) to one. Since every agent moves at most one tile, two agents can then never
land on one tile or swap tiles in the same round. Agents at their goals stay there (and keep
occupying their tile) until the game ends.

* **GREEDY** (Algorithm 3): among the collision-free actions, the one of least efficiency cost
  ``E`` (the length of the shortest path from the target tile to the goal: the Chebyshev
  distance, diagonal moves allowed).
* **SCN** (Algorithm 2): reactive agents ``R`` are the other agents still travelling that lie
  ahead (a positive coordinate along the planning agent's direction of travel, the inward normal
  of its starting side). With ``R`` empty it acts as GREEDY; otherwise it minimises
  ``u(a) = lam E(a) + (1 - lam) C(a)`` (eq. 3.22) with ``C`` the entropy (eq. 3.23, bits) of the
  analytic belief of :mod:`planners.topology.inference` over the planning agent and ``R``,
  evaluated on the state augmented with the action (``Xi^+``): the planning agent at the
  target tile with the action as its velocity, the others where they are with their last
  displacement as velocity. The candidate strategies are planned once per decision from the
  current order (Get_Strategies), with ``K`` Yen paths per final order; the landmarks ``D`` are
  all agents' goals (a planning agent does not know who goes where), eq. 3.14's path metric is
  the grid's (Chebyshev). Each agent projects on the line parallel to its starting side, in
  its frame (``y`` towards its goal side, ``x`` to its right), as the thesis did.

Exact cost ties are broken uniformly at random with the game's generator (both planners).
Entropy is recorded for every agent and round with SCN's inference for both planners (section
3.4.2: "we computed what their belief would be if they had access to the inference mechanism
of SCN agents"): after each round, from each agent's perspective, on the current state with the
displacements just made as velocities; 0 for an agent at its goal or with no agent ahead (its
only strategy is then the trivial braid).

**Outcomes** (:meth:`GameRecord.outcome`): a game is *completed* when every agent is at its goal
within ``max_rounds`` rounds; an unfinished game is a *deadlock* when no agent moved during its
last :data:`FROZEN_ROUNDS` rounds (with the thesis' actions a round without a move means no agent
had a free square, so the state never changes again), otherwise a *livelock* (agents keep
moving without all arriving). The thesis discards deadlocks and does not define livelocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.topology.inference import DEFAULT_SWAP_EPS, analytic_belief
from planners.topology.strategies import DEFAULT_K

__all__ = [
    "ACTION_SETS",
    "FROZEN_ROUNDS",
    "GRID_SIZE",
    "GameRecord",
    "GridScenario",
    "MOVES",
    "PLANNERS",
    "SIDE_OF_AGENT",
    "collision_free_moves",
    "play_game",
    "sample_grid_scenario",
]

#: Tiles per side (thesis: 6).
GRID_SIZE = 6
#: Starting side of agent ``i`` (0 bottom, 1 left, 2 top, 3 right), cycled for ``n > 4``.
SIDE_OF_AGENT = (0, 1, 2, 3)
#: Inward normal (direction of travel) of each side.
SIDE_NORMALS = np.array([[0, 1], [1, 0], [0, -1], [-1, 0]])
#: The 9 actions: stay, then the 8 neighbouring tiles, ``(9, 2)`` int displacements.
MOVES = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]])
#: The action sets: ``"thesis"`` (default: stay only when no neighbouring square is free) and the
#: named variant ``"stay"`` (ours: staying always allowed).
ACTION_SETS = ("thesis", "stay")
#: An unfinished game whose last this many rounds moved no agent is a deadlock (else a livelock).
FROZEN_ROUNDS = 10
#: The planners of the game.
PLANNERS = ("scn", "greedy")
#: lambda of eq. 3.22 in the thesis' game (section 3.4.2).
GAME_LAMBDA = 0.2


@dataclass(frozen=True)
class GridScenario:
    """One game: ``starts`` and ``goals`` ``(n, 2)`` int tiles, ``sides`` ``(n,)``, grid ``size``."""

    starts: np.ndarray
    goals: np.ndarray
    sides: np.ndarray
    size: int = GRID_SIZE

    @property
    def n(self) -> int:
        return int(self.starts.shape[0])

    @property
    def headings(self) -> np.ndarray:
        """``(n, 2)`` each agent's direction of travel (the inward normal of its side)."""
        return SIDE_NORMALS[self.sides]

    @property
    def projection_angles(self) -> np.ndarray:
        """``(n,)`` radians: each agent's frame x axis (parallel to its side, to its right)."""
        h = self.headings
        return np.arctan2(h[:, 1], h[:, 0]) - math.pi / 2

    def to_dict(self) -> dict:
        return {"starts": self.starts.tolist(), "goals": self.goals.tolist(),
                "sides": self.sides.tolist(), "size": self.size}


def _side_tiles(side: int, size: int) -> np.ndarray:
    t = np.arange(size)
    last = size - 1
    return {0: np.stack([t, np.zeros_like(t)], 1), 1: np.stack([np.zeros_like(t), t], 1),
            2: np.stack([t, np.full_like(t, last)], 1), 3: np.stack([np.full_like(t, last), t], 1)}[side]


def _spread(tiles: np.ndarray) -> bool:
    d = np.abs(tiles[:, None, :] - tiles[None, :, :]).max(axis=2)
    np.fill_diagonal(d, 99)
    return bool(d.min() >= 2)


def sample_grid_scenario(n: int, rng: np.random.Generator, *, size: int = GRID_SIZE) -> GridScenario:
    """Draw a game: agent ``i`` from a random tile of side ``SIDE_OF_AGENT[i % 4]`` to a random tile
    of the opposite side; starts (and goals) pairwise at Chebyshev distance ``>= 2``."""
    sides = np.array([SIDE_OF_AGENT[i % 4] for i in range(n)])
    for _ in range(10_000):
        starts = np.array([_side_tiles(s, size)[rng.integers(size)] for s in sides])
        goals = np.array([_side_tiles((s + 2) % 4, size)[rng.integers(size)] for s in sides])
        if _spread(starts) and _spread(goals):
            return GridScenario(starts=starts, goals=goals, sides=sides, size=size)
    raise ValueError(f"no valid scenario of {n} agents on a {size} x {size} grid")


def collision_free_moves(positions: np.ndarray, size: int, actions: str = "thesis") -> np.ndarray:
    """The shared collision check: ``(n, 9)`` bool, which of :data:`MOVES` each agent may take.

    Args:
        positions: ``(n, 2)`` int tiles of all agents (the state at the start of the round).
        size: tiles per side.
        actions: one of :data:`ACTION_SETS`; ``"thesis"``: staying (column 0) only for an agent
            with no free neighbouring tile; ``"stay"``: staying always allowed.
    """
    if actions not in ACTION_SETS:
        raise ValueError(f"unknown action set {actions!r}; use one of {ACTION_SETS}")
    n = positions.shape[0]
    targets = positions[:, None, :] + MOVES[None, :, :]  # (n, 9, 2)
    on_grid = ((targets >= 0) & (targets < size)).all(axis=2)
    cheb = np.abs(targets[:, :, None, :] - positions[None, None, :, :]).max(axis=3)  # (n, 9, n)
    others = ~np.eye(n, dtype=bool)[:, None, :]
    near = ((cheb <= 1) & others).any(axis=2)
    ok = on_grid & ~near
    ok[:, 0] = True if actions == "stay" else ~ok[:, 1:].any(axis=1)
    return ok


@dataclass(frozen=True)
class GameRecord:
    """What one game produced.

    Attributes:
        planner: ``"scn"`` or ``"greedy"`` (every agent runs it).
        positions: ``(R + 1, n, 2)`` tiles after each round (row 0: the starts).
        entropy: ``(R + 1, n)`` bits, each agent's belief entropy after each round.
        distance: ``(R + 1, n)`` Chebyshev distance to goal after each round, tiles.
        arrival: ``(n,)`` round at which each agent reached its goal (``-1``: never).
        free: ``(n,)`` first round after which no travelling agent was ahead (``-1``: never).
        finished: every agent reached its goal within ``max_rounds`` rounds.
        collisions: number of rounds with two agents on one tile or swapping tiles (0 by
            construction of the collision check; recorded as a check).
    """

    planner: str
    positions: np.ndarray
    entropy: np.ndarray
    distance: np.ndarray
    arrival: np.ndarray
    free: np.ndarray
    finished: bool
    collisions: int

    @property
    def rounds(self) -> int:
        return int(self.positions.shape[0] - 1)

    @property
    def outcome(self) -> str:
        """``"completed"``, ``"deadlock"`` (unfinished, no agent moved in the last
        :data:`FROZEN_ROUNDS` rounds) or ``"livelock"`` (unfinished, some agent still moving)."""
        if self.finished:
            return "completed"
        tail = self.positions[-(FROZEN_ROUNDS + 1):]
        return "deadlock" if bool((tail == tail[-1]).all()) else "livelock"

    @property
    def progress(self) -> np.ndarray:
        """``(R, n)`` tiles of distance to goal gained in each round."""
        return self.distance[:-1] - self.distance[1:]


def _ahead(positions: np.ndarray, headings: np.ndarray, travelling: np.ndarray) -> np.ndarray:
    """``(n, n)`` bool: agent ``j`` still travelling lies ahead of agent ``i``."""
    rel = positions[None, :, :] - positions[:, None, :]
    ahead = np.einsum("ijc,ic->ij", rel, headings) > 0
    np.fill_diagonal(ahead, False)
    return ahead & travelling[None, :]


def _belief(scenario: GridScenario, positions: np.ndarray, agent: int, reactive: np.ndarray,
            k: int, eps: float):
    participants = np.concatenate(([agent], np.flatnonzero(reactive)))
    return participants, analytic_belief(
        scenario.starts[participants], positions[participants], scenario.goals, agent,
        angle=float(scenario.projection_angles[agent]), k=k, metric="chebyshev", eps=eps)


def _entropies(scenario, positions, velocities, arrived, k, eps) -> np.ndarray:
    n = scenario.n
    ahead = _ahead(positions, scenario.headings, ~arrived)
    out = np.zeros(n)
    for i in range(n):
        if arrived[i] or not ahead[i].any():
            continue
        parts, belief = _belief(scenario, positions, i, ahead[i], k, eps)
        out[i] = float(belief.entropy(positions[parts].astype(float),
                                      velocities[parts].astype(float)))
    return out


def play_game(scenario: GridScenario, planner: str, rng: np.random.Generator, *,
              lam: float = GAME_LAMBDA, k: int = DEFAULT_K, eps: float = DEFAULT_SWAP_EPS,
              max_rounds: int = 40, actions: str = "thesis") -> GameRecord:
    """Play one game with every agent running ``planner`` (``"scn"`` or ``"greedy"``).

    Args:
        scenario: the game.
        planner: one of :data:`PLANNERS`.
        rng: the only source of randomness (cost ties).
        lam: eq. 3.22's weight of efficiency (SCN; the thesis: 0.2).
        k: Yen paths per final permutation (the thesis: 3).
        eps: eq. 3.19's epsilon, tiles (it cancels in eq. 3.18: no effect).
        max_rounds: a game still running after this many rounds is unfinished (a deadlock or
            a livelock, :meth:`GameRecord.outcome`).
        actions: one of :data:`ACTION_SETS` (default ``"thesis"``; ``"stay"`` a named variant).
    """
    if planner not in PLANNERS:
        raise ValueError(f"unknown game planner {planner!r}; use one of {PLANNERS}")
    n = scenario.n
    pos = scenario.starts.copy()
    vel = np.zeros_like(pos)
    goals = scenario.goals
    arrived = (pos == goals).all(axis=1)
    history = [pos.copy()]
    entropy = [_entropies(scenario, pos, vel, arrived, k, eps)]
    free = np.full(n, -1)
    arrival = np.where(arrived, 0, -1)
    collisions = 0
    ahead0 = _ahead(pos, scenario.headings, ~arrived)
    free[~ahead0.any(axis=1)] = 0
    for rnd in range(1, max_rounds + 1):
        if arrived.all():
            break
        ok = collision_free_moves(pos, scenario.size, actions)
        targets = pos[:, None, :] + MOVES[None, :, :]
        eff = np.abs(targets - goals[:, None, :]).max(axis=2).astype(float)  # (n, 9)
        ahead = _ahead(pos, scenario.headings, ~arrived)
        choice = np.zeros(n, dtype=int)
        for i in range(n):
            if arrived[i]:
                continue
            cost = eff[i].copy()
            if planner == "scn" and ahead[i].any() and ok[i].sum() > 1:
                parts, belief = _belief(scenario, pos, i, ahead[i], k, eps)
                hyp_pos = np.repeat(pos[parts][None].astype(float), MOVES.shape[0], axis=0)
                hyp_vel = np.repeat(vel[parts][None].astype(float), MOVES.shape[0], axis=0)
                hyp_pos[:, 0] = targets[i]
                hyp_vel[:, 0] = MOVES
                cost = lam * eff[i] + (1.0 - lam) * belief.entropy(hyp_pos, hyp_vel)
            cost = np.where(ok[i], cost, np.inf)
            best = np.flatnonzero(cost <= cost.min() + 1e-12)
            choice[i] = int(rng.choice(best)) if best.size > 1 else int(best[0])
        new = pos + MOVES[choice]
        same_tile = len({tuple(p) for p in new.tolist()}) < n
        swapped = bool(((new[:, None, :] == pos[None, :, :]).all(2)
                        & (pos[:, None, :] == new[None, :, :]).all(2)
                        & ~np.eye(n, dtype=bool)).any())
        collisions += int(same_tile or swapped)
        vel = new - pos
        pos = new
        newly = (pos == goals).all(axis=1) & ~arrived
        arrival[newly] = rnd
        arrived |= newly
        history.append(pos.copy())
        entropy.append(_entropies(scenario, pos, vel, arrived, k, eps))
        ahead_now = _ahead(pos, scenario.headings, ~arrived)
        free[(free < 0) & ~ahead_now.any(axis=1)] = rnd
    positions = np.stack(history)
    distance = np.abs(positions - goals[None]).max(axis=2)
    return GameRecord(planner=planner, positions=positions, entropy=np.stack(entropy),
                      distance=distance, arrival=arrival, free=free,
                      finished=bool(arrived.all()), collisions=collisions)
