"""The simulation study of thesis section 3.4.2: SCN against GREEDY in the 6 x 6 grid game.

Protocol: for every ``n`` in ``agents`` and every game index ``s < games``, one scenario of
:func:`planners.grid_game.sample_grid_scenario` is drawn from the seed
``task_seed(seed, n, s)``, and played twice, every agent running SCN (``lam = 0.2``, ``K = 3``)
and every agent running GREEDY, with the same tie-breaking stream ``task_seed(seed, n, s, 1)``.
Games not over after ``max_rounds`` rounds are deadlocks and are discarded, as in the thesis;
every test is paired over the games both planners finished. Per round: the mean entropy over
agents (SCN's inference for both planners, section 3.4.2) and the mean progress; per game: the
mean time to destination and the mean time to get free; paired Student's t-tests
(``scipy.stats.ttest_rel``) at every round and for each measure, with the thesis' marks
(``*`` p < 0.05, ``**`` < 0.01, ``***`` < 0.001).

Work goes through :func:`studies.sweep.run_tasks` (a process pool, or Ray), one task per chunk
of games; the results do not depend on the backend or the number of workers.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from planners.errors import SocnavError
from planners.grid_game import GAME_LAMBDA, GRID_SIZE, play_game, sample_grid_scenario
from planners.topology.inference import DEFAULT_SWAP_EPS
from planners.topology.strategies import DEFAULT_K
from studies.scn.records import Claim, GameCell, GamesConfig, GamesResults
from studies.scn.statistics import paired_test, round_tests, spread
from studies.sweep import run_tasks, task_seed

__all__ = ["GamesStudyError", "QUICK_GAMES", "format_games_report", "run_games_study"]

#: Games per ``n`` with ``quick`` (a smoke run).
QUICK_GAMES = 6
#: The two planners, SCN first (the ``a`` of every paired test).
GAME_PLANNERS = ("scn", "greedy")
#: Games per task.
CHUNK = 10


class GamesStudyError(SocnavError, ValueError):
    """Bad arguments of the games study."""


@dataclass(frozen=True)
class GameTask:
    """A chunk of games (picklable): ``n``, game indices, the study seed and the parameters."""

    n: int
    indices: tuple[int, ...]
    seed: int
    lam: float
    k: int
    eps: float
    max_rounds: int


@dataclass(frozen=True)
class GameOutcome:
    """One game played by both planners: per planner the arrays of :class:`~planners.grid_game.GameRecord`."""

    index: int
    entropy: dict
    distance: dict
    arrival: dict
    free: dict
    deadlock: dict
    collisions: dict


def run_game_chunk(task: GameTask) -> list[GameOutcome]:
    """Play the games of one task (runs in a worker)."""
    out = []
    for s in task.indices:
        scenario = sample_grid_scenario(task.n, np.random.default_rng(task_seed(task.seed, task.n, s)))
        rec = {}
        for planner in GAME_PLANNERS:
            rng = np.random.default_rng(task_seed(task.seed, task.n, s, 1))
            rec[planner] = play_game(scenario, planner, rng, lam=task.lam, k=task.k,
                                     eps=task.eps, max_rounds=task.max_rounds)
        out.append(GameOutcome(
            index=s, entropy={p: r.entropy for p, r in rec.items()},
            distance={p: r.distance for p, r in rec.items()},
            arrival={p: r.arrival for p, r in rec.items()}, free={p: r.free for p, r in rec.items()},
            deadlock={p: r.deadlock for p, r in rec.items()},
            collisions={p: r.collisions for p, r in rec.items()}))
    return out


def _pad(rows: list[np.ndarray], length: int) -> np.ndarray:
    """Stack ``(R_i, n)`` arrays into ``(G, length, n)``, repeating each one's last row."""
    out = []
    for r in rows:
        if r.shape[0] < length:
            r = np.concatenate([r, np.repeat(r[-1:], length - r.shape[0], axis=0)])
        out.append(r[:length])
    return np.stack(out)


