"""One browser tab's live simulation: :class:`SandboxSession`.

A session owns a :class:`planners.sim.Simulation` and a thread that steps it. Nothing of the
simulation runs on the server's event loop: the websocket route only parses messages and
:meth:`SandboxSession.submit` s them; the session's thread applies them in order between
steps, steps at the chosen rate and writes what the page should see into its :class:`Outbox`,
which the route drains (batching consecutive steps, so a slow page gets fewer, larger
messages instead of a growing backlog).

Teleoperation (the thesis' TE condition): the teleoperated agent's velocity is the keyboard's
direction times its preferred speed, passed to :meth:`Simulation.step` as an override, so
every planner sees it in the next snapshot (in the next step, as RVO2's two-phase step has it).
The velocity is shortened so that the agent's centre stays inside the workspace, and an agent
the human drives away from its goal is no longer counted as arrived.
"""

from __future__ import annotations

import inspect
import logging
import math
import queue
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from planners.episode import Episode
from planners.errors import InvalidScenario, SocnavError
from planners.scenarios import GENERATORS
from planners.sim import Simulation
from planners.world import (CircleWorkspace, PolicyAssignment, RectangleWorkspace, Scenario,
                            workspace_from_dict)
from server.sandbox import protocol as p
from server.sandbox.analysis import PROJECTION_ANGLE, LiveAnalysis

log = logging.getLogger(__name__)

#: At most this many steps go to the page in one ``frames`` message (older ones are dropped).
MAX_FRAMES_PER_BATCH = 30
#: The live analysis is recomputed at most this often while playing, seconds of wall time.
ANALYSIS_INTERVAL_S = 0.05
#: The 3D views are updated at most this often while playing, seconds of wall time.
VIEW_INTERVAL_S = 0.1
#: The stepping thread falls behind by at most this much before it stops catching up, seconds.
MAX_CATCH_UP_S = 0.2
#: Generator arguments the sandbox sets itself (not "options").
_RESERVED_OPTIONS = {"n", "seed", "planner", "params", "policies", "dt", "time_limit", "rng"}

_STOP = object()


@dataclass(frozen=True)
class LiveData:
    """What a 3D view needs to draw the live run (arrays are copies, safe to keep).

    Attributes:
        times: ``(T,)`` seconds. positions: ``(T, n, 2)`` metres.
        crossings: ``(time_s, left_agent, right_agent, generator)`` per braid generator.
        teleop: the teleoperated agent or ``None``.
    """

    times: np.ndarray
    positions: np.ndarray
    crossings: tuple[tuple[float, int, int, int], ...]
    teleop: Optional[int]


