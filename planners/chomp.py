"""CHOMP for two agents and a passing side: the trajectory-optimisation baseline of Table 7.2.

After Ratliff, Zucker, Bagnell and Srinivasa, "CHOMP: Gradient optimization techniques for
efficient motion planning", ICRA 2009 (thesis ref. [153]; also Zucker et al., IJRR 2013). No
maintained Python CHOMP handles a two-agent, winding-number objective, so this is a small numpy
implementation of the method for exactly that problem (thesis section 7.2.2).

**Trajectory.** Both agents' positions at ``N + 1`` samples ``t_k = k dt``; sample 0 (the
starts) and sample ``N`` (the goals) are fixed; the ``N - 1`` interior samples of both agents
are the variables ``xi`` ``(N - 1, 2, 2)`` (sample, agent, x/y; metres, world frame). ``N`` is
the time the slower agent needs along its straight line at its speed (``ceil(max_i L_i / (nu_i
dt))``), and the initial trajectory is each agent's straight line at its own speed, waiting at
its goal once there (the usual CHOMP initialisation, a straight line in configuration space).

**Objective** ``U = lambda_smooth F_smooth + lambda_top F_top + lambda_col F_col``:

- ``F_smooth = 1/2 sum_k |xi_{k+1} - xi_k|^2 / dt`` (m^2/s): CHOMP's prior, the integral of
  half the squared velocity, ``1/2 ||K xi + e||^2 / dt`` with the finite-difference matrix
  ``K`` and the fixed ends in ``e``; its metric ``A = K^T K`` (tridiagonal 2, -1).
- ``F_top = 1/2 (w_ab - w_des)^2`` (thesis section 7.2.2), ``w_des`` the exact winding of the
  desired class (with fixed ends the two passing sides have windings ``w_+ in (0, 1)`` and
  ``w_+ - 1``). **As the thesis ran it** (``topology="exact"``, the default) ``w_ab`` is the
  exact winding of the sampled curve, ``1/(2 pi) sum_k dtheta_k`` of the relative position
  ``r = q_b - q_a``: the sum telescopes (``theta_N - theta_0`` plus whole turns), so its
  gradient with respect to every interior sample is zero wherever it is defined: the thesis'
  "a differentiable cost function that would quantify the progress towards a desired
  topological outcome is hard to hand-design and we were not able to find any". ``F_top``
  then enters the objective's value but not the step, and only the smoothness and collision
  terms move the trajectory. The named variant ``topology="surrogate"`` (an addition of this
  project, not the thesis') replaces ``w_ab`` by ``1/(2 pi) sum_k sin(dtheta_k) = 1/(2 pi)
  sum_k (r_k x r_{k+1}) / (|r_k| |r_{k+1}|)``, which tends to the winding as the sampling
  gets finer and whose gradient does not vanish.
- ``F_col = sum_k c(d_k) dt`` (m s) with CHOMP's obstacle cost of the clearance
  ``d = |r| - (r_a + r_b)``: ``c = -d + eps/2`` for ``d < 0``, ``(d - eps)^2 / (2 eps)`` for
  ``0 <= d <= eps``, 0 beyond (Ratliff et al. 2009, eq. 9). The paper also weights the cost by
  the body points' speed (arc-length invariance); between two agents that weight is omitted.

**Update** (Ratliff et al. 2009, eq. 6, the covariant gradient step):
``xi <- xi - (1 / eta) A^{-1} grad U``, at most ``max_iterations`` (thesis: 500) times.
**One stopping rule**, the thesis' ("a trial is considered successful if it generates
trajectories of the desired topology within 500 iterations"): before the first step and after
every step the exact winding (:func:`planners.topology.winding.winding_numbers`' rule) of the
current trajectory is checked, and the run stops at the first trajectory with the desired
passing side; ``iterations`` and ``seconds`` are measured to that stop. A problem whose
straight-line initialisation already has the desired side stops at iteration 0
(``ChompResult.already``). Whether the stopping trajectory overlaps the two discs is reported
beside it (``min_clearance``), not part of the rule (the thesis does not say whether its
trials checked collisions).

Parameters without a published value (the thesis gives none) were chosen on tuning seeds
(``studies.tanp.protocol.TUNING_SEED``), never on the evaluation seeds; see :class:`ChompParams`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["ChompParams", "ChompResult", "chomp", "winding_of", "desired_winding"]


@dataclass(frozen=True)
class ChompParams:
    """Parameters of :func:`chomp`.

    Attributes:
        dt: seconds between samples (as HTTG's step).
        eta: CHOMP's step regulariser ``eta`` (the step is ``A^{-1} grad / eta``).
        lambda_smooth: weight of the smoothness prior (Ratliff et al. write ``lambda`` for it).
        lambda_top: weight of ``F_top`` (with ``topology="exact"`` it changes the objective's
            value only: the exact winding has no gradient).
        lambda_col: weight of the collision cost.
        epsilon: metres, the clearance below which the collision cost starts (Ratliff et
            al.'s ``epsilon``).
        max_iterations: at most this many covariant steps (thesis: 500).
        topology: ``"exact"`` (the thesis: the exact winding, zero gradient) or
            ``"surrogate"`` (the named variant: the sum of sines, a gradient).

    The thesis gives none of these values. ``eta``, ``lambda_top`` and ``lambda_col`` were
    chosen for the surrogate (before the exact winding became the default, and under a
    stricter stopping rule: the desired side *and* no overlap) by a grid search (eta from 50
    to 30000, lambda_top from 100 to 30000, lambda_col in {1, 10, 100}) on 50 problems of
    tuning seeds (never the evaluation seeds), keeping settings whose objective ended below
    its start in at least 95 % of the runs (a descent method, as CHOMP is meant to be) and
    maximising the collision-free success rate, then fewer iterations. ``lambda_top = 100``
    gave 72-82 %; ``lambda_top / eta >= 1/3`` gave 100 % in 5-20 iterations; larger steps
    (``eta <= 200`` with ``lambda_top >= 1000``) also gave 100 % but raised the objective in a
    third of the runs (one giant step through the other agent). HTTG was not tuned for Table
    7.2 (its parameters come from Table 7.1 tuning scenes): the two are not tuned alike.
    """

    dt: float = 0.1
    eta: float = 3000.0
    lambda_smooth: float = 1.0
    lambda_top: float = 1000.0
    lambda_col: float = 10.0
    epsilon: float = 0.2
    max_iterations: int = 500
    topology: str = "exact"


@dataclass(frozen=True)
class ChompResult:
    """What one :func:`chomp` run gives.

    Attributes:
        positions: ``(N + 1, 2, 2)`` the trajectory it stopped at, metres.
        success: the desired passing side reached within ``max_iterations`` (the thesis'
            criterion, the stopping rule).
        iterations: covariant steps taken to the stop (0: the initialisation had the desired
            side already; ``max_iterations`` on failure).
        already: the initialisation had the desired side (``iterations == 0``).
        seconds: wall time to the stop (set-up included), seconds.
        winding: exact winding of the final trajectory, revolutions.
        desired: the desired winding ``w_des``, revolutions.
        objective: ``(iterations + 1,)`` the objective ``U`` before each step and at the end.
        min_clearance: smallest ``|r| - (r_a + r_b)`` of the final trajectory, metres (< 0:
            the discs overlap somewhere).
    """

    positions: np.ndarray
    success: bool
    iterations: int
    already: bool
    seconds: float
    winding: float
    desired: float
    objective: np.ndarray
    min_clearance: float


def winding_of(relative: np.ndarray) -> float:
    """Exact winding, revolutions, of a sampled relative curve ``(T, 2)`` (counter-clockwise
    positive)."""
    a, b = relative[:-1], relative[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("kc,kc->k", a, b)
    return float(np.arctan2(cross, dot).sum() / (2.0 * math.pi))


def desired_winding(start_rel: np.ndarray, goal_rel: np.ndarray, side: int) -> float:
    """The exact winding of a passing side between fixed ends.

    Args:
        start_rel, goal_rel: ``(2,)`` relative positions ``q_b - q_a`` at the ends, metres.
        side: ``+1`` (counter-clockwise) or ``-1``.

    Returns:
        ``w_+ in (0, 1]`` for ``+1`` and ``w_+ - 1`` for ``-1``, revolutions.
    """
    turn = math.atan2(start_rel[0] * goal_rel[1] - start_rel[1] * goal_rel[0],
                      float(np.dot(start_rel, goal_rel))) / (2.0 * math.pi)
    positive = turn if turn > 0 else turn + 1.0
    return positive if side > 0 else positive - 1.0


def _initial(starts: np.ndarray, goals: np.ndarray, speeds: np.ndarray, dt: float
             ) -> np.ndarray:
    length = np.linalg.norm(goals - starts, axis=1)
    steps = max(2, int(math.ceil(float(np.max(length / speeds)) / dt)))
    t = np.arange(steps + 1)[:, None] * dt  # (N + 1, 1)
    fraction = np.minimum(t * speeds[None, :] / np.maximum(length, 1e-12)[None, :], 1.0)
    return starts[None] + fraction[..., None] * (goals - starts)[None]  # (N + 1, 2, 2)


def _objective(p: ChompParams, w_des: float, reach: float):
    """``U`` and its gradient for the interior ``(m, 2, 2)`` of a full ``(N + 1, 2, 2)``
    trajectory (metres): a function ``full -> (value, grad)``."""
    if p.topology not in ("exact", "surrogate"):
        raise ValueError(f"topology must be 'exact' or 'surrogate', got {p.topology!r}")
    inv_2pi = 1.0 / (2.0 * math.pi)
    surrogate = p.topology == "surrogate"

    def objective_and_gradient(full: np.ndarray) -> tuple[float, np.ndarray]:
        diff = np.diff(full, axis=0)  # (N, 2, 2)
        smooth = 0.5 * float(np.sum(diff ** 2)) / p.dt
        g_smooth = (diff[:-1] - diff[1:]) / p.dt  # (m, 2, 2) d/d interior
        rel = full[:, 1] - full[:, 0]  # (N + 1, 2)
        norm = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
        unit = rel / norm[:, None]
        a, b = unit[:-1], unit[1:]
        if surrogate:
            w = float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()) * inv_2pi
            # d sin_k / d u_k = perp(b) ...; with u = r / |r|: du/dr = (I - u u^T) / |r|
            d_u = np.zeros_like(unit)
            d_u[:-1] += np.column_stack([b[:, 1], -b[:, 0]])
            d_u[1:] += np.column_stack([-a[:, 1], a[:, 0]])
            d_u -= np.einsum("kc,kc->k", d_u, unit)[:, None] * unit
            d_rel_top = (w - w_des) * inv_2pi * d_u / norm[:, None]
        else:  # the exact winding: its gradient telescopes to zero
            w = winding_of(rel)
            d_rel_top = np.zeros_like(rel)
        top = 0.5 * (w - w_des) ** 2
        clearance = norm - reach
        eps = p.epsilon
        cost = np.where(clearance < 0, -clearance + eps / 2.0,
                        np.where(clearance <= eps, (clearance - eps) ** 2 / (2.0 * eps), 0.0))
        slope = np.where(clearance < 0, -1.0, np.where(clearance <= eps, (clearance - eps) / eps,
                                                        0.0))
        col = float(cost.sum()) * p.dt
        d_rel_col = (slope * p.dt)[:, None] * unit
        d_rel = p.lambda_top * d_rel_top + p.lambda_col * d_rel_col  # (N + 1, 2)
        grad = p.lambda_smooth * g_smooth
        grad[:, 1] += d_rel[1:-1]
        grad[:, 0] -= d_rel[1:-1]
        value = p.lambda_smooth * smooth + p.lambda_top * top + p.lambda_col * col
        return value, grad

    return objective_and_gradient


def _metric_inverse(m: int) -> np.ndarray:
    """``A^{-1}`` of the interior's ``A = K^T K`` (tridiagonal 2, -1), ``(m, m)``, in closed
    form: ``(A^{-1})_ij = min(i, j) (m + 1 - max(i, j)) / (m + 1)``, ``i, j = 1..m``."""
    index = np.arange(1, m + 1)
    return (np.minimum.outer(index, index) * (m + 1 - np.maximum.outer(index, index))
            / (m + 1.0))


def chomp(starts: np.ndarray, goals: np.ndarray, speeds: np.ndarray, side: int,
          radii: np.ndarray = np.array([0.3, 0.3]), params: ChompParams = ChompParams()
          ) -> ChompResult:
    """Optimise two agents' trajectories towards a passing side with CHOMP.

    Args:
        starts, goals: ``(2, 2)`` metres. speeds: ``(2,)`` m/s, > 0.
        side: desired sign of the winding, ``+1`` (counter-clockwise) or ``-1``.
        radii: ``(2,)`` metres.
        params: :class:`ChompParams`.

    Returns:
        The :class:`ChompResult`, stopped at the first trajectory with the desired side.
    """
    started = time.perf_counter()
    p = params
    starts = np.asarray(starts, dtype=float)
    goals = np.asarray(goals, dtype=float)
    speeds = np.asarray(speeds, dtype=float)
    reach = float(np.sum(radii))
    path = _initial(starts, goals, speeds, p.dt)
    m = path.shape[0] - 2  # interior samples
    w_des = desired_winding(starts[1] - starts[0], goals[1] - goals[0], side)
    objective_and_gradient = _objective(p, w_des, reach)
    values = []
    success = np.sign(winding_of(path[:, 1] - path[:, 0])) == side
    already = bool(success)
    iterations = 0
    A_inv = None if success else _metric_inverse(m)
    while not success and iterations < p.max_iterations:
        value, grad = objective_and_gradient(path)
        values.append(value)
        path[1:-1] -= (A_inv @ grad.reshape(m, 4)).reshape(m, 2, 2) / p.eta
        iterations += 1
        success = np.sign(winding_of(path[:, 1] - path[:, 0])) == side
    seconds = time.perf_counter() - started
    values.append(objective_and_gradient(path)[0])
    rel = path[:, 1] - path[:, 0]
    return ChompResult(positions=path, success=bool(success), iterations=iterations,
                       already=already, seconds=seconds, winding=winding_of(rel), desired=w_des,
                       objective=np.array(values),
                       min_clearance=float(np.min(np.hypot(rel[:, 0], rel[:, 1])) - reach))