def _cell(n: int, outcomes: list[GameOutcome]) -> GameCell:
    a, b = GAME_PLANNERS
    paired = [o for o in outcomes if not any(o.deadlock.values())]
    deadlocks = {p: sum(o.deadlock[p] for o in outcomes) for p in GAME_PLANNERS}
    collisions = {p: sum(o.collisions[p] for o in outcomes) for p in GAME_PLANNERS}
    if not paired:
        empty = paired_test(np.zeros(0), np.zeros(0))
        return GameCell(n=n, games=len(outcomes), deadlocks=deadlocks, pairs=0,
                        collisions=collisions, entropy_profile={a: (), b: ()},
                        progress_profile={a: (), b: ()}, entropy_tests=(), progress_tests=(),
                        entropy=empty, progress=empty, time=empty, free=empty,
                        time_spread={p: spread(np.zeros(0)) for p in GAME_PLANNERS},
                        free_spread={p: spread(np.zeros(0)) for p in GAME_PLANNERS})
    length = max(o.entropy[p].shape[0] for o in paired for p in GAME_PLANNERS)
    ent = {p: _pad([o.entropy[p] for o in paired], length).mean(axis=2) for p in GAME_PLANNERS}
    dist = {p: _pad([o.distance[p] for o in paired], length) for p in GAME_PLANNERS}
    prog = {p: (dist[p][:, :-1] - dist[p][:, 1:]).mean(axis=2) for p in GAME_PLANNERS}
    arrival = {p: np.stack([o.arrival[p] for o in paired]).astype(float) for p in GAME_PLANNERS}
    free = {p: np.stack([o.free[p] for o in paired]).astype(float) for p in GAME_PLANNERS}

    def travelling_entropy(p: str) -> np.ndarray:
        e = _pad([o.entropy[p] for o in paired], length)  # (G, L, n)
        steps = np.arange(length)[None, :, None]
        mask = steps < np.maximum(arrival[p][:, None, :], 1)
        return ((e * mask).sum(axis=1) / mask.sum(axis=1)).mean(axis=1)

    def rate(p: str) -> np.ndarray:
        d0 = dist[p][:, 0, :]
        return (d0 / np.maximum(arrival[p], 1)).mean(axis=1)

    return GameCell(
        n=n, games=len(outcomes), deadlocks=deadlocks, pairs=len(paired), collisions=collisions,
        entropy_profile={p: tuple(float(x) for x in ent[p].mean(axis=0)) for p in GAME_PLANNERS},
        progress_profile={p: tuple(float(x) for x in prog[p].mean(axis=0)) for p in GAME_PLANNERS},
        entropy_tests=round_tests(ent[a], ent[b], 0),
        progress_tests=round_tests(prog[a], prog[b], 1),
        entropy=paired_test(travelling_entropy(a), travelling_entropy(b)),
        progress=paired_test(rate(a), rate(b)),
        time=paired_test(arrival[a].mean(axis=1), arrival[b].mean(axis=1)),
        free=paired_test(free[a].mean(axis=1), free[b].mean(axis=1)),
        time_spread={p: spread(arrival[p].ravel()) for p in GAME_PLANNERS},
        free_spread={p: spread(free[p].ravel()) for p in GAME_PLANNERS},
    )


def _claims(cells: dict[int, GameCell]) -> tuple[Claim, ...]:
    out = []
    for n, c in cells.items():
        def fmt(t):
            return (f"SCN {t.mean_a if t.mean_a is None else round(t.mean_a, 3)} vs GREEDY "
                    f"{t.mean_b if t.mean_b is None else round(t.mean_b, 3)}, t = "
                    f"{None if t.t is None else round(t.t, 2)}, p = "
                    f"{None if t.p is None else f'{t.p:.2g}'} ({t.pairs} pairs)")
        sig_rounds = [r.round for r in c.entropy_tests
                      if r.p is not None and r.p < 0.05 and r.mean_a < r.mean_b]
        worse_rounds = [r.round for r in c.entropy_tests
                        if r.p is not None and r.p < 0.05 and r.mean_a > r.mean_b]
        out.append(Claim(f"entropy_n{n}", f"n={n}: SCN's entropy falls faster than GREEDY's "
                                           "(significantly lower at some rounds)",
                         bool(sig_rounds) and c.entropy.t is not None and c.entropy.t < 0,
                         f"{fmt(c.entropy)}; significantly lower at rounds {sig_rounds}, "
                         f"higher at {worse_rounds}"))
        ok = lambda t, sign: (t.t is not None and t.p is not None and t.p < 0.05  # noqa: E731
                              and np.sign(t.t) == sign)
        out.append(Claim(f"progress_n{n}", f"n={n}: SCN makes more progress per round",
                         ok(c.progress, 1), fmt(c.progress)))
        out.append(Claim(f"time_n{n}", f"n={n}: SCN reaches destinations sooner (p < 0.001)",
                         ok(c.time, -1) and c.time.p < 0.001, fmt(c.time)))
        out.append(Claim(f"free_n{n}", f"n={n}: SCN agents get free sooner (p < 0.001)",
                         ok(c.free, -1) and c.free.p < 0.001, fmt(c.free)))
    return tuple(out)


