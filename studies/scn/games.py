"""The simulation study of thesis section 3.4.2: SCN against GREEDY in the 6 x 6 grid game.

Protocol: for every ``n`` in ``agents`` and every game index ``s < games``, one scenario of
:func:`planners.grid_game.sample_grid_scenario` is drawn from the seed
``task_seed(seed, n, s)``, and played twice, every agent running SCN (``lam = 0.2``, ``K = 3``)
and every agent running GREEDY, with the same tie-breaking stream ``task_seed(seed, n, s, 1)``,
with the thesis' action set (default) or the named variant ``"stay"``. Each game is completed, a
deadlock or a livelock (:meth:`planners.grid_game.GameRecord.outcome`; the rates are reported per
planner and ``n``). Two paired analyses: the thesis' over the games both planners completed
(unfinished games discarded), and one over all games with unfinished agents censored at
``max_rounds`` (:class:`~studies.scn.records.GameAnalysis`). Per round: the mean entropy over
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
from planners.grid_game import (ACTION_SETS, GAME_LAMBDA, GRID_SIZE, play_game,
                                sample_grid_scenario)
from planners.topology.inference import DEFAULT_SWAP_EPS
from planners.topology.strategies import DEFAULT_K
from studies.scn.records import (ANALYSES, Claim, GameAnalysis, GameCell, GamesConfig,
                                 GamesResults)
from studies.scn.statistics import paired_test, round_tests, spread
from studies.sweep import run_tasks, task_seed

__all__ = ["GamesStudyError", "OUTCOMES", "QUICK_GAMES", "run_games_study"]

#: Games per ``n`` with ``quick`` (a smoke run).
QUICK_GAMES = 6
#: The two planners, SCN first (the ``a`` of every paired test).
GAME_PLANNERS = ("scn", "greedy")
#: The outcomes of a game (:meth:`planners.grid_game.GameRecord.outcome`).
OUTCOMES = ("completed", "deadlock", "livelock")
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
    actions: str = "thesis"


@dataclass(frozen=True)
class GameOutcome:
    """One game played by both planners: per planner the arrays of
    :class:`~planners.grid_game.GameRecord` and its :meth:`~planners.grid_game.GameRecord.outcome`."""

    index: int
    entropy: dict
    distance: dict
    arrival: dict
    free: dict
    outcome: dict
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
                                     eps=task.eps, max_rounds=task.max_rounds,
                                     actions=task.actions)
        out.append(GameOutcome(
            index=s, entropy={p: r.entropy for p, r in rec.items()},
            distance={p: r.distance for p, r in rec.items()},
            arrival={p: r.arrival for p, r in rec.items()}, free={p: r.free for p, r in rec.items()},
            outcome={p: r.outcome for p, r in rec.items()},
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


def _empty_analysis(sample: str) -> GameAnalysis:
    empty = paired_test(np.zeros(0), np.zeros(0))
    none = {p: () for p in GAME_PLANNERS}
    return GameAnalysis(sample=sample, pairs=0, entropy_profile=none, progress_profile=none,
                        entropy_tests=(), progress_tests=(), entropy=empty, progress=empty,
                        time=empty, free=empty,
                        time_spread={p: spread(np.zeros(0)) for p in GAME_PLANNERS},
                        free_spread={p: spread(np.zeros(0)) for p in GAME_PLANNERS})


def _per_game(games: list[GameOutcome], p: str, length: int, max_rounds: int) -> dict:
    """Per-game arrays of planner ``p``: ``ent`` ``(G, L, n)`` bits, ``dist`` ``(G, L, n)`` tiles,
    ``arrival``, ``free`` ``(G, n)`` rounds (never: ``max_rounds``, censored), ``travel``
    ``(G,)`` mean entropy over travelling rounds, ``rate`` ``(G,)`` tiles/round."""
    ent = _pad([o.entropy[p] for o in games], length)
    dist = _pad([o.distance[p] for o in games], length)
    arrival = np.stack([o.arrival[p] for o in games]).astype(float)
    free = np.stack([o.free[p] for o in games]).astype(float)
    arrival[arrival < 0] = max_rounds
    free[free < 0] = max_rounds
    mask = np.arange(length)[None, :, None] < np.maximum(arrival[:, None, :], 1)
    travel = ((ent * mask).sum(axis=1) / mask.sum(axis=1)).mean(axis=1)
    last = np.stack([o.distance[p][-1] for o in games]).astype(float)
    rate = ((dist[:, 0, :] - last) / np.maximum(arrival, 1)).mean(axis=1)
    return {"ent": ent, "dist": dist, "arrival": arrival, "free": free, "travel": travel,
            "rate": rate}


def _analysis(sample: str, games: list[GameOutcome], max_rounds: int) -> GameAnalysis:
    """The paired analysis of ``games`` (see :class:`~studies.scn.records.GameAnalysis`)."""
    a, b = GAME_PLANNERS
    if not games:
        return _empty_analysis(sample)
    length = max(o.entropy[p].shape[0] for o in games for p in GAME_PLANNERS)
    g = {p: _per_game(games, p, length, max_rounds) for p in GAME_PLANNERS}
    ent = {p: g[p]["ent"].mean(axis=2) for p in GAME_PLANNERS}
    prog = {p: (g[p]["dist"][:, :-1] - g[p]["dist"][:, 1:]).mean(axis=2) for p in GAME_PLANNERS}
    return GameAnalysis(
        sample=sample, pairs=len(games),
        entropy_profile={p: tuple(float(x) for x in ent[p].mean(axis=0)) for p in GAME_PLANNERS},
        progress_profile={p: tuple(float(x) for x in prog[p].mean(axis=0)) for p in GAME_PLANNERS},
        entropy_tests=round_tests(ent[a], ent[b], 0),
        progress_tests=round_tests(prog[a], prog[b], 1),
        entropy=paired_test(g[a]["travel"], g[b]["travel"]),
        progress=paired_test(g[a]["rate"], g[b]["rate"]),
        time=paired_test(g[a]["arrival"].mean(axis=1), g[b]["arrival"].mean(axis=1)),
        free=paired_test(g[a]["free"].mean(axis=1), g[b]["free"].mean(axis=1)),
        time_spread={p: spread(g[p]["arrival"].ravel()) for p in GAME_PLANNERS},
        free_spread={p: spread(g[p]["free"].ravel()) for p in GAME_PLANNERS},
    )


def _cell(n: int, outcomes: list[GameOutcome], max_rounds: int) -> GameCell:
    completed = [o for o in outcomes if all(v == "completed" for v in o.outcome.values())]
    return GameCell(
        n=n, games=len(outcomes),
        outcomes={p: {k: sum(o.outcome[p] == k for o in outcomes) for k in OUTCOMES}
                  for p in GAME_PLANNERS},
        collisions={p: sum(o.collisions[p] for o in outcomes) for p in GAME_PLANNERS},
        analyses={"completed": _analysis("completed", completed, max_rounds),
                  "all": _analysis("all", outcomes, max_rounds)})


def _fmt(t) -> str:
    return (f"SCN {t.mean_a if t.mean_a is None else round(t.mean_a, 3)} vs GREEDY "
            f"{t.mean_b if t.mean_b is None else round(t.mean_b, 3)}, t = "
            f"{None if t.t is None else round(t.t, 2)}, p = "
            f"{None if t.p is None else f'{t.p:.2g}'} ({t.pairs} pairs)")


def _significant(t, sign: int) -> bool:
    return t.t is not None and t.p is not None and t.p < 0.05 and np.sign(t.t) == sign


def _analysis_claims(n: int, c: GameAnalysis) -> list[Claim]:
    tag = "" if c.sample == "completed" else "_all"
    where = "" if c.sample == "completed" else " [all games, unfinished censored]"
    sig_rounds = [r.round for r in c.entropy_tests
                  if r.p is not None and r.p < 0.05 and r.mean_a < r.mean_b]
    worse_rounds = [r.round for r in c.entropy_tests
                    if r.p is not None and r.p < 0.05 and r.mean_a > r.mean_b]
    return [
        Claim(f"entropy_n{n}{tag}", f"n={n}: SCN's entropy falls faster than GREEDY's "
                                    f"(significantly lower at some rounds){where}",
              bool(sig_rounds) and c.entropy.t is not None and c.entropy.t < 0,
              f"{_fmt(c.entropy)}; significantly lower at rounds {sig_rounds}, "
              f"higher at {worse_rounds}"),
        Claim(f"progress_n{n}{tag}", f"n={n}: SCN makes more progress per round{where}",
              _significant(c.progress, 1), _fmt(c.progress)),
        Claim(f"time_n{n}{tag}", f"n={n}: SCN reaches destinations sooner (p < 0.001){where}",
              _significant(c.time, -1) and c.time.p < 0.001, _fmt(c.time)),
        Claim(f"free_n{n}{tag}", f"n={n}: SCN agents get free sooner (p < 0.001){where}",
              _significant(c.free, -1) and c.free.p < 0.001, _fmt(c.free)),
    ]


def _claims(cells: dict[int, GameCell]) -> tuple[Claim, ...]:
    return tuple(claim for n, c in cells.items() for sample in ANALYSES
                 for claim in _analysis_claims(n, c.analyses[sample]))


def run_games_study(*, games: int = 200, agents: Sequence[int] = (3, 4), seed: int = 0,
                    out: Path | None = None, quick: bool = False, workers: int | None = None,
                    ray: str | None = None, progress: bool = True, lam: float = GAME_LAMBDA,
                    k: int = DEFAULT_K, eps: float = DEFAULT_SWAP_EPS,
                    max_rounds: int = 40, actions: str = "thesis") -> GamesResults:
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
            the rounds after which a game is unfinished.
        actions: the game's action set, ``"thesis"`` (default) or the named variant ``"stay"``
            (:data:`planners.grid_game.ACTION_SETS`).
    """
    started = time.perf_counter()
    if isinstance(games, bool) or not isinstance(games, (int, np.integer)) or games < 2:
        raise GamesStudyError(f"games must be an integer >= 2, got {games!r}")
    sizes = [int(n) for n in agents]
    if not sizes or any(n < 2 for n in sizes) or len(set(sizes)) != len(sizes):
        raise GamesStudyError(f"agents must be distinct integers >= 2, got {list(agents)}")
    if actions not in ACTION_SETS:
        raise GamesStudyError(f"actions must be one of {ACTION_SETS}, got {actions!r}")
    games = min(int(games), QUICK_GAMES) if quick else int(games)
    tasks = [GameTask(n, tuple(range(s, min(games, s + CHUNK))), int(seed), float(lam), int(k),
                      float(eps), int(max_rounds), actions)
             for n in sorted(sizes, reverse=True) for s in range(0, games, CHUNK)]
    chunks = run_tasks(run_game_chunk, tasks, workers=workers, ray=ray, progress=progress,
                       desc="scn-games", unit="chunk")
    by_n: dict[int, list[GameOutcome]] = {n: [] for n in sizes}
    for task, chunk in zip(tasks, chunks):
        by_n[task.n].extend(chunk)
    cells = {n: _cell(n, sorted(by_n[n], key=lambda o: o.index), int(max_rounds)) for n in sizes}
    config = GamesConfig(games=games, agents=tuple(sizes), seed=int(seed), quick=bool(quick),
                         lam=float(lam), k=int(k), eps=float(eps), max_rounds=int(max_rounds),
                         grid=GRID_SIZE, backend="ray" if ray else "local", actions=actions)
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
