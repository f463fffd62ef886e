"""The simulation study of thesis section 4.5: one SCN agent among Social Force agents.

Protocol (section 4.5.1). ``scenarios`` (thesis: 50) scenes of 4 agents on a circle of
``diameter`` metres: each start uniformly random on the circumference (redrawn until no two
discs overlap), each goal diametrically opposite. Every scene is run as four experiments:

* ``4SF``: every agent runs Social Force;
* ``1SCNv3SF``: agent 0 runs SCN with the learned model of section 4.3 (its first
  ``warmup_steps`` = 5 steps Social Force, as the thesis' SCN agents did, collecting the
  model's context), agents 1-3 Social Force; chapter 3's analytic model is a named variant;
* ``3SF``: agent 0 removed, agents 1-3 Social Force;
* ``1SCNv3SF-1SCN``: the ``1SCNv3SF`` episode with agent 0 treated as invisible (a playback).

Social Force runs with the thesis' parameters (v_max 1.7 m/s, phi 100 deg, R 0.2 m, sigma 0.5 m,
tau 0.4 s, V0 20, U 10, v0 1.6 m/s; the project's three documented departures, see
:mod:`planners.policies.social_force`, at their defaults), dt = 0.2 s. Measured over agents 1-3:
(a) time to destination (Fig. 4.5), paired Student's t-tests of ``1SCNv3SF`` against ``4SF``
and ``3SF`` over scenes; (b) the entropy profile (Fig. 4.6): at every step, from each of agents
1-3's perspective (frame ``F_i``, the agents still travelling, the ``T_p = 4``-step context for
velocities), the entropy of the belief over joint strategies, paired t-tests per step of
``1SCNv3SF`` and ``1SCNv3SF-1SCN`` against ``3SF``. The thesis evaluated that entropy with a
learned evaluation model ``P(tau | M_T^i)``, and so does this study by default
(:mod:`.crowd_entropy`: the action-free model trained by ``socnav learn train --evaluation``);
chapter 3's analytic belief is a named variant. An agent at its goal counts 0 bits.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from planners.errors import SocnavError
from planners.sim import Simulation
from planners.social_metrics import CROWD_METRICS, crowd_navigation_metrics
from planners.topology.inference import analytic_belief
from planners.world import (DEFAULT_AGENT_DIAMETER, CircleWorkspace, PolicyAssignment, Scenario,
                            first_overlap)
from studies.scn.crowd_entropy import evaluation_entropy, learned_entropy_profile
from studies.scn.records import Claim, PairedTest, RoundTest, Spread
from studies.scn.statistics import independent_p, paired_test, round_tests, spread
from studies.sweep import run_tasks, task_seed

__all__ = ["CrowdResults", "EXPERIMENTS", "format_crowd_report", "run_crowd_study"]

EXPERIMENTS = ("4SF", "1SCNv3SF", "3SF", "1SCNv3SF-1SCN")
#: The thesis' Social Force parameters (section 4.5.1) beyond the registry defaults.
SF_PARAMS = {"desired_speed": 1.6}
QUICK_SCENARIOS = 4
DT = 0.2
CONTEXT_STEPS = 4  # T_p


class CrowdStudyError(SocnavError, ValueError):
    """Bad arguments of the crowd study."""


@dataclass(frozen=True)
class CrowdTask:
    indices: tuple[int, ...]
    seed: int
    diameter: float
    time_limit: float
    scn_params: Mapping[str, Any]
    entropy_model: str = "learned"


def crowd_scenario(seed: int, *, diameter: float = 5.0, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Starts ``(n, 2)`` uniformly random on the circle (no overlap), goals opposite; metres."""
    rng = np.random.default_rng(seed)
    radius = diameter / 2.0
    radii = np.full(n, DEFAULT_AGENT_DIAMETER / 2.0)
    for _ in range(10_000):
        a = rng.uniform(0, 2 * math.pi, n)
        starts = radius * np.column_stack([np.cos(a), np.sin(a)])
        if first_overlap(starts, radii) is None and first_overlap(-starts, radii) is None:
            return starts, -starts
    raise CrowdStudyError("no non-overlapping starts drawn")