def run_games_study(*, games: int = 200, agents: Sequence[int] = (3, 4), seed: int = 0,
                    out: Path | None = None, quick: bool = False, workers: int | None = None,
                    ray: str | None = None, progress: bool = True, lam: float = GAME_LAMBDA,
                    k: int = DEFAULT_K, eps: float = DEFAULT_SWAP_EPS,
                    max_rounds: int = 40) -> GamesResults:
    """Run the section 3.4.2 study; write ``results.json`` and Figs. 3.11-3.13 into ``out``.

    Args:
        games: games per number of agents (thesis: 200); ``quick`` caps it at
            :data:`QUICK_GAMES`.
        agents: numbers of agents (thesis: 3 and 4).
        seed: study seed.
        out: output folder (created), or ``None`` to write nothing.
        workers, ray: the :func:`studies.sweep.run_tasks` backend.
        progress: a progress bar on stderr.
        lam, k, eps, max_rounds: SCN's eq. 3.22 weight, Yen paths, eq. 3.19 epsilon (tiles),
            the deadlock limit.
    """
    started = time.perf_counter()
    if isinstance(games, bool) or not isinstance(games, (int, np.integer)) or games < 2:
        raise GamesStudyError(f"games must be an integer >= 2, got {games!r}")
    sizes = [int(n) for n in agents]
    if not sizes or any(n < 2 for n in sizes) or len(set(sizes)) != len(sizes):
        raise GamesStudyError(f"agents must be distinct integers >= 2, got {list(agents)}")
    games = min(int(games), QUICK_GAMES) if quick else int(games)
    tasks = [GameTask(n, tuple(range(s, min(games, s + CHUNK))), int(seed), float(lam), int(k),
                      float(eps), int(max_rounds))
             for n in sorted(sizes, reverse=True) for s in range(0, games, CHUNK)]
    chunks = run_tasks(run_game_chunk, tasks, workers=workers, ray=ray, progress=progress,
                       desc="scn-games", unit="chunk")
    by_n: dict[int, list[GameOutcome]] = {n: [] for n in sizes}
    for task, chunk in zip(tasks, chunks):
        by_n[task.n].extend(chunk)
    cells = {n: _cell(n, sorted(by_n[n], key=lambda o: o.index)) for n in sizes}
    config = GamesConfig(games=games, agents=tuple(sizes), seed=int(seed), quick=bool(quick),
                         lam=float(lam), k=int(k), eps=float(eps), max_rounds=int(max_rounds),
                         grid=GRID_SIZE, backend="ray" if ray else "local")
    results = GamesResults(cells=cells, claims=_claims(cells), config=config,
                           wall_seconds=time.perf_counter() - started)
    if out is None:
        return results
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from studies.scn.figures import plot_games

    figures = plot_games(results, out)
    results = replace(results, files=(str(out / "results.json"),) + tuple(str(f) for f in figures),
                      wall_seconds=time.perf_counter() - started)
    (out / "results.json").write_text(json.dumps(results.to_dict(), indent=1))
    return results


def _num(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _p(x: float | None) -> str:
    return "-" if x is None else f"{x:.2g}"


def format_games_report(results: GamesResults) -> str:
    """The study's table (entropy, progress, time, time to get free; SCN vs GREEDY) and claims."""
    c = results.config
    lines = [f"SCN vs GREEDY, {c.grid} x {c.grid} grid game (thesis section 3.4.2): {c.games} games "
             f"per n, lambda = {c.lam}, K = {c.k}, eps = {c.eps} tiles, seed {c.seed}"
             + (" [quick]" if c.quick else ""), ""]
    header = (f"{'n':>2} {'measure':<34} {'SCN':>8} {'GREEDY':>8} {'t':>7} {'p':>8}  pairs")
    lines.append(header)
    lines.append("-" * len(header))
    names = (("entropy", "entropy, bits (travelling rounds)"),
             ("progress", "progress, tiles/round"), ("time", "time to destination, rounds"),
             ("free", "time to get free, rounds"))
    for n, cell in results.cells.items():
        for key, label in names:
            t = getattr(cell, key)
            lines.append(f"{n:>2} {label:<34} {_num(t.mean_a):>8} {_num(t.mean_b):>8} "
                         f"{_num(t.t):>7} {_p(t.p):>8}{t.stars:<3} {t.pairs}")
        lines.append(f"   deadlocks (discarded): SCN {cell.deadlocks['scn']}, GREEDY "
                     f"{cell.deadlocks['greedy']} of {cell.games}; collisions: SCN "
                     f"{cell.collisions['scn']}, GREEDY {cell.collisions['greedy']}")
        for name, tests in (("entropy", cell.entropy_tests), ("progress", cell.progress_tests)):
            marks = " ".join(f"{r.round}{r.stars}{'+' if r.mean_a > r.mean_b else '-'}"
                             for r in tests if r.stars)
            lines.append(f"   {name} rounds with p < 0.05 (+: SCN higher, -: SCN lower): "
                         f"{marks or 'none'}")
    lines.append("")
    lines.append("Thesis claims (section 3.4.2):")
    for claim in results.claims:
        lines.append(f"  [{'reproduced' if claim.reproduced else 'NOT reproduced'}] {claim.text}: "
                     f"{claim.measured}")
    lines.append(f"\n{results.wall_seconds:.1f} s")
    return "\n".join(lines)
