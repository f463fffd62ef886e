"""``socnav bench scn-games`` and ``socnav bench scn-crowd``: the SCN studies of thesis chapters 3-4.

``scn-antipodal`` runs homogeneous continuous SCN in antipodal scenes (``socnav sim``'s setting,
dt 0.1 s) and prints completion, freeze and collision rates per ``n``
(:mod:`studies.scn.antipodal`); ``--fallback`` and ``--replan-period`` select the named
variants.

``scn-crowd`` runs the section 4.5 study (one SCN agent among Social Force agents), prints the
times (Fig. 4.5) and entropy comparisons (Fig. 4.6) with paired t-tests and writes
``results.json`` and the two figures.

``scn-games`` runs the section 3.4.2 study (SCN vs GREEDY in the 6 x 6 grid game), prints the
completion, deadlock and livelock rates, the table (entropy, progress, time to destination, time
to get free, with paired t-tests; over the games both completed, the thesis', and over all
games) and the thesis' claims, and writes ``results.json`` and Figs. 3.11-3.13 (PNG, SVG) into
``--out``. ``--actions`` picks the game's action set: ``thesis`` (stay only when no neighbouring
square is free), the named variant ``stay`` (ours: staying always allowed), or ``both``
(default): the thesis' game into ``--out``, the variant into ``--out/stay``, and both side by
side (``scn_games_actions_n{N}``, ``actions.txt``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from socnav.argtypes import float_in, fraction, int_at_least, integer
from socnav.bench_study_cli import parse_agents
from socnav.written import print_written

#: Where the studies write by default (relative to the working directory).
DEFAULT_GAMES_OUT = Path("var/study-scn-games")
DEFAULT_CROWD_OUT = Path("var/study-scn-crowd")
DEFAULT_ANTIPODAL_OUT = Path("var/study-scn-antipodal")


def _backend(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int_at_least(1), default=None, metavar="W",
                        help="local worker processes (default: the CPU count)")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="run the tasks on a Ray cluster: 'auto' or an address such as "
                             "ray://head:10001 (needs the ray package); same results as locally")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``scn-games``, ``scn-antipodal`` and ``scn-crowd`` under ``socnav bench``."""
    games = subparsers.add_parser(
        "scn-games",
        help="the thesis' section 3.4.2 study: SCN vs GREEDY in the 6x6 grid game (Figs 3.11-3.13)",
        description="Play the same random 6x6 grid games with SCN (lambda 0.2, K 3) and GREEDY "
                    "agents; print the table with paired t-tests and write results.json and "
                    "Figs. 3.11-3.13 (PNG, SVG).")
    games.add_argument("--games", type=int_at_least(2), default=200, metavar="N",
                       help="games per number of agents (default 200, as the thesis)")
    games.add_argument("--agents", type=parse_agents, default=[3, 4], metavar="LIST",
                       help="numbers of agents, comma-separated (default 3,4)")
    games.add_argument("--seed", type=integer, default=0, metavar="S", help="study seed (default 0)")
    games.add_argument("--out", type=Path, default=DEFAULT_GAMES_OUT, metavar="DIR",
                       help=f"output folder (default {DEFAULT_GAMES_OUT})")
    games.add_argument("--quick", action="store_true", help="6 games per size: a smoke run")
    games.add_argument("--lam", type=fraction, default=0.2, metavar="L",
                       help="SCN's lambda of eq. 3.22 (default 0.2, as the thesis)")
    games.add_argument("--actions", choices=("thesis", "stay", "both"), default="both",
                       help="the game's action set: thesis (stay only when no neighbouring square "
                            "is free, section 3.4.1), stay (NAMED VARIANT, ours: staying always "
                            "allowed) or both, side by side (default)")
    _backend(games)
    games.set_defaults(func=handle_games)

    _add_antipodal(subparsers)
    crowd = subparsers.add_parser(
        "scn-crowd",
        help="the thesis' section 4.5 study: 1 SCN agent among Social Force agents (Figs 4.5-4.6)",
        description="Run 4SF, 1SCNv3SF, 3SF and the 1SCNv3SF-1SCN playback on the same random "
                    "4-agent circle scenes; print times and entropy comparisons with paired "
                    "t-tests and write results.json and Figs. 4.5-4.6 (PNG, SVG).")
    crowd.add_argument("--scenarios", type=int_at_least(2), default=50, metavar="N",
                       help="scenes (default 50, as the thesis)")
    crowd.add_argument("--seed", type=integer, default=0, metavar="S", help="study seed (default 0)")
    crowd.add_argument("--out", type=Path, default=DEFAULT_CROWD_OUT, metavar="DIR",
                       help=f"output folder (default {DEFAULT_CROWD_OUT})")
    crowd.add_argument("--quick", action="store_true", help="4 scenes: a smoke run")
    crowd.add_argument("--diameter", type=float_in(2.0, 20.0), default=5.0, metavar="M",
                       help="workspace diameter in metres, 2-20 (default 5; the thesis gives "
                            "none)")
    crowd.add_argument("--model", choices=("analytic", "learned"), default="learned",
                       help="the SCN agent's topology model (default learned, as chapter 4's "
                            "SCN: the shipped seq2seq LSTM, needs PyTorch; analytic: a NAMED "
                            "VARIANT, chapter 3's analytic model)")
    crowd.add_argument("--entropy-model", choices=("learned", "analytic"), default="learned",
                       help="Fig. 4.6's entropy (default learned: the shipped action-free "
                            "evaluation model P(tau | M_T), as the thesis; analytic: a NAMED "
                            "VARIANT, chapter 3's analytic belief)")
    _backend(crowd)
    crowd.set_defaults(func=handle_crowd)