def _scenario(starts, goals, policies, seed, diameter, time_limit) -> Scenario:
    n = starts.shape[0]
    return Scenario(workspace=CircleWorkspace(diameter=diameter), starts=starts, goals=goals,
                    radii=np.full(n, DEFAULT_AGENT_DIAMETER / 2.0),
                    preferred_speeds=np.full(n, 1.6), policies=policies, dt=DT,
                    time_limit=time_limit, seed=seed, name="scn-crowd")


def entropy_profile(positions: np.ndarray, starts: np.ndarray, goals: np.ndarray,
                    observers: np.ndarray, visible: np.ndarray, arrival_steps: np.ndarray) -> np.ndarray:
    """``(T, len(observers))`` bits: each observer's belief entropy at every step.

    Args:
        positions: ``(T, n, 2)`` metres. starts, goals: ``(n, 2)``.
        observers: agents whose perspective is taken; visible: ``(n,)`` bool, agents that exist
            for the observers (the playback hides agent 0).
        arrival_steps: ``(n,)`` step index of arrival (``T`` if never).
    """
    T = positions.shape[0]
    out = np.zeros((T, observers.size))
    d = goals - starts
    angles = np.arctan2(d[:, 1], d[:, 0]) - math.pi / 2
    for t in range(T):
        past = positions[max(0, t - CONTEXT_STEPS)]
        span = (t - max(0, t - CONTEXT_STEPS)) * DT
        vel = (positions[t] - past) / span if span > 0 else np.zeros_like(past)
        travelling = visible & (arrival_steps > t)
        for col, i in enumerate(observers):
            if not travelling[i]:
                continue
            parts = np.concatenate(([i], np.flatnonzero(travelling & (np.arange(len(visible)) != i))))
            if parts.size < 2:
                continue
            landmarks = goals[visible]
            own = int(np.flatnonzero(np.flatnonzero(visible) == i)[0])
            belief = analytic_belief(starts[parts], positions[t, parts], landmarks, own,
                                     angle=float(angles[i]), metric="euclidean")
            out[t, col] = float(belief.entropy(positions[t, parts], vel[parts]))
    return out


#: The experiments whose agent 0 (SCN in 1SCNv3SF, its SF stand-in in 4SF) is scored by the
#: community metric set (Francis et al. 2023) as the robot among the SF agents.
COMMUNITY_EXPERIMENTS = ("4SF", "1SCNv3SF")


