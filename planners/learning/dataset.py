"""Data sets of thesis section 4.3: Social Force experiments cut into (context, action) -> braid
examples.

Experiments (section 4.3.1.2). ``X_C,n``: ``n`` agents placed uniformly at random on the rim of a
circle (diameter ~ N(5, 0.25) m), each heading for the diametrically opposite point perturbed
along the rim (N(0, 0.15) rad). ``X_R,n``: the hallway of :func:`planners.scenarios.hallway`
(8 m x 3 m), agents entering from both ends. Every agent runs Social Force with the thesis'
parameters (section 4.5.1: v_max 1.7 m/s, phi 100 deg, R 0.2 m, sigma 0.5 m, tau 0.4 s, V0 20,
U 10, v0 1.6 m/s), varied across experiments by Gaussians (v0 sd 0.1 m/s, sigma sd 0.05 m,
tau sd 0.04 s), ``dt = 0.2 s``, at most 20 s.

Examples (section 4.3.2). The thesis' data tensor runs to ``T_max`` ("``T in {1, ..., T_max}``"):
by default every record is padded to ``T_max = time_limit / dt = 100`` steps (20 s) with the
agents standing at their last positions (a run stops when every agent has arrived, so they stand
at their goals). **Windows**: for every experiment, agent ``i`` and time step ``T`` (every
``stride``-th) with ``T_p <= T`` (a full context) and ``T + T_h <= T_max`` (the whole label
window inside the padded record): frame ``F_i`` has its origin at agent ``i``'s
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

NAMED VARIANT ``pad=False`` (ours, the rule of earlier versions): no padding, only the steps
whose label window ends before the run does; the "no crossing next" class ``e`` is then much
rarer than in the thesis (whose prior row of Table 4.3 gives ``e`` 0.92 / 0.47 / 0.29 at
``n`` = 2 / 3 / 4). :func:`class_mix` gives the mix of every data set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from planners.errors import CoincidentProjection, SocnavError
from planners.learned.features import (DT, K, MAX_AGENTS, N_FEATURES, N_TOKENS, T_F, T_H, T_P,
                                       WORKSPACES, encode_inputs, frame_of, to_frame, token_of,
                                       vocabulary)
from planners.scenarios import hallway
from planners.sim import Simulation
from planners.topology.braids import Braid
from planners.workspace import CircleWorkspace
from planners.world import DEFAULT_AGENT_DIAMETER, Scenario, first_overlap, homogeneous

__all__ = ["DatasetError", "DatasetTask", "build_dataset", "class_mix", "pad_record", "Examples",
           "run_dataset_task", "dataset_tasks", "experiment_seed", "K", "MAX_AGENTS", "T_F", "T_H", "T_P",
           "WORKSPACES", "encode_inputs", "experiment", "experiment_examples", "load_examples",
           "save_examples", "token_of", "vocabulary"]

#: Longest experiment, s: ``T_max = TIME_LIMIT / DT`` steps.
TIME_LIMIT = 20.0


class DatasetError(SocnavError, ValueError):
    """A data set file is missing or malformed."""


@dataclass(frozen=True)
class Examples:
    """A data set of examples: ``inputs (N, 7, F)``, ``labels (N, K)``, and per example its
    ``n`` agents, its ``workspace`` (0 C, 1 R) and its ``experiment`` index; ``test`` marks the
    held-out experiments (20 %, split by experiment)."""

    inputs: np.ndarray
    labels: np.ndarray
    n: np.ndarray
    workspace: np.ndarray
    experiment: np.ndarray
    test: np.ndarray

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def subset(self, mask: np.ndarray) -> "Examples":
        return Examples(*(getattr(self, f)[mask] for f in
                          ("inputs", "labels", "n", "workspace", "experiment", "test")))

    def first_experiments(self, count: int) -> "Examples":
        """The training examples of each data set's first ``count`` experiments (by index) and
        every test example: one point of a learning curve, on the same held-out set."""
        if count < 1:
            raise DatasetError(f"count must be >= 1 experiment, got {count}")
        return self.subset(self.test | (self.experiment < count))

    def action_free(self) -> "Examples":
        """The evaluation model's examples (thesis section 4.3-4.5, ``P(tau | M_T)``): the same
        labels from the context alone, inputs ``(N, T_p, F)`` (the ``T_f`` action steps cut)."""
        return replace(self, inputs=np.ascontiguousarray(self.inputs[:, :T_P]))


def experiment(workspace: str, n: int, seed: int) -> Scenario:
    """One Social Force experiment of ``X_{workspace, n}`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    params = {"desired_speed": float(np.clip(rng.normal(1.6, 0.1), 1.2, 1.7)),
              "sigma": float(np.clip(rng.normal(0.5, 0.05), 0.3, 0.7)),
              "tau": float(np.clip(rng.normal(0.4, 0.04), 0.25, 0.6))}
    if workspace == "R":
        return hallway(n, seed=int(rng.integers(2 ** 31)), planner="sf", params=params, dt=DT,
                       time_limit=TIME_LIMIT, preferred_speed=1.6)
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
                    policies=homogeneous("sf", n, **params), dt=DT, time_limit=TIME_LIMIT,
                    seed=int(rng.integers(2 ** 31)), name=f"X_C{n}")


def pad_record(positions: np.ndarray, samples: int) -> np.ndarray:
    """``(T, n, 2)`` positions padded to ``(max(T, samples), n, 2)`` by repeating the last row
    (agents that have arrived stand at their goals)."""
    if positions.shape[0] >= samples:
        return positions
    rest = np.repeat(positions[-1:], samples - positions.shape[0], axis=0)
    return np.concatenate([positions, rest])


#: The label of a window whose braid is undefined (two agents coincide): no example.
_NO_LABEL: list = []


def _window_label(window: np.ndarray, times: np.ndarray, angle: float) -> list:
    """The ``K`` tokens of the braid of ``window`` ``(T_h + 1, n, 2)`` projected at ``angle``,
    padded with ``e``; :data:`_NO_LABEL` where the braid is undefined."""
    try:
        braid = Braid.from_trajectories(window, times, angle, perturb_on_coincidence=True)
    except (CoincidentProjection, SocnavError):
        return _NO_LABEL
    word = [token_of(g) for g in braid.word[:K]]
    return word + [0] * (K - len(word))


def _still_from(positions: np.ndarray) -> int:
    """The first sample from which no agent moves to the end of ``positions`` ``(T, n, 2)``
    (``T`` if the last sample differs from the one before): the padded tail and any stop."""
    moving = np.flatnonzero(np.any(positions != positions[-1], axis=(1, 2)))
    return 0 if moving.size == 0 else int(moving[-1]) + 1


def experiment_examples(positions: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                        stride: int = 1, pad_to: int | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """All examples of one recorded experiment.

    Args:
        positions: ``(T, n, 2)`` metres at ``dt = 0.2 s``.
        starts, goals: ``(n, 2)``.
        stride: keep every ``stride``-th step ``T``.
        pad_to: pad the record to this many samples first (:func:`pad_record`; the thesis'
            ``T_max + 1``), or ``None`` (the named variant: no padding).

    Returns:
        ``(inputs (E, T_p + T_f, N_FEATURES) float32, labels (E, K) int64)``.
    """
    if pad_to is not None:
        positions = pad_record(positions, pad_to)
    T, n, _ = positions.shape
    xs, ys = [], []
    times = np.arange(T_H + 1) * DT
    still = _still_from(positions)
    for i in range(n):
        origin, angle = frame_of(starts[i], goals[i])
        local = to_frame(positions, origin, angle)
        still_label = None  # every window inside the still tail has the same label
        for t in range(T_P - 1, T - T_H, stride):
            if t < still:
                label = _window_label(positions[t:t + T_H + 1], times, angle)
            else:
                if still_label is None:
                    still_label = _window_label(positions[t:t + T_H + 1], times, angle)
                label = still_label
            if label is _NO_LABEL:
                continue
            ys.append(label)
            action = local[None, t + 1:t + 1 + T_F, i]
            xs.append(encode_inputs(local[t - T_P + 1:t + 1], action, i)[0])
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
        raise DatasetError(f"no data set at {path}; make one with: "
                           f"socnav learn dataset --out {path}")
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
    pad: bool = True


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
        pad_to = int(round(scenario.time_limit / scenario.dt)) + 1 if task.pad else None
        x, y = experiment_examples(episode.positions, scenario.starts, scenario.goals, task.stride,
                                   pad_to)
        xs.append(x)
        ys.append(y)
        es.append(np.full(len(y), index))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(es)


def dataset_tasks(experiments: int, *, agents=(2, 3, 4), workspaces=WORKSPACES, seed: int = 0,
                  stride: int = 1, chunk: int = 20, pad: bool = True) -> list[DatasetTask]:
    """The chunks of ``experiments`` experiments of every data set, in data set order."""
    return [DatasetTask(w, int(n), tuple(range(s, min(experiments, s + chunk))), int(seed),
                        int(stride), bool(pad))
            for w in workspaces for n in agents for s in range(0, experiments, chunk)]


def _serial_map(fn, tasks, on_result=None):
    out = []
    for index, task in enumerate(tasks):
        out.append(fn(task))
        if on_result is not None:
            on_result(index, out[-1])
    return out


def _run_chunks(tasks: list[DatasetTask], map_fn, store) -> tuple[list, int]:
    """Every task's result, in task order; with a ``store``, finished chunks are loaded and
    each new one is saved as soon as it arrives. Returns the results and how many were loaded."""
    if store is None:
        return list(map_fn(run_dataset_task, tasks)), 0
    results: list = [store.load(t) if store.has(t) else None for t in tasks]
    todo = [i for i, r in enumerate(results) if r is None]
    # round robin over the data sets (cheap n = 2 and dear n = 4 chunks mixed): a steady ETA
    todo.sort(key=lambda i: (tasks[i].indices[0], i))

    def save(k: int, result) -> None:
        store.save(tasks[todo[k]], result)

    if todo:
        for i, result in zip(todo, map_fn(run_dataset_task, [tasks[i] for i in todo],
                                          on_result=save)):
            results[i] = result
    return results, len(tasks) - len(todo)


def build_dataset(experiments: int, *, agents=(2, 3, 4), workspaces=WORKSPACES, seed: int = 0,
                  stride: int = 1, test_fraction: float = 0.2, chunk: int = 20,
                  map_fn=None, pad: bool = True, store=None) -> tuple[Examples, dict]:
    """The data sets ``X_{w,n}`` for every workspace ``w`` and ``n``: ``experiments`` each.

    ``pad``: records padded to ``T_max`` (the thesis, default) or not (the named variant).

    The last ``test_fraction`` of each data set's experiments (by index) are held out (the
    thesis: 80,000 of 100,000 for training). ``map_fn(fn, tasks, on_result=None)`` runs the
    tasks (default: in this process; the command line passes :func:`studies.sweep.run_tasks`);
    results do not depend on it (every experiment has its own seed). ``store``: a
    :class:`planners.learning.parts.PartStore` (resumable generation: chunks already in it are
    loaded, not simulated; each new chunk is saved as it finishes); the examples are the same.

    Returns:
        The examples and a JSON-ready description (sizes per data set, parameters,
        ``chunks_loaded``: chunks taken from ``store``).
    """
    tasks = dataset_tasks(experiments, agents=agents, workspaces=workspaces, seed=seed,
                          stride=stride, chunk=chunk, pad=pad)
    results, loaded = _run_chunks(tasks, map_fn or _serial_map, store)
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
            "test_fraction": test_fraction, "pad_to_T_max": bool(pad),
            "T_max": int(round(TIME_LIMIT / DT)) if pad else None, "T_p": T_P, "T_f": T_F,
            "T_h": T_H, "K": K, "chunks": len(tasks), "chunks_loaded": int(loaded),
            "sizes": {k: {"train": a, "test": b} for k, (a, b) in sizes.items()},
            "class_mix": class_mix(ex)}
    return ex, meta


def class_mix(examples: Examples) -> dict:
    """The mix of the next-event classes ``tau_1`` of every data set ``X_{w,n}``.

    Returns ``{"X_C,2": {"train": {"e": share, "s1": ..., ...}, "test": {...},
    "examples_per_experiment": mean}}``; shares sum to 1 over the ``2 (n - 1) + 1`` classes.
    """
    names = vocabulary()
    out = {}
    for w_code, w in enumerate(WORKSPACES):
        for n in sorted(set(examples.n.tolist())):
            sel = (examples.workspace == w_code) & (examples.n == n)
            if not sel.any():
                continue
            v = 2 * (int(n) - 1) + 1
            row = {}
            for part, mask in (("train", sel & ~examples.test), ("test", sel & examples.test)):
                counts = np.bincount(examples.labels[mask, 0], minlength=v)[:v].astype(float)
                total = max(counts.sum(), 1.0)
                row[part] = {names[t]: float(counts[t] / total) for t in range(v)}
            runs = np.unique(examples.experiment[sel]).size
            row["examples_per_experiment"] = float(sel.sum() / max(runs, 1))  # runs with examples
            out[f"X_{w},{int(n)}"] = row
    return out