def _add_antipodal(subparsers: argparse._SubParsersAction) -> None:
    ap = subparsers.add_parser(
        "scn-antipodal",
        help="homogeneous SCN in antipodal scenes: completion, freezes and collisions per n",
        description="Every agent runs continuous SCN in the antipodal scenes of socnav sim "
                    "(5 m circle, dt 0.1 s, 30 s); print per n the episodes completed, frozen "
                    "(unfinished, travelling agents moved < 0.05 m in the last 5 s), unfinished "
                    "but moving, and with a collision; write results.json.")
    ap.add_argument("--agents", type=parse_agents, default=[2, 3, 4, 5, 6], metavar="LIST",
                    help="numbers of agents (default 2,3,4,5,6)")
    ap.add_argument("--seeds", type=int_at_least(1), default=20, metavar="N",
                    help="scenes per n (default 20)")
    ap.add_argument("--first-seed", type=integer, default=0, metavar="S",
                    help="seeds S .. S+N-1 (default 0; the SCN defaults were chosen on 100-119)")
    ap.add_argument("--replan-period", type=float_in(0.0, 60.0), default=None, metavar="SEC",
                    help="SCN's replan_period (default 0.2 s, the thesis' dt; 0: every step)")
    ap.add_argument("--fallback", choices=("stop", "clearest"), default=None,
                    help="SCN's fallback with no collision-free action (default stop; clearest "
                         "is a named variant)")
    ap.add_argument("--model", choices=("analytic", "learned"), default=None,
                    help="SCN's topology model (default analytic; learned needs PyTorch)")
    ap.add_argument("--out", type=Path, default=DEFAULT_ANTIPODAL_OUT, metavar="DIR",
                    help=f"output folder (default {DEFAULT_ANTIPODAL_OUT})")
    ap.add_argument("--workers", type=int_at_least(1), default=None, metavar="W",
                    help="local worker processes (default: the CPU count)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    ap.set_defaults(func=handle_antipodal)


def handle_antipodal(args: argparse.Namespace) -> int:
    """Run the antipodal SCN study; print the table, write results.json."""
    import json

    from studies.scn.antipodal import format_antipodal_report, run_antipodal_study

    params = {k: v for k, v in (("replan_period", args.replan_period),
                                ("fallback", args.fallback), ("model", args.model))
              if v is not None}
    result = run_antipodal_study(agents=args.agents,
                                 seeds=range(args.first_seed, args.first_seed + args.seeds),
                                 params=params, workers=args.workers,
                                 progress=not args.no_progress)
    print(format_antipodal_report(result))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(result, indent=1))
    print_written([args.out / "results.json"])
    return 0



def handle_games(args: argparse.Namespace) -> int:
    """Run the games study; print the report and the files written."""
    from studies.scn import format_action_sets, format_games_report, run_games_study
    from studies.scn.figures import plot_action_sets

    sets = ("thesis", "stay") if args.actions == "both" else (args.actions,)
    runs, files = {}, []
    for actions in sets:
        out = args.out / "stay" if args.actions == "both" and actions == "stay" else args.out
        runs[actions] = run_games_study(
            games=args.games, agents=args.agents, seed=args.seed, out=out, quick=args.quick,
            workers=args.workers, ray=args.ray, progress=not args.no_progress, lam=args.lam,
            actions=actions)
        print(format_games_report(runs[actions]))
        print()
        files += runs[actions].files
    if len(runs) > 1:
        text = format_action_sets(runs)
        print(text)
        (args.out / "actions.txt").write_text(text + "\n")
        files += [str(args.out / "actions.txt")] + [str(p) for p in plot_action_sets(runs, args.out)]
    print_written(files)
    return 0


def handle_crowd(args: argparse.Namespace) -> int:
    """Run the crowd study; print the report and the files written."""
    from studies.scn.crowd import format_crowd_report, run_crowd_study

    results = run_crowd_study(scenarios=args.scenarios, seed=args.seed, out=args.out,
                              quick=args.quick, workers=args.workers, ray=args.ray,
                              progress=not args.no_progress, scn_params={"model": args.model},
                              entropy_model=args.entropy_model, diameter=args.diameter)
    print(format_crowd_report(results))
    print_written(results.files)
    return 0