def community_means(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Per experiment of :data:`COMMUNITY_EXPERIMENTS`, each community metric's mean over the
    scenes where it is defined (``None`` where it never is)."""
    out: dict[str, dict[str, float | None]] = {}
    for label in COMMUNITY_EXPERIMENTS:
        means = {}
        for name in CROWD_METRICS:
            values = [r["community"][label][name] for r in rows
                      if r["community"][label][name] is not None]
            means[name] = float(np.mean(values)) if values else None
        out[label] = means
    return out


def run_crowd_chunk(task: CrowdTask) -> list[dict]:
    """Run the four experiments of each scene of one task (in a worker)."""
    out = []
    for s in task.indices:
        seed = task_seed(task.seed, 4, s)
        starts, goals = crowd_scenario(seed, diameter=task.diameter)
        runs = {}
        sf_all = (PolicyAssignment("sf", (0, 1, 2, 3), SF_PARAMS),)
        mixed = (PolicyAssignment("scn", (0,), dict(task.scn_params)),
                 PolicyAssignment("sf", (1, 2, 3), SF_PARAMS))
        three = (PolicyAssignment("sf", (0, 1, 2), SF_PARAMS),)
        for label, (st, gl, pol) in {"4SF": (starts, goals, sf_all),
                                     "1SCNv3SF": (starts, goals, mixed),
                                     "3SF": (starts[1:], goals[1:], three)}.items():
            ep = Simulation(_scenario(st, gl, pol, seed % (2 ** 32), task.diameter,
                                      task.time_limit)).run()
            runs[label] = ep
        row: dict[str, Any] = {"index": s, "times": {}, "entropy": {}, "collisions": {},
                               "arrived": {},
                               "community": {label: crowd_navigation_metrics(runs[label],
                                                                             robots=[0])
                                             for label in COMMUNITY_EXPERIMENTS}}
        for label, ep in runs.items():
            arrival = ep.arrival_times
            others = arrival[1:] if label != "3SF" else arrival
            row["times"][label] = others.tolist()
            row["collisions"][label] = int(ep.collisions.shape[0])
            row["arrived"][label] = int(np.isfinite(arrival).sum())
        T = max(ep.positions.shape[0] for ep in runs.values())
        for label, ep, obs, vis, st, gl in (
                ("4SF", runs["4SF"], [1, 2, 3], [True] * 4, starts, goals),
                ("1SCNv3SF", runs["1SCNv3SF"], [1, 2, 3], [True] * 4, starts, goals),
                ("3SF", runs["3SF"], [0, 1, 2], [True] * 3, starts[1:], goals[1:]),
                ("1SCNv3SF-1SCN", runs["1SCNv3SF"], [1, 2, 3], [False, True, True, True],
                 starts, goals)):
            steps = np.where(np.isfinite(ep.arrival_times),
                             np.round(np.nan_to_num(ep.arrival_times) / DT), ep.positions.shape[0])
            if task.entropy_model == "learned":
                h = learned_entropy_profile(ep.positions, st, gl, np.array(obs), np.array(vis),
                                            steps, evaluation_entropy())
            else:
                h = entropy_profile(ep.positions, st, gl, np.array(obs), np.array(vis), steps)
            h = np.concatenate([h, np.zeros((T - h.shape[0], h.shape[1]))]) if h.shape[0] < T else h
            row["entropy"][label] = h.mean(axis=1).tolist()
        out.append(row)
    return out


@dataclass(frozen=True)
class CrowdResults:
    """The section 4.5 study (see the module docstring); JSON via :meth:`to_dict`."""

    scenarios: int
    seed: int
    quick: bool
    scn_params: Mapping[str, Any]
    times: Mapping[str, Spread]
    time_tests: Mapping[str, PairedTest]
    entropy_profile: Mapping[str, tuple[float, ...]]
    entropy_tests: Mapping[str, tuple[RoundTest, ...]]
    collisions: Mapping[str, int]
    arrivals: Mapping[str, int]
    claims: tuple[Claim, ...]
    wall_seconds: float = 0.0
    files: tuple[str, ...] = ()
    #: ``{experiment: {metric: mean over scenes}}``: agent 0's community metric set
    #: (:func:`community_means`).
    community: Mapping[str, Mapping[str, float | None]] = field(default_factory=dict)
    #: Fig. 4.6's entropy: ``"learned"`` (the evaluation model, as the thesis) or ``"analytic"``.
    entropy_model: str = "analytic"
    #: ``{comparison: p}`` of Student's unpaired test on the same per-scene means (the thesis
    #: does not say paired); beside :attr:`time_tests`.
    time_tests_unpaired: Mapping[str, float | None] = field(default_factory=dict)
    #: The workspace diameter, m (the thesis gives none; default 5).
    diameter: float = 5.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "study": "scn-crowd", "scenarios": self.scenarios, "seed": self.seed,
            "quick": self.quick, "scn_params": dict(self.scn_params), "dt": DT,
            "times": {k: v.to_dict() for k, v in self.times.items()},
            "time_tests": {k: v.to_dict() for k, v in self.time_tests.items()},
            "entropy_profile": {k: list(v) for k, v in self.entropy_profile.items()},
            "entropy_tests": {k: [t.to_dict() for t in v] for k, v in self.entropy_tests.items()},
            "collisions": dict(self.collisions), "arrivals": dict(self.arrivals),
            "claims": [c.to_dict() for c in self.claims], "wall_seconds": self.wall_seconds,
            "files": list(self.files),
            "community": {k: dict(v) for k, v in self.community.items()},
            "entropy_model": self.entropy_model,
            "time_tests_unpaired": dict(self.time_tests_unpaired), "diameter": self.diameter}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CrowdResults":
        """The inverse of :meth:`to_dict`."""
        return cls(
            scenarios=d["scenarios"], seed=d["seed"], quick=d["quick"],
            scn_params=dict(d["scn_params"]),
            times={k: Spread.from_dict(v) for k, v in d["times"].items()},
            time_tests={k: PairedTest.from_dict(v) for k, v in d["time_tests"].items()},
            entropy_profile={k: tuple(v) for k, v in d["entropy_profile"].items()},
            entropy_tests={k: tuple(RoundTest.from_dict(t) for t in v)
                           for k, v in d["entropy_tests"].items()},
            collisions=dict(d["collisions"]), arrivals=dict(d["arrivals"]),
            claims=tuple(Claim.from_dict(c) for c in d["claims"]),
            wall_seconds=d["wall_seconds"], files=tuple(d["files"]),
            community={k: dict(v) for k, v in d.get("community", {}).items()},
            entropy_model=d.get("entropy_model", "analytic"),
            time_tests_unpaired=dict(d.get("time_tests_unpaired", {})),
            diameter=float(d.get("diameter", 5.0)))


def _r(x: float | None) -> float | None:
    return None if x is None else round(x, 2)


def _checked_arguments(scenarios: Any, diameter: Any, scn_params: Mapping[str, Any] | None,
                       entropy_model: str) -> dict[str, Any]:
    """SCN's parameters (the defaults, then ``scn_params``), checked with the other arguments;
    :class:`CrowdStudyError` (or the planner's parameter error) names a bad one."""
    if isinstance(scenarios, bool) or not isinstance(scenarios, int) or scenarios < 2:
        raise CrowdStudyError(f"scenarios must be an integer >= 2, got {scenarios!r}")
    if not (isinstance(diameter, (int, float)) and math.isfinite(diameter) and diameter > 0):
        raise CrowdStudyError(f"diameter must be a positive number of metres, got {diameter!r}")
    if entropy_model not in ("learned", "analytic"):
        raise CrowdStudyError(f"entropy_model must be 'learned' or 'analytic', got "
                              f"{entropy_model!r}")
    params = {"warmup_steps": 5, "model": "learned", **dict(scn_params or {})}
    from planners.policies import get_planner

    get_planner("scn").validate_params(params, field_prefix="scn_params")
    return params


def run_crowd_study(*, scenarios: int = 50, seed: int = 0, out: Path | None = None,
                    quick: bool = False, workers: int | None = None, ray: str | None = None,
                    progress: bool = True, diameter: float = 5.0, time_limit: float = 30.0,
                    scn_params: Mapping[str, Any] | None = None,
                    entropy_model: str = "learned") -> CrowdResults:
    """Run the four experiments on ``scenarios`` scenes; write ``results.json`` and Figs. 4.5-4.6.

    SCN plans with the learned model (chapter 4's SCN; needs PyTorch) unless ``scn_params``
    says ``{"model": "analytic"}`` (a named variant). Fig. 4.6's entropy is the evaluation
    model's (``entropy_model="learned"``, :mod:`.crowd_entropy`, as the thesis) or chapter 3's
    analytic belief (``"analytic"``, a named variant)."""
    started = time.perf_counter()
    params = _checked_arguments(scenarios, diameter, scn_params, entropy_model)
    scenarios = min(scenarios, QUICK_SCENARIOS) if quick else scenarios
    tasks = [CrowdTask(tuple(range(s, min(scenarios, s + 5))), int(seed), float(diameter),
                       float(time_limit), params, entropy_model)
             for s in range(0, scenarios, 5)]
    rows = [r for chunk in run_tasks(run_crowd_chunk, tasks, workers=workers, ray=ray,
                                     progress=progress, desc="scn-crowd", unit="chunk")
            for r in chunk]
    per_scene = {e: np.array([np.nanmean(np.array(r["times"][e], float)) if
                              np.isfinite(np.array(r["times"][e], float)).any() else np.nan
                              for r in rows]) for e in EXPERIMENTS[:3]}
    times = {e: spread(np.concatenate([np.array(r["times"][e], float) for r in rows]))
             for e in EXPERIMENTS[:3]}
    time_tests = {"1SCNv3SF-4SF": paired_test(per_scene["1SCNv3SF"], per_scene["4SF"]),
                  "1SCNv3SF-3SF": paired_test(per_scene["1SCNv3SF"], per_scene["3SF"])}
    unpaired = {f"1SCNv3SF-{e}": independent_p(per_scene["1SCNv3SF"], per_scene[e])
                for e in ("4SF", "3SF")}
    T = max(len(r["entropy"][e]) for r in rows for e in EXPERIMENTS)
    ent = {e: np.array([r["entropy"][e] + [0.0] * (T - len(r["entropy"][e])) for r in rows])
           for e in EXPERIMENTS}
    entropy_tests = {"1SCNv3SF-3SF": round_tests(ent["1SCNv3SF"], ent["3SF"]),
                     "1SCNv3SF-1SCN-3SF": round_tests(ent["1SCNv3SF-1SCN"], ent["3SF"])}
    claims = []
    t4, t3 = time_tests["1SCNv3SF-4SF"], time_tests["1SCNv3SF-3SF"]
    for key, t in (("time_vs_4SF", t4), ("time_vs_3SF", t3)):
        other = key.split("_")[-1]
        claims.append(Claim(key, f"SF agents reach their goals sooner in 1SCNv3SF than in {other} "
                                 "(p < 0.001)",
                            bool(t.t is not None and t.t < 0 and t.p is not None and t.p < 0.001),
                            f"{_r(t.mean_a)} s vs {_r(t.mean_b)} s, t = {_r(t.t)}, p = "
                            f"{None if t.p is None else f'{t.p:.2g}'}, {t.pairs} pairs"))
    for key, name in (("1SCNv3SF-3SF", "1SCNv3SF"), ("1SCNv3SF-1SCN-3SF", "1SCNv3SF-1SCN")):
        lower = [r.round for r in entropy_tests[key] if r.p is not None and r.p <= 0.022
                 and r.mean_a < r.mean_b]
        higher = [r.round for r in entropy_tests[key] if r.p is not None and r.p <= 0.022
                  and r.mean_a > r.mean_b]
        claims.append(Claim(f"entropy_{name}", f"{name}'s entropy drops significantly below 3SF's "
                                               "at some steps (p <= 0.022)",
                            bool(lower), f"lower at steps {lower}; higher at steps {higher}"))
    results = CrowdResults(
        scenarios=scenarios, seed=int(seed), quick=bool(quick), scn_params=params, times=times,
        time_tests=time_tests,
        entropy_profile={e: tuple(float(x) for x in ent[e].mean(axis=0)) for e in EXPERIMENTS},
        entropy_tests=entropy_tests,
        collisions={e: sum(r["collisions"][e] for r in rows) for e in EXPERIMENTS[:3]},
        arrivals={e: sum(r["arrived"][e] for r in rows) for e in EXPERIMENTS[:3]},
        claims=tuple(claims), wall_seconds=time.perf_counter() - started,
        community=community_means(rows), entropy_model=entropy_model,
        time_tests_unpaired=unpaired, diameter=float(diameter))
    if out is None:
        return results
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from studies.scn.figures import plot_crowd

    files = plot_crowd(results, out)
    results = replace(results, files=(str(out / "results.json"),) + tuple(map(str, files)),
                      wall_seconds=time.perf_counter() - started)
    (out / "results.json").write_text(json.dumps(results.to_dict(), indent=1))
    return results


#: The community metrics the printed report shows (all are in results.json), with units.
_COMMUNITY_PRINTED = (("agent_success", ""), ("agent_spl", ""), ("time", "s"),
                      ("path_length", "m"), ("jerk_avg", "m/s^3"),
                      ("personal_space_violation", ""), ("minimum_distance_to_person", "m"),
                      ("minimum_time_to_collision", "s"))


def format_crowd_report(results: CrowdResults) -> str:
    """Times (Fig. 4.5) and entropy comparisons (Fig. 4.6) with the thesis' claims."""
    model = dict(results.scn_params).get("model", "analytic")
    planning = ("the learned seq2seq model, as chapter 4" if model == "learned" else
                "NAMED VARIANT: chapter 3's analytic model (chapter 4's SCN: the learned one)")
    lines = [f"One SCN agent among Social Force agents (thesis section 4.5): {results.scenarios} "
             f"scenes of 4 agents on a {results.diameter:g} m circle, seed {results.seed}, SCN "
             f"{dict(results.scn_params)}"
             + (" [quick]" if results.quick else ""), f"SCN plans with {planning}",
             "entropy from agents 1-3's perspectives: " + (
                 "the learned, action-free evaluation model P(tau | M_T), as the thesis"
                 if results.entropy_model == "learned" else "NAMED VARIANT: chapter 3's analytic "
                 "model (the thesis: a learned evaluation model)"), "",
             f"{'experiment':<16} {'time (s), agents 1-3':>22} {'p25':>6} {'p75':>6} "
             f"{'arrived':>8} {'collisions':>10}"]
    for e in EXPERIMENTS[:3]:
        s = results.times[e]
        lines.append(f"{e:<16} {s.mean if s.mean is None else round(s.mean, 2):>22} "
                     f"{s.p25 if s.p25 is None else round(s.p25, 2):>6} "
                     f"{s.p75 if s.p75 is None else round(s.p75, 2):>6} "
                     f"{results.arrivals[e]:>8} {results.collisions[e]:>10}")
    for key, t in results.time_tests.items():
        unpaired = results.time_tests_unpaired.get(key)
        lines.append(f"  paired t-test {key}: t = {t.t if t.t is None else round(t.t, 2)}, "
                     f"p = {t.p if t.p is None else f'{t.p:.2g}'} {t.stars} ({t.pairs} scenes)"
                     + ("" if unpaired is None else
                        f"; Student's unpaired test on the same means: p = {unpaired:.2g}"))
    lines.append("")
    lines.append("mean entropy over agents 1-3 (bits) at steps 0, 5, 10, 15, 20, 25, 30:")
    for e in EXPERIMENTS:
        prof = results.entropy_profile[e]
        lines.append(f"  {e:<16} " + " ".join(f"{prof[k]:5.2f}" if k < len(prof) else "    -"
                                               for k in range(0, 31, 5)))
    lines.append("")
    if results.community:
        lines.append("agent 0 as the robot, community metric set (Francis et al. 2023), mean "
                     "over scenes: " + " | ".join(COMMUNITY_EXPERIMENTS))
        for name, unit in _COMMUNITY_PRINTED:
            lines.append(f"  {name + (' [' + unit + ']' if unit else ''):<34} " + " | ".join(
                "n/a" if results.community[e][name] is None else
                f"{results.community[e][name]:.3f}" for e in COMMUNITY_EXPERIMENTS))
        lines.append("  (agent_success / agent_spl: ADDITIONS ignoring wall contact: starts and "
                     "goals lie on the workspace circle)")
        lines.append("")
    lines.append("Thesis claims (section 4.5.2):")
    for c in results.claims:
        lines.append(f"  [{'reproduced' if c.reproduced else 'NOT reproduced'}] {c.text}: {c.measured}")
    lines.append(f"\n{results.wall_seconds:.1f} s")
    return "\n".join(lines)
