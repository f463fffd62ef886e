"""``socnav study``: build the legibility user study (thesis section 5.3.2).

``socnav study stimuli --count 15 --seed 0 --out var/stimuli`` designs the stimulus set and
renders the videos (``DIR/{sha256}.mp4``, cached by content) with
:func:`studies.legibility.pipeline.build_stimulus_videos`, prints it, saves every episode
(``DIR/episodes/{id}.npz``) and writes ``DIR/manifest.json``.

The candidates come from literal SM, SF at 1 m/s and at the thesis' 1.6 m/s, and ORCA
(``--planners``); the table and the manifest name each video's planner variant, and the
planner mix (count and complexity span per planner) is printed, because the planners reach
different parts of the range. ``--balance-planners`` balances them where the candidates allow.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from socnav.argtypes import positive_int


def _even_size(text: str) -> int:
    value = positive_int(text)
    if value < 16 or value % 2:
        raise argparse.ArgumentTypeError(f"must be an even number of pixels >= 16, got {value}")
    return value


def _planner_list(text: str) -> tuple[str, ...]:
    """``"sm;sf;sf:desired_speed=1.6;orca"`` (``;`` between variants; ``,`` also separates
    plain names) -> the variant specs."""
    from studies.legibility.stimuli import StimulusDesignError, parse_planner_variant

    parts = text.split(";") if (";" in text or ":" in text) else text.split(",")
    names = tuple(part.strip() for part in parts if part.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected planner names, e.g. sm,sf,orca")
    for name in names:
        try:
            parse_planner_variant(name)
        except StimulusDesignError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
    return names


def _workers(text: str) -> int:
    value = positive_int(text)
    if value > 256:
        raise argparse.ArgumentTypeError(f"at most 256 workers, got {value}")
    return value


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``socnav study`` and its subcommands."""
    from studies.legibility.stimuli import (DEFAULT_CANDIDATES, DEFAULT_PLANNERS,
                                            THESIS_COMPLEXITY_RANGE, THESIS_DURATION_RANGE)

    study = subparsers.add_parser("study", help="build user studies (legibility, section 5.3.2)",
                                  description="Build the thesis' user studies.")
    commands = study.add_subparsers(dest="study_command", metavar="SUBCOMMAND", required=True)
    p = commands.add_parser(
        "stimuli", help="design, render and list the legibility stimuli",
        description="Design the legibility stimulus set (5 agents, antipodal arcs, SM/SF/ORCA), "
                    "render the videos and write DIR/manifest.json.")
    p.add_argument("--count", type=positive_int, default=15, help="stimuli (default 15)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    p.add_argument("--out", type=Path, default=Path("var/stimuli"),
                   help="stimulus folder (default var/stimuli)")
    p.add_argument("--render", action=argparse.BooleanOptionalAction, default=True,
                   help="render the videos (default: yes)")
    p.add_argument("--size", type=_even_size, default=720, help="video side, pixels (default 720)")
    p.add_argument("--fps", type=positive_int, default=30, help="frames per second (default 30)")
    p.add_argument("--complexity-range", type=float, nargs=2, metavar=("LO", "HI"),
                   default=THESIS_COMPLEXITY_RANGE,
                   help="Complexity Index range (default: the thesis' 1.585 4.25)")
    p.add_argument("--duration-range", type=float, nargs=2, metavar=("LO", "HI"),
                   default=THESIS_DURATION_RANGE, help="video length range, s (default 6 16)")
    p.add_argument("--candidates", type=positive_int, default=DEFAULT_CANDIDATES,
                   help=f"most episodes to simulate (default {DEFAULT_CANDIDATES}; the design "
                        "stops once every target is matched)")
    p.add_argument("--planners", type=_planner_list, default=DEFAULT_PLANNERS,
                   help="planner variants NAME[:key=value,...], separated by ';' (or ',' "
                        "between plain names); default " + ";".join(DEFAULT_PLANNERS) +
                        " (literal SM, SF at 1 m/s and at the thesis' 1.6 m/s, ORCA)")
    p.add_argument("--balance-planners", action="store_true",
                   help="balance the planners over the complexity range where the candidates "
                        "allow it (equal shares, mixed along the range), keeping every target's "
                        "error within the tolerance")
    p.add_argument("--workers", type=_workers, default=max(1, min(8, os.cpu_count() or 1)),
                   help="processes simulating candidates (default: the CPUs, at most 8); the "
                        "design does not depend on it")
    p.add_argument("--best-effort", action="store_true",
                   help="if the range cannot be covered, keep the closest set instead of failing")
    p.add_argument("--json", action="store_true", help="print the manifest instead of a table")
    p.set_defaults(func=run_stimuli)