class Outbox:
    """Messages for the page, in order; consecutive frames are merged into one batch.

    Written by the session's thread, drained by the websocket route's sender task.

    Args:
        notify: called (from the writing thread) when the outbox goes from empty to non-empty,
            e.g. ``lambda: loop.call_soon_threadsafe(event.set)``.
    """

    def __init__(self, notify: Optional[Callable[[], None]] = None) -> None:
        self._items: deque[tuple[str, Any]] = deque()
        self._lock = threading.Lock()
        self._notify = notify
        self._notified = False

    def set_notify(self, notify: Optional[Callable[[], None]]) -> None:
        with self._lock:
            self._notify = notify
            pending = bool(self._items)
            self._notified = pending and notify is not None
        if pending and notify is not None:
            notify()

    def put(self, message: dict[str, Any]) -> None:
        """A control message (``scenario``, ``status``, ``error``...)."""
        self._push(("msg", message))

    def put_frame(self, frame: dict[str, Any], analysis: Optional[dict[str, Any]]) -> None:
        """One step, and the analysis if it was recomputed with this step."""
        self._push(("frame", (frame, analysis)))

    def _push(self, item: tuple[str, Any]) -> None:
        with self._lock:
            self._items.append(item)
            if len(self._items) > 20_000:  # nobody is draining: keep the newest
                self._items.popleft()
            wake = not self._notified and self._notify is not None
            if wake:
                self._notified = True
            notify = self._notify
        if wake and notify is not None:
            notify()

    def drain(self) -> list[dict[str, Any]]:
        """Everything queued, as messages: runs of frames become ``frames`` batches of at most
        :data:`MAX_FRAMES_PER_BATCH` steps (evenly subsampled, the newest kept) carrying the
        newest analysis of the run."""
        with self._lock:
            items = list(self._items)
            self._items.clear()
            self._notified = False
        out: list[dict[str, Any]] = []
        run: list[tuple[dict[str, Any], Optional[dict[str, Any]]]] = []

        def flush() -> None:
            if not run:
                return
            frames = [f for f, _ in run]
            analysis = next((a for _, a in reversed(run) if a is not None), None)
            changes: list[Any] = []
            for _, a in run:
                if a is not None:
                    changes.extend(a["complexity_changes"])
            if analysis is not None:
                analysis = {**analysis, "complexity_changes": changes}
            dropped = 0
            if len(frames) > MAX_FRAMES_PER_BATCH:
                keep = np.unique(np.linspace(0, len(frames) - 1, MAX_FRAMES_PER_BATCH).round()
                                 .astype(int))
                dropped = len(frames) - keep.size
                frames = [frames[i] for i in keep.tolist()]
            out.append({"type": "frames", "frames": frames, "dropped": dropped,
                        "analysis": analysis})
            run.clear()

        for kind, payload in items:
            if kind == "frame":
                run.append(payload)
            else:
                flush()
                out.append(payload)
        flush()
        return out


def _error(code: str, message: str, *, field: Optional[str] = None, value: Any = None) -> dict:
    return p.ErrorOut(code=code, message=message, field=field,
                      value=_jsonable(value)).model_dump()


def _jsonable(value: Any) -> Any:
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value][:50]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in list(value.items())[:50]}
    return repr(value)[:200]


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
    ws = message.workspace
    if ws.kind == "circle":
        data = {"kind": "circle", "diameter": ws.diameter if ws.diameter is not None else 5.0,
                "center": list(ws.center)}
    else:
        data = {"kind": "rectangle", "width": ws.width if ws.width is not None else 8.0,
                "height": ws.height if ws.height is not None else 3.0, "center": list(ws.center)}
    workspace = workspace_from_dict(data)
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
        raise _explain_policy(error, policies) from None


def _explain_policy(error: InvalidScenario, policies: tuple[PolicyAssignment, ...]
                    ) -> InvalidScenario:
    """Add "policies[k] = planner X of agents [...]" to a message about ``policies[k]``."""
    if error.field.startswith("policies["):
        try:
            k = int(error.field[len("policies["):error.field.index("]")])
            assignment = policies[k]
        except (ValueError, IndexError):
            return error
        agents = ", ".join(str(a) for a in assignment.agents)
        out = type(error)(error.field, error.value,
                          f"{error.reason} (policies[{k}] is planner {assignment.planner!r} of "
                          f"agent{'s' if len(assignment.agents) > 1 else ''} {agents})")
        return out
    return error


def generator_options(name: str) -> dict[str, Any]:
    """The options of generator ``name`` the page may set: ``{option: default}``."""
    generator = GENERATORS[name]
    out = {}
    for param in inspect.signature(generator).parameters.values():
        if param.name in _RESERVED_OPTIONS or param.kind is not param.KEYWORD_ONLY:
            continue
        if isinstance(param.default, (int, float)) and not isinstance(param.default, bool):
            out[param.name] = param.default
    return out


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
        raise _explain_policy(error, policies) from None


