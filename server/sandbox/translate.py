"""Between the sandbox's messages (:mod:`server.sandbox.protocol`) and the kernel's objects.

Page to kernel: a ``setup`` or ``generate`` message becomes a validated
:class:`planners.world.Scenario` (the kernel's :class:`~planners.errors.InvalidScenario` says
what is wrong, with the agents a ``policies[k]`` is about added). Kernel to page: the loaded
scenario, a simulation step, Social Momentum's diagnostics and refusals become JSON-ready
message dicts. Numbers go through :mod:`planners.jsonsafe` (NaN and infinities become ``null``).

Nothing here branches on a workspace's class: a workspace is built by
:func:`planners.world.workspace_from_dict` and drawn from its ``outline()``.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
from typing import Any, Optional

import numpy as np

from planners.errors import InvalidScenario
from planners.jsonsafe import array_json, finite_or_none
from planners.scenarios import GENERATORS
from planners.world import (WORKSPACE_KINDS, PolicyAssignment, Scenario, Workspace,
                            workspace_from_dict)
from server.sandbox import protocol as p

#: Generator arguments the sandbox sets itself (not "options").
RESERVED_OPTIONS = frozenset({"n", "seed", "planner", "params", "policies", "dt", "time_limit",
                              "rng"})
#: The sandbox's defaults for workspace fields a ``setup`` leaves out, metres, where they differ
#: from the kernel's (the workspace classes' own defaults, used for every other field): the
#: page's form offers an 8 m hallway.
SANDBOX_WORKSPACE_DEFAULTS: dict[str, dict[str, Any]] = {"rectangle": {"width": 8.0}}
#: How the live braid is projected, in words (the kernel's default projection, angle 0).
PROJECTION_TEXT = "the x axis (angle 0): strands ordered by x, time upward"
#: An error's offending value is cut to this many items (lists, dicts) and characters (reprs).
MAX_ERROR_ITEMS = 50
MAX_ERROR_REPR = 200


# --------------------------------------------------------------------------- page -> kernel


def workspace_defaults(kind: str) -> dict[str, Any]:
    """The fields a workspace of ``kind`` gets when a ``setup`` leaves them out: its class's
    dataclass defaults, then :data:`SANDBOX_WORKSPACE_DEFAULTS`."""
    cls = WORKSPACE_KINDS[kind]
    defaults: dict[str, Any] = {}
    if dataclasses.is_dataclass(cls):
        defaults = {f.name: f.default for f in dataclasses.fields(cls)
                    if f.default is not dataclasses.MISSING}
    return {**defaults, **SANDBOX_WORKSPACE_DEFAULTS.get(kind, {})}


def workspace_from_message(message: p.WorkspaceIn) -> Workspace:
    """The kernel's workspace of a ``setup`` message's ``workspace`` (any kind of
    :data:`planners.world.WORKSPACE_KINDS`).

    Raises:
        InvalidScenario: the kernel's refusal, naming the field (e.g. ``workspace.diameter``).
    """
    given = message.model_dump(exclude_none=True)
    return workspace_from_dict({**workspace_defaults(message.kind), **given})


def group_policies(agents: list[p.AgentIn]) -> tuple[PolicyAssignment, ...]:
    """One :class:`PolicyAssignment` per distinct (planner, params), in order of first use."""
    groups: dict[tuple[str, str], list[int]] = {}
    params_of: dict[tuple[str, str], dict[str, Any]] = {}
    for i, agent in enumerate(agents):
        key = (agent.planner, repr(sorted(agent.params.items())))
        groups.setdefault(key, []).append(i)
        params_of[key] = dict(agent.params)
    return tuple(PolicyAssignment(planner, tuple(members), params_of[(planner, pk)])
                 for (planner, pk), members in groups.items())


def scenario_from_setup(message: p.SetupIn) -> Scenario:
    """The validated scenario of a ``setup`` message.

    Raises:
        InvalidScenario: the kernel's message (naming the field and value); for a planner or a
            parameter, it also says which agents ``policies[k]`` is.
    """
    workspace = workspace_from_message(message.workspace)
    policies = group_policies(message.agents)
    try:
        return Scenario(workspace=workspace,
                        starts=np.array([a.start for a in message.agents], dtype=float),
                        goals=np.array([a.goal for a in message.agents], dtype=float),
                        radii=np.array([a.radius for a in message.agents], dtype=float),
                        preferred_speeds=np.array([a.speed for a in message.agents], dtype=float),
                        policies=policies, dt=message.dt, time_limit=message.time_limit,
                        seed=message.seed, name=message.name)
    except InvalidScenario as error:
        raise explain_policy(error, policies) from None


def explain_policy(error: InvalidScenario, policies: tuple[PolicyAssignment, ...]
                   ) -> InvalidScenario:
    """Add "policies[k] is planner X of agents [...]" to a message about ``policies[k]``."""
    if error.field.startswith("policies["):
        try:
            k = int(error.field[len("policies["):error.field.index("]")])
            assignment = policies[k]
        except (ValueError, IndexError):
            return error
        agents = ", ".join(str(a) for a in assignment.agents)
        return type(error)(error.field, error.value,
                           f"{error.reason} (policies[{k}] is planner {assignment.planner!r} of "
                           f"agent{'s' if len(assignment.agents) > 1 else ''} {agents})")
    return error


def generator_options(name: str) -> dict[str, Any]:
    """The options of generator ``name`` the page may set: ``{option: default}``."""
    generator = GENERATORS[name]
    out = {}
    for param in inspect.signature(generator).parameters.values():
        if param.name in RESERVED_OPTIONS or param.kind is not param.KEYWORD_ONLY:
            continue
        if isinstance(param.default, (int, float)) and not isinstance(param.default, bool):
            out[param.name] = param.default
    return out


@functools.lru_cache(maxsize=None)
def generator_catalog() -> tuple[dict[str, Any], ...]:
    """Every generator of :data:`planners.scenarios.GENERATORS` for the page: ``name``,
    ``summary`` (its docstring's first line), ``options`` (:func:`generator_options`) and the
    ``workspace`` kind its scenes are in (asked of a one-agent scene it generates)."""
    out = []
    for name, generator in GENERATORS.items():
        doc = (generator.__doc__ or "").strip().splitlines()
        kind = generator(1, seed=0, planner="straight").workspace.kind
        out.append({"name": name, "summary": plain_text(doc[0]) if doc else "",
                    "options": generator_options(name), "workspace": kind})
    return tuple(out)


_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``|`([^`]+)`")
_FLOAT = re.compile(r"-?\d+\.\d{4,}(?:e[-+]?\d+)?")


def plain_text(text: str) -> str:
    """reStructuredText markup of a docstring line as plain text for the page: ``x`` and `x`
    become x, :func:`a.b` becomes b."""
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1], text)
    return _LITERAL.sub(lambda m: m.group(1) or m.group(2), text)


def round_numbers(text: str, digits: int = 3) -> str:
    """Every decimal number of ``text`` with more than three decimals rounded to ``digits``
    significant decimals (``2.4999999999999996`` -> ``2.5``): refusals the page shows read as
    sentences, not as float dumps."""
    def short(match: "re.Match[str]") -> str:
        value = float(match.group(0))
        return f"{value:.{digits}g}" if abs(value) >= 1 else f"{round(value, digits):g}"
    return _FLOAT.sub(short, text)


@functools.lru_cache(maxsize=8)
def _recording(path: str) -> Any:
    from planners.datasets.eth_ucy import load_eth_ucy

    return load_eth_ucy(path)


def crowd_files() -> dict[str, Any]:
    """The ETH/UCY recordings the sandbox offers: ``{file name: path}`` of the ``*.txt`` files
    in :func:`planners.datasets.eth_ucy.default_data_dir` (none when it is missing)."""
    from planners.datasets.eth_ucy import default_data_dir

    folder = default_data_dir()
    return {path.name: path for path in sorted(folder.glob("*.txt"))} if folder.is_dir() else {}


#: A pedestrian the form proposes walks at least this far (m) from first to last sighting: the
#: planner agent that replaces them is done when it reaches their goal, so a pedestrian who
#: stands (biwi_hotel's 38, there 39.6 s) ends the run at once.
SUGGESTED_MIN_METRES = 5.0


def _tracks(recording: Any) -> tuple[list[float], list[float]]:
    """Each pedestrian's time in the recording (s) and distance from first to last sighting
    (m): the time window and the task of a planner agent that replaces them."""
    import numpy as np

    present = recording.present
    first = present.argmax(axis=0)
    last = present.shape[0] - 1 - present[::-1].argmax(axis=0)
    columns = np.arange(present.shape[1])
    metres = np.linalg.norm(recording.positions[last, columns] - recording.positions[first, columns],
                            axis=1)
    return (np.round((last - first) * recording.dt, 3).tolist(),
            np.round(np.nan_to_num(metres), 3).tolist())


def _suggested(ids: list[int], seconds: list[float], metres: list[float]) -> Optional[int]:
    """The id the form proposes: the longest time window among those who walk
    :data:`SUGGESTED_MIN_METRES` (anyone, if nobody does)."""
    if not ids:
        return None
    walkers = [i for i in range(len(ids)) if metres[i] >= SUGGESTED_MIN_METRES] or range(len(ids))
    return ids[max(walkers, key=seconds.__getitem__)]


def crowd_catalog() -> list[dict[str, Any]]:
    """Each recording for the page: its name, pedestrian ids, each one's time in it
    (``seconds``) and distance walked (``metres``, first to last sighting), ``suggested`` (the
    form's default: :func:`_suggested`), duration (s) and time step."""
    out = []
    for name, path in crowd_files().items():
        recording = _recording(str(path))
        ids = recording.ids.tolist()
        seconds, metres = _tracks(recording)
        out.append({"name": name, "ids": ids, "seconds": seconds, "metres": metres,
                    "suggested": _suggested(ids, seconds, metres),
                    "duration": rounded(recording.duration, 3), "dt": recording.dt})
    return out


def crowd_from_message(message: p.CrowdIn) -> Any:
    """The :class:`planners.crowd_replay.CrowdScene` of a ``crowd`` message (at most
    :data:`protocol.MAX_AGENTS` agents: the pedestrians present longest are kept).

    Raises:
        InvalidScenario: an unknown scene (naming the ones there are), an unknown pedestrian
            id, or the kernel's refusal of the planner agents.
    """
    from planners.crowd_replay import CrowdError, crowd_scene

    files = crowd_files()
    if message.scene not in files:
        raise InvalidScenario("scene", message.scene,
                              f"no such recording (available: {', '.join(files) or 'none'})")
    try:
        return crowd_scene(_recording(str(files[message.scene])), message.replace,
                           planner=message.planner, params=message.params, dt=message.dt,
                           max_agents=p.MAX_AGENTS)
    except CrowdError as error:
        raise InvalidScenario("replace", message.replace, str(error)) from None


def run_metrics(episode: Any, crowd: Any = None) -> tuple[dict[str, Any], str]:
    """The community metric set of a run (:mod:`planners.social_metrics`) for the page:
    ``(values, scope)`` — the mean over every agent, or a crowd's first planner agent with the
    pedestrians as the people."""
    from planners.social_metrics import crowd_navigation_metrics

    if crowd is not None:
        from planners.crowd_replay import crowd_metrics

        robot = crowd_metrics(crowd, episode)["robots"][0]
        values = {k: v for k, v in robot.items() if k not in ("agent", "id", "planner")}
        scope = (f"agent {robot['agent']} ({robot['planner']}, in place of pedestrian "
                 f"{robot['id']}), the recorded pedestrians as the people")
    else:
        values = crowd_navigation_metrics(episode)
        scope = f"mean over the {episode.n} agents, each scored with the others as the people"
    return {k: (rounded(v, 4) if isinstance(v, float) else v) for k, v in values.items()}, scope


_SUBJECTS = ((re.compile(r"^starts\[(\d+)\]$"), "Agent {0}'s start"),
             (re.compile(r"^goals\[(\d+)\]$"), "Agent {0}'s goal"),
             (re.compile(r"^teleop\.agent$"), "The teleoperated agent"),
             (re.compile(r"^replace$"), "The pedestrian to replace"),
             (re.compile(r"^scene$"), "The crowd recording"),
             (re.compile(r"^workspace\.(\w+)$"), "The workspace {0}"),
             (re.compile(r"^generator$"), "The generator"),
             (re.compile(r"^policies\[\d+\]\.params\.(\w+)$"), "Parameter {0}"),
             (re.compile(r"^policies\[\d+\]\.planner$"), "The planner"))


def refusal_sentence(error: InvalidScenario) -> str:
    """The kernel's refusal as a sentence for the page, its field kept for reference:
    ``invalid starts[0]=[1.96, 1.55]: outside ...`` -> ``Agent 0's start (starts[0] =
    [1.96, 1.55]): outside ...``; numbers rounded (:func:`round_numbers`)."""
    text = str(error)
    prefix = f"invalid {error.field}="
    if not text.startswith(prefix) or f": {error.reason}" not in text:
        return text
    value = text[len(prefix):text.rindex(f": {error.reason}")]
    for pattern, subject in _SUBJECTS:
        match = pattern.match(error.field)
        if match:
            return f"{subject.format(*match.groups())} ({error.field} = {value}): {error.reason}."
    return f"The {error.field} ({value}): {error.reason}."


def scenario_from_generate(message: p.GenerateIn) -> Scenario:
    """The validated scenario of a ``generate`` message.

    Raises:
        InvalidScenario: an unknown generator or option, or the kernel's own refusal.
    """
    if message.generator not in GENERATORS:
        raise InvalidScenario("generator", message.generator,
                              f"unknown generator (available: {', '.join(GENERATORS)})")
    known = generator_options(message.generator)
    for key, value in message.options.items():
        if key not in known:
            raise InvalidScenario(f"options.{key}", value,
                                  f"unknown option of generator {message.generator!r} "
                                  f"(known: {', '.join(known) or 'none'})")
    policies = (PolicyAssignment(message.planner, tuple(range(message.n)), dict(message.params)),)
    try:
        return GENERATORS[message.generator](message.n, seed=message.seed, policies=policies,
                                             dt=message.dt, time_limit=message.time_limit,
                                             **message.options)
    except InvalidScenario as error:
        raise explain_policy(error, policies) from None


# --------------------------------------------------------------------------- kernel -> page


def rounded(value: Any, digits: int) -> Optional[float]:
    """``value`` rounded to ``digits`` decimals, ``None`` for ``None``, NaN and infinities."""
    number = finite_or_none(value)
    return None if number is None else round(number, digits)


def scenario_message(scenario: Scenario) -> dict[str, Any]:
    """The ``scenario`` message (:class:`protocol.ScenarioOut`) of a loaded scenario, with the
    workspace's ``to_dict()`` and its ``outline()`` (a closed polyline, metres, rounded to
    1 µm)."""
    planners = scenario.planner_of()
    params: list[dict[str, Any]] = [dict()] * scenario.n
    for assignment in scenario.policies:
        for i in assignment.agents:
            params[i] = dict(assignment.params)
    agents = [p.AgentOut(start=tuple(array_json(scenario.starts[i])),
                         goal=tuple(array_json(scenario.goals[i])),
                         radius=float(scenario.radii[i]),
                         speed=float(scenario.preferred_speeds[i]), planner=planners[i],
                         params=params[i]) for i in range(scenario.n)]
    workspace = scenario.workspace
    return p.ScenarioOut(name=scenario.name, workspace=workspace.to_dict(),
                         outline=[tuple(point) for point in
                                  array_json(np.round(workspace.outline(), 6))],
                         agents=agents, dt=scenario.dt, time_limit=scenario.time_limit,
                         seed=scenario.seed, projection=PROJECTION_TEXT).model_dump()


def frame_message(step: int, time_s: float, positions: np.ndarray, velocities: np.ndarray,
                  ts: float) -> dict[str, Any]:
    """One step of a ``frames`` batch (:class:`protocol.FrameOut`): index ``step``, simulated
    ``time_s`` seconds, ``(n, 2)`` positions (m, rounded to 0.1 mm) and velocities (m/s, to
    1 mm/s), and ``ts`` the server's wall clock (seconds since the epoch)."""
    return {"k": int(step), "t": rounded(time_s, 6), "ts": ts,
            "p": array_json(np.round(positions, 4)), "v": array_json(np.round(velocities, 3))}


def social_momentum_summary(diagnostics: dict[str, Any]) -> dict[str, Any]:
    """Social Momentum's ``diagnostics()``, rounded for the page."""
    agents = []
    for entry in diagnostics.get("agents", []):
        agents.append({
            "agent": entry.get("agent"),
            "action": entry.get("action"),
            "velocity": [rounded(x, 3) for x in entry.get("velocity", [])],
            "score": rounded(entry.get("score"), 4),
            "social": rounded(entry.get("social", 0.0), 4),
            "efficiency": rounded(entry.get("efficiency", 0.0), 4),
            "fallback": bool(entry.get("fallback", False)),
            "collision_free_actions": entry.get("collision_free_actions"),
            "momenta": {str(j): rounded(m, 4) for j, m in entry.get("momenta", {}).items()},
        })
    return {"time": diagnostics.get("time"), "n_actions": diagnostics.get("n_actions"),
            "agents": agents}


def error_message(code: str, message: str, *, field: Optional[str] = None,
                  value: Any = None) -> dict[str, Any]:
    """An ``error`` message (:class:`protocol.ErrorOut`); ``value`` is bounded for the page
    (:func:`bounded_error_value`)."""
    return p.ErrorOut(code=code, message=round_numbers(message), field=field,
                      value=bounded_error_value(value)).model_dump()


def bounded_error_value(value: Any) -> Any:
    """An error's offending value, cut down to show the page: at most :data:`MAX_ERROR_ITEMS`
    items per list or dict, non-finite floats as their names (``"nan"``, ``"inf"``: the page
    shows what was wrong), anything else as its ``repr`` of at most :data:`MAX_ERROR_REPR`
    characters."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return round(value, 6) if finite_or_none(value) is not None else str(value)
    if isinstance(value, np.ndarray):
        return bounded_error_value(value.tolist())
    if isinstance(value, (list, tuple)):
        return [bounded_error_value(v) for v in value][:MAX_ERROR_ITEMS]
    if isinstance(value, dict):
        return {str(k): bounded_error_value(v)
                for k, v in list(value.items())[:MAX_ERROR_ITEMS]}
    return repr(value)[:MAX_ERROR_REPR]


__all__ = [
    "PROJECTION_TEXT",
    "SANDBOX_WORKSPACE_DEFAULTS",
    "bounded_error_value",
    "error_message",
    "explain_policy",
    "frame_message",
    "crowd_catalog",
    "crowd_from_message",
    "generator_options",
    "plain_text",
    "refusal_sentence",
    "run_metrics",
    "round_numbers",
    "group_policies",
    "rounded",
    "scenario_from_generate",
    "scenario_from_setup",
    "scenario_message",
    "social_momentum_summary",
    "workspace_defaults",
    "workspace_from_message",
]