def _write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as handle:
            json.dump(data, handle, indent=1)
            handle.write("\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def format_table(stimuli: Any) -> str:
    """The stimulus table: id, planner variant, complexity, duration, pair, truth, passing time."""
    from studies.legibility.stimuli import planner_label

    head = f"{'id':<30} {'planner':<20} {'complexity':>10} {'duration_s':>10} {'pair':>6} " \
           f"{'truth':<6} {'passing_s':>9}"
    lines = [head, "-" * len(head)]
    for s in stimuli:
        label = planner_label(s.planner, s.params)
        lines.append(f"{s.id:<30} {label:<20} {s.complexity:>10.3f} {s.duration_s:>10.1f} "
                     f"{f'{s.red}->{s.blue}':>6} {s.truth:<6} {s.passing_time_s:>9.2f}")
    return "\n".join(lines)


def format_planner_mix(report: Any) -> str:
    """The planner mix of a design report: count and complexity span per planner, and the
    variant matched to each target (low to high)."""
    mix = report["planner_mix"]
    parts = [f"{name} {count} (complexity {mix['complexity'][name][0]:.3f}-"
             f"{mix['complexity'][name][1]:.3f})" for name, count in mix["planners"].items()]
    return (f"planner mix{' (balanced)' if report.get('balanced') else ''}: " + ", ".join(parts)
            + "\nplanner by target: " + " ".join(report["planner_by_target"]))


def run_stimuli(args: argparse.Namespace) -> int:
    """Handler of ``socnav study stimuli``."""
    from studies.legibility.pipeline import build_stimulus_videos, console_progress

    out: Path = args.out
    with console_progress() as progress:
        build = build_stimulus_videos(
            args.count, args.seed, out_dir=out, complexity_range=tuple(args.complexity_range),
            duration_range=tuple(args.duration_range), candidates=args.candidates,
            planners=args.planners, strict=not args.best_effort,
            balance_planners=args.balance_planners, workers=args.workers, render=args.render,
            size=args.size, fps=args.fps, progress=progress)
    design, practice = build.design, build.practice.stimulus

    episode_files: dict[str, str] = {}
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    for stimulus in (*design.stimuli, practice):
        name = f"episodes/{stimulus.id}.npz"
        stimulus.get_episode().save(out / name)
        episode_files[stimulus.id] = name

    design_seconds, render_seconds = build.design_seconds, build.render_seconds
    frames_rendered = build.frames_rendered
    manifest = build.manifest(episode_files=episode_files)
    manifest["design"]["design_seconds"] = round(design_seconds, 3)
    if args.render:
        manifest["render"] = {"size": args.size, "fps": args.fps,
                              "seconds": round(render_seconds, 3),
                              "frames_rendered": frames_rendered,
                              "frames_per_second": (round(frames_rendered / render_seconds, 1)
                                                    if frames_rendered and render_seconds > 0
                                                    else None)}
    _write_json(out / "manifest.json", manifest)

    if args.json:
        print(json.dumps(manifest, indent=1))
        return 0
    print(format_table(design.stimuli))
    report = design.report()
    print(f"\n{len(design.stimuli)} stimuli from {report['candidates_simulated']} simulated "
          f"candidates ({report['candidates_valid']} usable; rejected {report['rejected']}) "
          f"in {design_seconds:.1f} s; planners {report['planners']}"
          + (f" (missing: {report['planners_missing']})" if report["planners_missing"] else ""))
    print(f"complexity targets {report['targets'][0]}..{report['targets'][-1]}: "
          f"{'covered' if design.covered else 'NOT covered'} (max error {report['max_error']}, "
          f"tolerance {report['tolerance']}; best available {report['max_available_complexity']})")
    durations = [s.duration_s for s in design.stimuli]
    print(f"durations {min(durations):.1f}-{max(durations):.1f} s; episodes simulated per "
          f"variant {report['candidates_by_variant']}")
    print(format_planner_mix(report))
    print(f"practice: {practice.id} (complexity {practice.complexity:.3f}, "
          f"{practice.duration_s:.1f} s, truth {practice.truth})")
    if args.render:
        rate = manifest["render"]["frames_per_second"]
        print(f"rendered {frames_rendered} frames in {render_seconds:.1f} s"
              + (f" ({rate} frames/s)" if rate else " (all cached)") + f" into {out}")
    print(f"manifest: {out / 'manifest.json'}")
    if not design.covered:
        print("warning: the complexity range is not covered (best effort)", file=sys.stderr)
    return 0