def scenario_message(scenario: Scenario) -> dict[str, Any]:
    planners = scenario.planner_of()
    params = [dict()] * scenario.n
    for assignment in scenario.policies:
        for i in assignment.agents:
            params[i] = dict(assignment.params)
    agents = [p.AgentOut(start=tuple(scenario.starts[i].tolist()),
                         goal=tuple(scenario.goals[i].tolist()),
                         radius=float(scenario.radii[i]),
                         speed=float(scenario.preferred_speeds[i]), planner=planners[i],
                         params=params[i]) for i in range(scenario.n)]
    return p.ScenarioOut(name=scenario.name, workspace=scenario.workspace.to_dict(), agents=agents,
                         dt=scenario.dt, time_limit=scenario.time_limit, seed=scenario.seed,
                         projection="the x axis (angle 0): strands ordered by x, "
                                    "time upward").model_dump()


def clamp_into(workspace: Any, position: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """Shorten ``velocity`` (m/s) so that ``position + velocity * dt`` stays in the workspace."""
    target = position + velocity * dt
    center = np.asarray(workspace.center, dtype=float)
    if isinstance(workspace, CircleWorkspace):
        offset = target - center
        distance = float(np.hypot(*offset))
        limit = workspace.radius - 1e-6
        if distance > limit:
            target = center + offset * (limit / distance)
    elif isinstance(workspace, RectangleWorkspace):
        half = np.array([workspace.width, workspace.height]) / 2.0 - 1e-6
        target = np.clip(target, center - half, center + half)
    return (target - position) / dt


class SandboxSession:
    """A browser tab's simulation, stepped by its own thread.

    Args:
        session_id: the session's id (an unguessable token; it names the session in URLs).
        outbox: where the page's messages go (default: a new :class:`Outbox`).

    Thread safety: :meth:`submit`, :meth:`episode`, :meth:`add_view`, :meth:`remove_view`,
    :meth:`show_replay` and :meth:`close` may be called from any thread.
    """

    def __init__(self, session_id: str, *, outbox: Optional[Outbox] = None) -> None:
        self.id = session_id
        self.outbox = outbox or Outbox()
        self.created_at = time.time()
        self._commands: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._lock = threading.RLock()  # the simulation and its history
        self._views_lock = threading.Lock()
        self._views: list[Any] = []
        self.scenario: Optional[Scenario] = None
        self.sim: Optional[Simulation] = None
        self._times = np.zeros(1)
        self._positions = np.zeros((1, 1, 2))
        self.analysis: Optional[LiveAnalysis] = None
        self.playing = False
        self.speed = 1.0
        self.teleop: Optional[int] = None
        self._drive = np.zeros(2)
        self._next_due = 0.0
        self._last_analysis = 0.0
        self._last_view = 0.0
        self._emitted_complexity: Optional[float] = 0.0
        self.steps_total = 0
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"sandbox-{session_id[:8]}",
                                        daemon=True)

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> "SandboxSession":
        self._thread.start()
        return self

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def submit(self, message: Any) -> None:
        """Queue a parsed page message (a ``protocol.*In`` model) for the session's thread."""
        if not self._closed.is_set():
            self._commands.put(message)

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the thread, detach the 3D views and free the simulation."""
        self._closed.set()
        self._commands.put(_STOP)
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)
        with self._views_lock:
            views, self._views = self._views, []
        for view in views:
            try:
                view.detach()
            except Exception:  # noqa: BLE001 - a broken view must not block the cleanup
                log.exception("detaching a 3D view failed")
        with self._lock:
            self.sim = None
            self.analysis = None

    # ------------------------------------------------------------------ readers

    def episode(self) -> Optional[Episode]:
        """The record so far (a copy), or ``None`` before a scenario is loaded."""
        with self._lock:
            return self.sim.episode() if self.sim is not None else None

    def live_data(self) -> Optional[LiveData]:
        """The trajectory so far and the braid's crossings, for the 3D views."""
        with self._lock:
            if self.sim is None or self.analysis is None:
                return None
            k = self.sim.step_index
            return LiveData(times=self._times[:k + 1].copy(),
                            positions=self._positions[:k + 1].copy(),
                            crossings=tuple(self.analysis.state.crossings), teleop=self.teleop)

    # ------------------------------------------------------------------ 3D views

    def add_view(self, view: Any) -> None:
        """Attach a 3D view (``load(scenario)``, ``live(LiveData)``, ``detach()``)."""
        with self._views_lock:
            self._views.append(view)
        with self._lock:
            scenario = self.scenario
            data = self.live_data()
        if scenario is not None:
            view.load(scenario)
            if data is not None:
                view.live(data)

    def remove_view(self, view: Any) -> None:
        with self._views_lock:
            if view in self._views:
                self._views.remove(view)

    @property
    def views(self) -> list[Any]:
        with self._views_lock:
            return list(self._views)

    def show_replay(self, episode: Episode, title: str) -> int:
        """Show ``episode`` in this session's 3D views with a timeline slider; returns how many
        views show it."""
        views = self.views
        for view in views:
            view.replay(episode, title)
        self.outbox.put(p.ReplayOut(title=title, duration=episode.duration).model_dump())
        return len(views)

    def show_live(self) -> None:
        for view in self.views:
            view.leave_replay()
        self.outbox.put(p.ReplayOut(title=None).model_dump())
        self._push_views(force=True)

    # ------------------------------------------------------------------ the thread

    def _runnable(self) -> bool:
        return self.playing and self.sim is not None and not self.sim.done

    def _run(self) -> None:
        while True:
            if self._runnable():
                wait = 0.0 if self.speed == 0 else max(0.0, self._next_due - time.monotonic())
            else:
                wait = 1.0
            try:
                command = self._commands.get(timeout=wait) if wait > 0 else \
                    self._commands.get_nowait()
            except queue.Empty:
                command = None
            if command is _STOP:
                return
            if command is not None:
                self._handle_safely(command)
            if self._runnable() and (self.speed == 0 or time.monotonic() >= self._next_due):
                try:
                    self._advance()
                except SocnavError as error:  # a planner failure: stop, tell the page
                    self.playing = False
                    self.outbox.put(_error("internal", f"the simulation stopped: {error}"))
                    self._status()
                except Exception as error:  # noqa: BLE001
                    log.exception("sandbox session %s: step failed", self.id[:8])
                    self.playing = False
                    self.outbox.put(_error("internal", f"the simulation stopped: "
                                                       f"{type(error).__name__}: {error}"))
                    self._status()
                if self.speed == 0:
                    time.sleep(0)  # let the event loop and other sessions have the GIL
                else:
                    interval = self.scenario.dt / self.speed if self.scenario else 0.1
                    self._next_due = max(self._next_due + interval,
                                         time.monotonic() - MAX_CATCH_UP_S)

    def _handle_safely(self, command: Any) -> None:
        try:
            self._handle(command)
        except InvalidScenario as error:
            self.outbox.put(_error("invalid_scenario", str(error), field=error.field,
                                   value=error.value))
        except SocnavError as error:
            self.outbox.put(_error("invalid_scenario", str(error)))
        except Exception as error:  # noqa: BLE001 - the session goes on
            log.exception("sandbox session %s: %s failed", self.id[:8], type(command).__name__)
            self.outbox.put(_error("internal", f"{type(command).__name__}: "
                                               f"{type(error).__name__}: {error}"))

    def _handle(self, command: Any) -> None:
        if isinstance(command, p.GenerateIn):
            self._load(scenario_from_generate(command))
        elif isinstance(command, p.SetupIn):
            self._load(scenario_from_setup(command))
        elif isinstance(command, p.ResetIn):
            if self._require_scenario():
                self._load(self.scenario)
        elif isinstance(command, p.PlayIn):
            if self._require_scenario():
                if self.sim.done:
                    self.outbox.put(_error("not_ready", "the run is over (every agent arrived or "
                                                        "the time limit passed): reset to run "
                                                        "it again"))
                else:
                    self.playing = True
                    self._next_due = time.monotonic()
                self._status()
        elif isinstance(command, p.PauseIn):
            self.playing = False
            self._emit_analysis_frame()
            self._status()
        elif isinstance(command, p.StepIn):
            if self._require_scenario():
                self.playing = False
                for _ in range(command.count):
                    if self.sim.done:
                        break
                    self._advance(force_analysis=True)
                self._status()
        elif isinstance(command, p.SpeedIn):
            self.speed = float(command.value)
            self._next_due = time.monotonic()
            self._status()
        elif isinstance(command, p.TeleopIn):
            if command.agent is not None and (self.scenario is None
                                              or command.agent >= self.scenario.n):
                n = self.scenario.n if self.scenario else 0
                raise InvalidScenario("teleop.agent", command.agent, f"no such agent (n={n})")
            self.teleop = command.agent
            self._drive = np.zeros(2)
            self._status()
        elif isinstance(command, p.DriveIn):
            self._drive = np.array([command.x, command.y], dtype=float)
        elif isinstance(command, p.ReplayIn):
            episode = self.episode()
            if episode is None:
                self.outbox.put(_error("not_ready", "nothing to replay yet: set up a scenario"))
            else:
                self.show_replay(episode, f"this session: {episode.scenario.name}")
        elif isinstance(command, p.LiveIn):
            self.show_live()
        elif isinstance(command, p.PingIn):
            self.outbox.put(p.PongOut(t=command.t, ts=time.time()).model_dump())

    def _require_scenario(self) -> bool:
        if self.sim is None or self.scenario is None:
            self.outbox.put(_error("not_ready", "set up a scenario first (generate one or place "
                                                "agents)"))
            return False
        return True

    def _load(self, scenario: Scenario) -> None:
        sim = Simulation(scenario, rng=np.random.default_rng(scenario.seed))
        capacity = int(math.ceil(scenario.time_limit / scenario.dt - 1e-9)) + 2
        with self._lock:
            self.scenario = scenario
            self.sim = sim
            self._times = np.zeros(capacity)
            self._positions = np.zeros((capacity, scenario.n, 2))
            self._positions[0] = scenario.starts
            self.analysis = LiveAnalysis(scenario.n, scenario.starts, scenario.radii)
            if self.teleop is not None and self.teleop >= scenario.n:
                self.teleop = None
            self._drive = np.zeros(2)
        self.playing = False
        self._emitted_complexity = 0.0
        self.outbox.put(scenario_message(scenario))
        for view in self.views:
            view.load(scenario)
        self._emit_analysis_frame()
        self._status()

    def _status(self) -> None:
        sim = self.sim
        self.outbox.put(p.StatusOut(playing=self.playing, done=bool(sim.done) if sim else False,
                                    speed=self.speed, teleop=self.teleop,
                                    step=sim.step_index if sim else 0,
                                    t=sim.time if sim else 0.0).model_dump())

    def _teleop_velocity(self) -> np.ndarray:
        sim, agent = self.sim, self.teleop
        direction = self._drive
        norm = float(np.hypot(*direction))
        if norm > 1.0:
            direction = direction / norm
        velocity = direction * float(self.scenario.preferred_speeds[agent])
        position = self._positions[sim.step_index, agent]
        return clamp_into(self.scenario.workspace, position, velocity, self.scenario.dt)

    def _advance(self, *, force_analysis: bool = False) -> None:
        with self._lock:
            sim = self.sim
            overrides = None
            if self.teleop is not None:
                velocity = self._teleop_velocity()
                overrides = {self.teleop: velocity}
                if np.any(velocity != 0) and sim.arrived[self.teleop]:
                    sim.arrived[self.teleop] = False  # the human leaves the goal: not arrived
            snap = sim.step(overrides)
            k = sim.step_index
            if k >= self._times.shape[0]:  # never expected: the capacity matches the sim's
                raise SocnavError("sandbox history is full")
            self._times[k] = snap.time
            self._positions[k] = snap.positions
            self.analysis.advance(snap.positions)
            self.steps_total += 1
        now = time.monotonic()
        analyse = force_analysis or sim.done or now - self._last_analysis >= ANALYSIS_INTERVAL_S
        self.outbox.put_frame(self._frame(snap), self._analysis() if analyse else None)
        if analyse:
            self._last_analysis = now
        self._push_views(force=sim.done or force_analysis)
        if sim.done:
            self.playing = False
            self._status()

    def _frame(self, snap: Any) -> dict[str, Any]:
        return {"k": int(self.sim.step_index), "t": round(float(snap.time), 6), "ts": time.time(),
                "p": np.round(snap.positions, 4).tolist(),
                "v": np.round(snap.velocities, 3).tolist()}

    def _emit_analysis_frame(self) -> None:
        """A frame of the current state with a fresh analysis (after load, pause)."""
        if self.sim is None:
            return
        self.outbox.put_frame(self._frame(self.sim.snapshot()), self._analysis())
        self._push_views(force=True)

    def _analysis(self) -> dict[str, Any]:
        with self._lock:
            sim, analysis = self.sim, self.analysis
            k = sim.step_index
            state = analysis.update_braid(self._times[:k + 1], self._positions[:k + 1])
            pairs = analysis.pairs()
            arrived = sim.arrived.tolist()
            t = float(sim.time)
            social = [_sm_summary(planner.diagnostics()) for planner in sim.planners
                      if planner.name == "sm"]
            collisions = analysis.collisions
        changes = []
        if state.complexity is not None and state.complexity != self._emitted_complexity:
            when = state.braid.crossing_times[-1] if state.braid and state.braid.crossing_times \
                else t
            changes.append((round(float(when), 4), round(float(state.complexity), 6)))
            self._emitted_complexity = state.complexity
        return {"k": int(k), "t": round(t, 6), "word": list(state.word),
                "braid_error": state.error,
                "complexity": None if state.complexity is None else round(state.complexity, 6),
                "complexity_changes": changes, "pairs": pairs, "arrived": arrived,
                "social_momentum": social, "collisions": collisions}

    def _push_views(self, *, force: bool = False) -> None:
        views = self.views
        if not views:
            return
        now = time.monotonic()
        if not force and now - self._last_view < VIEW_INTERVAL_S:
            return
        self._last_view = now
        data = self.live_data()
        if data is None:
            return
        for view in views:
            try:
                view.live(data)
            except Exception:  # noqa: BLE001 - a broken view must not stop the simulation
                log.exception("sandbox session %s: updating a 3D view failed", self.id[:8])


def _sm_summary(diagnostics: dict[str, Any]) -> dict[str, Any]:
    """Social Momentum's ``diagnostics()``, rounded for the page."""
    agents = []
    for entry in diagnostics.get("agents", []):
        agents.append({
            "agent": entry.get("agent"),
            "action": entry.get("action"),
            "velocity": [round(float(x), 3) for x in entry.get("velocity", [])],
            "score": None if entry.get("score") is None else round(float(entry["score"]), 4),
            "social": round(float(entry.get("social", 0.0)), 4),
            "efficiency": round(float(entry.get("efficiency", 0.0)), 4),
            "fallback": bool(entry.get("fallback", False)),
            "collision_free_actions": entry.get("collision_free_actions"),
            "momenta": {str(j): round(float(m), 4) for j, m in entry.get("momenta", {}).items()},
        })
    return {"time": diagnostics.get("time"), "n_actions": diagnostics.get("n_actions"),
            "agents": agents}


__all__ = ["SandboxSession", "Outbox", "LiveData", "scenario_from_setup", "scenario_from_generate",
           "generator_options", "group_policies", "clamp_into", "PROJECTION_ANGLE"]
