"""``socnav sim``: run one seeded episode and print its metrics and braid.

Bounds (exit 2 with a message, never a traceback): ``--agents`` 1 .. :data:`~socnav.argtypes.MAX_AGENTS`
(and the generator's capacity check: a crowd that cannot fit the workspace is refused at once),
``--seed`` 0 .. 2**63 - 1, ``--params`` only for registered planners and their documented
parameters (the known ones are listed), ``--planner`` without empty parts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from planners.errors import InvalidScenario
from planners.world import PolicyAssignment
from socnav.argtypes import agent_count, seed


def parse_population(spec: str, n: int, params: dict[str, dict[str, Any]]) -> tuple[PolicyAssignment, ...]:
    """Turn ``"sm"`` or ``"sm:1,sf:3"`` into policy assignments for ``n`` agents.

    A bare name drives every agent; ``name:count`` pairs assign consecutive agents and their
    counts must add up to ``n``. ``params`` maps planner names to their parameters.
    """
    parts = [part.strip() for part in spec.split(",")]
    if not spec.strip() or not all(parts):
        raise InvalidScenario("planner", spec, "expected a planner name or name:count pairs, "
                                               "without empty parts (e.g. sm or sm:1,sf:3)")
    if len(parts) == 1 and ":" not in parts[0]:
        return (PolicyAssignment(parts[0], tuple(range(n)), params.get(parts[0], {})),)
    assignments = []
    first = 0
    for part in parts:
        name, _, count_text = part.partition(":")
        try:
            if len(count_text.strip()) > 6:
                raise ValueError(count_text)
            count = int(count_text)
        except ValueError:
            raise InvalidScenario("planner", part, "expected name:count, e.g. sm:1,sf:3") from None
        if count < 1:
            raise InvalidScenario("planner", part, "a count must be >= 1")
        assignments.append(PolicyAssignment(name, tuple(range(first, first + count)),
                                            params.get(name, {})))
        first += count
    if first != n:
        raise InvalidScenario("planner", spec, f"the counts add up to {first}, not --agents {n}")
    return tuple(assignments)


#: The longest ``--params`` text accepted.
MAX_PARAMS_CHARS = 10_000


def _json_object(text: str) -> dict[str, dict[str, Any]]:
    """``--params``: ``{"planner": {"param": value}}`` for registered planners and their
    documented parameters (each checked by the planner's own validation)."""
    from planners.errors import InvalidScenario
    from planners.policies import available
    from planners.registry import validate_assignment

    if len(text) > MAX_PARAMS_CHARS:
        raise argparse.ArgumentTypeError(f"at most {MAX_PARAMS_CHARS} characters")
    try:
        value = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as error:
        raise argparse.ArgumentTypeError(f"not JSON: {error}") from None
    if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
        raise argparse.ArgumentTypeError('expected {"planner": {"param": value, ...}, ...}')
    known = available()
    for name, params in value.items():
        if name not in known:
            raise argparse.ArgumentTypeError(
                f"unknown planner {name!r} (known: {', '.join(sorted(known))})")
        try:
            validate_assignment(name, params, field_prefix=name)
        except InvalidScenario as error:
            raise argparse.ArgumentTypeError(str(error)) from None
    return value


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``socnav sim``."""
    from planners.scenarios import GENERATORS

    parser = subparsers.add_parser(
        "sim", help="run one seeded episode; print its metrics and braid",
        description="Run one seeded episode and print its metrics and braid word.")
    parser.add_argument("--scenario", choices=sorted(GENERATORS), default="antipodal",
                        help="scenario generator (default: antipodal)")
    parser.add_argument("--agents", type=agent_count, default=5,
                        help="number of agents (1 .. 10000; the scenario refuses more than fit "
                             "its workspace)")
    parser.add_argument("--planner", default="sm",
                        help="a planner for everyone ('sm') or a mix ('sm:1,sf:3'); "
                             "see --list-planners")
    parser.add_argument("--params", type=_json_object, default={},
                        help='planner parameters as JSON, e.g. \'{"sm": {"lam": 0.5}}\'')
    parser.add_argument("--seed", type=seed, default=0, help="scenario seed (0 .. 2**63-1)")
    parser.add_argument("--out", type=Path, help="save the episode (.npz)")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("--list-planners", action="store_true",
                        help="list the registered planners and exit")
    parser.set_defaults(func=run_sim)


def run_sim(args: argparse.Namespace) -> int:
    """Handler of ``socnav sim``."""
    from planners.metrics import episode_metrics
    from planners.policies import available
    from planners.scenarios import generate
    from planners.sim import simulate
    from planners.topology import Braid

    if args.list_planners:
        for name, summary in available().items():
            print(f"{name:10s} {summary}")
        return 0
    policies = parse_population(args.planner, args.agents, args.params)
    unused = sorted(set(args.params) - {assignment.planner for assignment in policies})
    if unused:
        raise InvalidScenario("params", unused, "parameters for planners that drive no agent "
                                                f"(--planner {args.planner})")
    scenario = generate(args.scenario, args.agents, seed=args.seed, policies=policies)
    episode = simulate(scenario)
    metrics = episode_metrics(episode)
    braid = Braid.from_trajectories(episode.positions, episode.times, perturb_on_coincidence=True)
    if args.out:
        path = episode.save(args.out)
        metrics["saved"] = str(path)
    if args.json:
        print(json.dumps({"metrics": metrics, "braid": list(braid.word)}, indent=2))
        return 0
    print(f"scenario {scenario.name}, {scenario.n} agents, seed {scenario.seed}, "
          f"planners {args.planner}")
    for key, value in metrics.items():
        if key.endswith("_per_agent") or key == "braid_word":  # per-agent detail: see --json
            continue
        print(f"  {key:24s} {_fmt(value)}")
    word = " ".join(f"{g:+d}" for g in braid.word) or "(identity)"
    print(f"  {'braid word':24s} {word}")
    return 0


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4f}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)
