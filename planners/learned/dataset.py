"""Data sets of thesis section 4.3: Social Force experiments cut into (context, action) -> braid examples.

Experiments (section 4.3.1.2). ``X_C,n``: ``n`` agents placed uniformly at random on the rim of a
circle (diameter ~ N(5, 0.25) m), each heading for the diametrically opposite point perturbed
along the rim (N(0, 0.15) rad). ``X_R,n``: the hallway of :func:`planners.scenarios.hallway`
(8 m x 3 m), agents entering from both ends. Every agent runs Social Force with the thesis'
parameters (section 4.5.1: v_max 1.7 m/s, phi 100 deg, R 0.2 m, sigma 0.5 m, tau 0.4 s, V0 20,
U 10, v0 1.6 m/s), varied across experiments by Gaussians (v0 sd 0.1 m/s, sigma sd 0.05 m,
tau sd 0.04 s), ``dt = 0.2 s``, at most 20 s.

Examples (section 4.3.2). For every experiment, agent ``i`` and time step ``T`` with
``T_p <= T`` and ``T + T_h`` inside the record: frame ``F_i`` has its origin at agent ``i``'s
start and its y axis towards its destination. The input is the sequence of ``T_p + T_f`` steps
(``T_p = 4``, ``T_f = 3``): the context, every agent's position in ``F_i`` at steps
``T - T_p + 1 .. T``, then the action, agent ``i``'s positions at ``T + 1 .. T + T_f`` (the other
agents' slots zero). Agents fill :data:`MAX_AGENTS` slots in order of their ``F_i`` x coordinate
at step ``T`` (the braid's strand order); each step's feature vector is, per slot, ``(x, y,
present, is_i)``, then ``is_action``: ``F = 4 MAX_AGENTS + 1`` numbers. The label is the braid
of the system path over ``[T, T + T_h]`` (``T_h = 15``) projected on ``F_i``'s x axis
(:meth:`planners.topology.Braid.from_trajectories`, the project's BraidLab-equivalent extraction),
its first ``K = 3`` generators, padded with the identity ``e``; tokens: 0 = ``e``,
``2 j - 1`` = ``sigma_j``, ``2 j`` = ``sigma_j^-1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planners.errors import CoincidentProjection, SocnavError
from planners.scenarios import hallway
from planners.sim import Simulation
from planners.topology.braids import Braid
from planners.world import DEFAULT_AGENT_DIAMETER, CircleWorkspace, Scenario, first_overlap, homogeneous
from planners.learned.features import (DT, K, MAX_AGENTS, N_FEATURES, N_TOKENS, T_F, T_H, T_P,
                                       WORKSPACES, Examples, encode_inputs, frame_of, to_frame,
                                       token_of, vocabulary)

__all__ = ["DatasetError", "DatasetTask", "build_dataset", "Examples", "run_dataset_task", "experiment_seed", "K", "MAX_AGENTS", "T_F", "T_H", "T_P", "WORKSPACES",
           "encode_inputs", "experiment", "experiment_examples", "load_examples", "save_examples",
           "token_of", "vocabulary"]

class DatasetError(SocnavError, ValueError):
    """A data set file is missing or malformed."""


def experiment(workspace: str, n: int, seed: int) -> Scenario:
    """One Social Force experiment of ``X_{workspace, n}`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    params = {"desired_speed": float(np.clip(rng.normal(1.6, 0.1), 1.2, 1.7)),
              "sigma": float(np.clip(rng.normal(0.5, 0.05), 0.3, 0.7)),
              "tau": float(np.clip(rng.normal(0.4, 0.04), 0.25, 0.6))}
    if workspace == "R":
        return hallway(n, seed=int(rng.integers(2 ** 31)), planner="sf", params=params, dt=DT,
                       time_limit=20.0, preferred_speed=1.6)
    if workspace != "C":
        raise DatasetError(f"unknown workspace {workspace!r}; use 'C' or 'R'")
    diameter = float(np.clip(rng.normal(5.0, 0.25), 4.0, 6.0))
    radius = diameter / 2
    radii = np.full(n, DEFAULT_AGENT_DIAMETER / 2)
    for _ in range(1000):
        a = rng.uniform(0, 2 * math.pi, n)
        b = a + math.pi + rng.normal(0, 0.15, n)
        starts = radius * np.column_stack([np.cos(a), np.sin(a)])
        goals = radius * np.column_stack([np.cos(b), np.sin(b)])
        if first_overlap(starts, radii) is None and first_overlap(goals, radii) is None:
            break
    return Scenario(workspace=CircleWorkspace(diameter=diameter), starts=starts, goals=goals,
                    radii=radii, preferred_speeds=np.full(n, 1.6),
                    policies=homogeneous("sf", n, **params), dt=DT, time_limit=20.0,
                    seed=int(rng.integers(2 ** 31)), name=f"X_C{n}")


def experiment_examples(positions: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                        stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """All examples of one recorded experiment.

    Args:
        positions: ``(T, n, 2)`` metres at ``dt = 0.2 s``.
        starts, goals: ``(n, 2)``.
        stride: keep every ``stride``-th step ``T``.

    Returns:
        ``(inputs (E, T_p + T_f, N_FEATURES) float32, labels (E, K) int64)``.
    """
    T, n, _ = positions.shape
    xs, ys = [], []
    times = np.arange(T_H + 1) * DT
    for i in range(n):
        origin, angle = frame_of(starts[i], goals[i])
        local = to_frame(positions, origin, angle)
        for t in range(T_P - 1, T - T_H, stride):
            window = positions[t:t + T_H + 1]
            try:
                braid = Braid.from_trajectories(window, times, angle, perturb_on_coincidence=True)
            except (CoincidentProjection, SocnavError):
                continue
            word = [token_of(g) for g in braid.word[:K]]
            ys.append(word + [0] * (K - len(word)))
            xs.append(encode_inputs(local[t - T_P + 1:t + 1], local[None, t + 1:t + 1 + T_F, i], i)[0])
    if not xs:
        return np.zeros((0, T_P + T_F, N_FEATURES), np.float32), np.zeros((0, K), np.int64)
    return np.stack(xs), np.asarray(ys, dtype=np.int64)


def save_examples(examples: Examples, path: Path, meta: dict) -> None:
    """Write ``path`` (npz) with the arrays and a JSON ``meta`` string."""
    import json

    np.savez_compressed(path, inputs=examples.inputs, labels=examples.labels, n=examples.n,
                        workspace=examples.workspace, experiment=examples.experiment,
                        test=examples.test, meta=np.array(json.dumps(meta)))


def load_examples(path: Path) -> tuple[Examples, dict]:
    """Read a file of :func:`save_examples`."""
    import json

    path = Path(path)
    if not path.exists():
        raise DatasetError(f"no data set at {path}; make one with: socnav learn dataset --out {path}")
    with np.load(path) as z:
        ex = Examples(z["inputs"], z["labels"], z["n"], z["workspace"], z["experiment"], z["test"])
        meta = json.loads(str(z["meta"]))
    return ex, meta


@dataclass(frozen=True)
class DatasetTask:
    """Experiments ``indices`` of data set ``(workspace, n)`` (picklable, seeded per experiment)."""

    workspace: str
    n: int
    indices: tuple[int, ...]
    seed: int
    stride: int


def experiment_seed(seed: int, workspace: str, n: int, index: int) -> int:
    """The seed of experiment ``index`` of data set ``(workspace, n)`` of a data set seed."""
    key = [int(seed) & 0xFFFFFFFF, WORKSPACES.index(workspace), int(n), int(index)]
    return int(np.random.SeedSequence(key).generate_state(1)[0])


def run_dataset_task(task: DatasetTask) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate and cut the experiments of one task: inputs, labels, experiment indices."""
    xs, ys, es = [], [], []
    for index in task.indices:
        scenario = experiment(task.workspace, task.n,
                              experiment_seed(task.seed, task.workspace, task.n, index))
        episode = Simulation(scenario).run()
        x, y = experiment_examples(episode.positions, scenario.starts, scenario.goals, task.stride)
        xs.append(x)
        ys.append(y)
        es.append(np.full(len(y), index))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(es)


def build_dataset(experiments: int, *, agents=(2, 3, 4), workspaces=WORKSPACES, seed: int = 0,
                  stride: int = 1, test_fraction: float = 0.2, chunk: int = 20,
                  map_fn=None) -> tuple[Examples, dict]:
    """The data sets ``X_{w,n}`` for every workspace ``w`` and ``n``: ``experiments`` each.

    The last ``test_fraction`` of each data set's experiments (by index) are held out (the
    thesis: 80,000 of 100,000 for training). ``map_fn(fn, tasks)`` runs the tasks (default: in
    this process; the command line passes :func:`studies.sweep.run_tasks`); results do not
    depend on it (every experiment has its own seed).

    Returns:
        The examples and a JSON-ready description (sizes per data set, parameters).
    """
    tasks = [DatasetTask(w, int(n), tuple(range(s, min(experiments, s + chunk))), int(seed),
                         int(stride))
             for w in workspaces for n in agents for s in range(0, experiments, chunk)]
    results = (map_fn or (lambda fn, ts: [fn(t) for t in ts]))(run_dataset_task, tasks)
    parts = {k: [] for k in ("inputs", "labels", "n", "workspace", "experiment", "test")}
    cut = int(round(experiments * (1 - test_fraction)))
    sizes = {}
    for task, (x, y, e) in zip(tasks, results):
        parts["inputs"].append(x)
        parts["labels"].append(y)
        parts["n"].append(np.full(len(y), task.n))
        parts["workspace"].append(np.full(len(y), WORKSPACES.index(task.workspace)))
        parts["experiment"].append(e)
        parts["test"].append(e >= cut)
        key = f"X_{task.workspace},{task.n}"
        tr, te = sizes.get(key, (0, 0))
        sizes[key] = (tr + int((e < cut).sum()), te + int((e >= cut).sum()))
    ex = Examples(**{k: np.concatenate(v) for k, v in parts.items()})
    meta = {"experiments_per_dataset": int(experiments), "agents": [int(n) for n in agents],
            "workspaces": list(workspaces), "seed": int(seed), "stride": int(stride),
            "test_fraction": test_fraction, "T_p": T_P, "T_f": T_F, "T_h": T_H, "K": K,
            "sizes": {k: {"train": a, "test": b} for k, (a, b) in sizes.items()}}
    return ex, meta
