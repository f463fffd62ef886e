"""One browser tab's live simulation: :class:`SandboxSession`, its stepping thread.

A session owns a :class:`planners.sim.Simulation` and a thread that steps it. It runs inside a
sandbox worker process (:mod:`server.sandbox.worker`), never in the study server's
interpreter: the server's :class:`~server.sandbox.proxy.SessionProxy` forwards the page's
parsed messages, which the worker :meth:`SandboxSession.submit` s; the session's thread
applies them in order between steps (each message type has its handler,
:attr:`SandboxSession.HANDLERS`), steps at the chosen rate — never faster than its step-rate
budget (``max_steps_per_s``) — and writes what the page should see into its
:class:`~server.sandbox.outbox.Outbox`, which the worker drains to the server. Messages become
kernel objects and back in :mod:`server.sandbox.translate`.

The session drives the simulation only through its public operations (``step``,
``override_velocity``, ``restart``) and reads it through ``trajectory``, ``episode`` and
``snapshot``; it keeps no copy of the history.

Teleoperation (the thesis' TE condition): the teleoperated agent's velocity is the keyboard's
direction times its preferred speed, given to :meth:`Simulation.override_velocity` before
each step, so every planner sees it in the next snapshot (in the next step, as RVO2's
two-phase step has it). The velocity is shortened so that the agent's centre stays inside the
workspace (:meth:`Workspace.clamp`), and an agent the human drives away from its goal is no
longer counted as arrived (the kernel's rule for a non-zero override).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from planners.crowd_replay import CrowdScene, CrowdSimulation
from planners.episode import Episode
from planners.errors import InvalidScenario, SocnavError
from planners.sim import Simulation
from planners.world import Scenario, Workspace
from server.sandbox import protocol as p
from server.sandbox.analysis import LiveAnalysis
from server.sandbox.views import ViewSet
from server.sandbox.outbox import Outbox
from server.sandbox.translate import (crowd_from_message, error_message, frame_message,
                                      refusal_sentence, rounded, run_metrics, scenario_from_generate, scenario_from_setup,
                                      scenario_message, social_momentum_summary)

log = logging.getLogger(__name__)

#: The live analysis is recomputed at most this often while playing, seconds of wall time.
ANALYSIS_INTERVAL_S = 0.05
#: The 3D views are updated at most this often while playing, seconds of wall time.
VIEW_INTERVAL_S = 0.1
#: The stepping thread falls behind by at most this much before it stops catching up, seconds.
MAX_CATCH_UP_S = 0.2
#: How far inside the workspace's boundary a teleoperated agent's centre is kept, metres.
TELEOP_MARGIN_M = 1e-6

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


def clamp_into(workspace: Workspace, position: np.ndarray, velocity: np.ndarray,
               dt: float) -> np.ndarray:
    """Shorten ``velocity`` (m/s, ``(2,)``) so that ``position + velocity * dt`` (metres) stays
    :data:`TELEOP_MARGIN_M` inside the workspace; returns the velocity, m/s."""
    target = workspace.clamp(position + velocity * dt, margin=TELEOP_MARGIN_M)
    return (target - position) / dt


class SandboxSession:
    """A browser tab's simulation, stepped by its own thread.

    Args:
        session_id: the session's id (an unguessable token; it names the session in URLs).
        outbox: where the page's messages go (default: a new :class:`Outbox`).
        max_steps_per_s: the step-rate budget: the session never steps faster, whatever the
            speed (speed 0, "max", steps at this rate); ``None``: unbounded.
        on_event: called from the session's thread with ``("scenario", Scenario)`` when a
            scenario starts (again) at time 0 and ``("status", StatusOut dict)`` with every
            status (the worker forwards both to the server).

    Thread safety: :meth:`submit`, :meth:`episode`, :meth:`add_view`, :meth:`remove_view`,
    :meth:`show_replay` and :meth:`close` may be called from any thread.
    """

    #: The handler of each message type the page may send (:data:`protocol.CLIENT_TYPES`):
    #: ``type -> method name``; each takes the parsed ``protocol.*In`` message.
    HANDLERS: dict[str, str] = {
        "generate": "_on_generate",
        "setup": "_on_setup",
        "reset": "_on_reset",
        "play": "_on_play",
        "pause": "_on_pause",
        "step": "_on_step",
        "speed": "_on_speed",
        "teleop": "_on_teleop",
        "drive": "_on_drive",
        "replay": "_on_replay",
        "live": "_on_live",
        "ping": "_on_ping",
        "crowd": "_on_crowd",
        "cursor": "_on_cursor",
    }

    def __init__(self, session_id: str, *, outbox: Optional[Outbox] = None,
                 max_steps_per_s: Optional[float] = None,
                 on_event: Optional[Callable[[str, Any], None]] = None) -> None:
        if max_steps_per_s is not None and not max_steps_per_s > 0:
            raise ValueError(f"max_steps_per_s must be > 0 or None, got {max_steps_per_s}")
        self.id = session_id
        self.outbox = outbox or Outbox()
        self.max_steps_per_s = max_steps_per_s
        self._on_event = on_event
        self.created_at = time.time()
        self._commands: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._lock = threading.RLock()  # the simulation and its analysis
        self._views = ViewSet()
        self.scenario: Optional[Scenario] = None
        self.sim: Optional[Simulation] = None
        self.analysis: Optional[LiveAnalysis] = None
        #: the real crowd loaded (``crowd`` message), else ``None``
        self.crowd: Optional[CrowdScene] = None
        #: the agents the live braid is over (a crowd's co-present ones), ``None``: all
        self._columns: Optional[np.ndarray] = None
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
        self._views.detach_all()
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
            times, positions = self.sim.trajectory()
            return LiveData(times=times.copy(), positions=positions.copy(),
                            crossings=tuple(self._crossings()), teleop=self.teleop)

    def _crossings(self) -> list[tuple[float, int, int, int]]:
        """The live braid's crossings with the agents' indices in the scenario."""
        crossings = self.analysis.state.crossings
        if self._columns is None:
            return list(crossings)
        cols = self._columns
        return [(t, int(cols[a]), int(cols[b]), g) for t, a, b, g in crossings]

    # ------------------------------------------------------------------ 3D views

    def add_view(self, view: Any) -> None:
        """Attach a 3D view (``load(scenario)``, ``live(LiveData)``, ``detach()``)."""
        self._views.add(view)
        with self._lock:
            scenario = self.scenario
            data = self.live_data()
        if scenario is not None:
            view.load(scenario)
            if data is not None:
                view.live(data)

    def remove_view(self, view: Any) -> None:
        self._views.remove(view)

    @property
    def views(self) -> list[Any]:
        return self._views.snapshot()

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

    def _interval(self) -> float:
        """Seconds between two steps while playing: ``dt / speed``, at least the budget's
        ``1 / max_steps_per_s`` (0 for speed "max" without a budget)."""
        floor = 1.0 / self.max_steps_per_s if self.max_steps_per_s else 0.0
        if self.speed == 0:
            return floor
        return max(floor, self.scenario.dt / self.speed if self.scenario else 0.1)

    def _run(self) -> None:
        while True:
            if self._runnable():
                wait = max(0.0, self._next_due - time.monotonic())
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
            if self._runnable() and time.monotonic() >= self._next_due:
                try:
                    self._advance()
                except SocnavError as error:  # a planner failure: stop, tell the page
                    self.playing = False
                    self.outbox.put(error_message("internal", f"the simulation stopped: {error}"))
                    self._status()
                except Exception as error:  # noqa: BLE001
                    log.exception("sandbox session %s: step failed", self.id[:8])
                    self.playing = False
                    self.outbox.put(error_message("internal", f"the simulation stopped: "
                                                              f"{type(error).__name__}: {error}"))
                    self._status()
                interval = self._interval()
                if interval == 0:
                    time.sleep(0)  # let the worker's other threads have the GIL
                self._next_due = max(self._next_due + interval,
                                     time.monotonic() - MAX_CATCH_UP_S)

    def _handle_safely(self, command: Any) -> None:
        try:
            self._handle(command)
        except InvalidScenario as error:
            self.outbox.put(error_message("invalid_scenario", refusal_sentence(error),
                                          field=error.field, value=error.value))
        except SocnavError as error:
            self.outbox.put(error_message("invalid_scenario", str(error)))
        except Exception as error:  # noqa: BLE001 - the session goes on
            log.exception("sandbox session %s: %s failed", self.id[:8], type(command).__name__)
            self.outbox.put(error_message("internal", f"{type(command).__name__}: "
                                                      f"{type(error).__name__}: {error}"))

    def _handle(self, command: Any) -> None:
        """Apply one page message with its handler (:attr:`HANDLERS`)."""
        name = self.HANDLERS.get(getattr(command, "type", None))
        if name is None:
            log.warning("sandbox session %s: no handler for %r", self.id[:8], command)
            return
        getattr(self, name)(command)

    # ------------------------------------------------------------------ message handlers

    def _on_generate(self, command: p.GenerateIn) -> None:
        self._load(scenario_from_generate(command))

    def _on_setup(self, command: p.SetupIn) -> None:
        self._load(scenario_from_setup(command))

    def _on_crowd(self, command: p.CrowdIn) -> None:
        scene = crowd_from_message(command)
        self._load(scene.scenario, crowd=scene)
        if scene.dropped:
            self.outbox.put(error_message(
                "not_ready", f"{scene.dropped} pedestrians of this stretch of the recording were "
                             f"left out: the sandbox runs at most {p.MAX_AGENTS} agents (the ones "
                             f"present longest are kept)"))

    def _on_cursor(self, command: p.CursorIn) -> None:
        pass  # the server moves its 3D views' time slice; nothing for the simulation

    def _on_reset(self, command: p.ResetIn) -> None:
        if self._require_scenario():
            with self._lock:
                self.sim.restart()
                self._at_time_zero()
            self._announce()

    def _on_play(self, command: p.PlayIn) -> None:
        if self._require_scenario():
            if self.sim.done:
                self.outbox.put(error_message("not_ready", "the run is over (every agent arrived "
                                                           "or the time limit passed): reset to "
                                                           "run it again"))
            else:
                self.playing = True
                self._next_due = time.monotonic()
            self._status()

    def _on_pause(self, command: p.PauseIn) -> None:
        self.playing = False
        self._emit_analysis_frame()
        self._emit_metrics()
        self._status()

    def _on_step(self, command: p.StepIn) -> None:
        if self._require_scenario():
            self.playing = False
            for _ in range(command.count):
                if self.sim.done:
                    break
                self._advance(force_analysis=True)
            self._emit_metrics()
            self._status()

    def _on_speed(self, command: p.SpeedIn) -> None:
        self.speed = float(command.value)
        self._next_due = time.monotonic()
        self._status()

    def _on_teleop(self, command: p.TeleopIn) -> None:
        if command.agent is not None and (self.scenario is None
                                          or command.agent >= self.scenario.n):
            n = self.scenario.n if self.scenario else 0
            raise InvalidScenario("teleop.agent", command.agent, f"no such agent (n={n})")
        if command.agent is not None and self.crowd is not None \
                and command.agent in self.crowd.pedestrians:
            raise InvalidScenario("teleop.agent", command.agent,
                                  "a recorded pedestrian follows its recorded path; drive one of "
                                  f"the planner agents {list(self.crowd.robots)}")
        self.teleop = command.agent
        self._drive = np.zeros(2)
        self._status()

    def _on_drive(self, command: p.DriveIn) -> None:
        self._drive = np.array([command.x, command.y], dtype=float)

    def _on_replay(self, command: p.ReplayIn) -> None:
        episode = self.episode()
        if episode is None:
            self.outbox.put(error_message("not_ready", "nothing to replay yet: set up a scenario"))
        else:
            self.show_replay(episode, f"this session: {episode.scenario.name}")

    def _on_live(self, command: p.LiveIn) -> None:
        self.show_live()

    def _on_ping(self, command: p.PingIn) -> None:
        self.outbox.put(p.PongOut(t=command.t, ts=time.time()).model_dump())

    # ------------------------------------------------------------------ stepping

    def _require_scenario(self) -> bool:
        if self.sim is None or self.scenario is None:
            self.outbox.put(error_message("not_ready", "set up a scenario first (generate one or "
                                                       "place agents)"))
            return False
        return True

    def _load(self, scenario: Scenario, *, crowd: Optional[CrowdScene] = None) -> None:
        rng = np.random.default_rng(scenario.seed)
        sim = CrowdSimulation(crowd, rng=rng) if crowd is not None else Simulation(scenario, rng=rng)
        with self._lock:
            self.scenario = scenario
            self.sim = sim
            self.crowd = crowd
            self._columns = crowd.braid_agents() if crowd is not None else None
            self._at_time_zero()
        self._announce()

    def _at_time_zero(self) -> None:
        """A fresh analysis for the simulation at time 0 (call with the lock held)."""
        scenario = self.scenario
        if self._columns is not None:
            cols = self._columns
            self.analysis = LiveAnalysis(cols.size, self.sim.trajectory()[1][0][cols],
                                         scenario.radii[cols])
        else:
            self.analysis = LiveAnalysis(scenario.n, scenario.starts, scenario.radii)
        if self.teleop is not None and self.teleop >= scenario.n:
            self.teleop = None
        self._drive = np.zeros(2)

    def _announce(self) -> None:
        """Tell the page and the 3D views that the scenario starts (again) at time 0."""
        scenario = self.scenario
        self.playing = False
        self._emitted_complexity = 0.0
        message = scenario_message(scenario)
        if self._columns is not None:
            message["braid_agents"] = self._columns.tolist()
        self.outbox.put(message)
        if self._on_event is not None:
            self._on_event("scenario", scenario)
        for view in self.views:
            view.load(scenario)
        self._emit_analysis_frame()
        self._status()

    def _status(self) -> None:
        sim = self.sim
        status = p.StatusOut(playing=self.playing, done=bool(sim.done) if sim else False,
                             speed=self.speed, teleop=self.teleop,
                             step=sim.step_index if sim else 0,
                             t=sim.time if sim else 0.0).model_dump()
        self.outbox.put(status)
        if self._on_event is not None:
            self._on_event("status", status)

    def _teleop_velocity(self) -> np.ndarray:
        """The teleoperated agent's velocity for the next step, m/s ``(2,)``."""
        agent = self.teleop
        direction = self._drive
        norm = float(np.hypot(*direction))
        if norm > 1.0:
            direction = direction / norm
        velocity = direction * float(self.scenario.preferred_speeds[agent])
        position = self.sim.snapshot().positions[agent]
        return clamp_into(self.scenario.workspace, position, velocity, self.scenario.dt)

    def _advance(self, *, force_analysis: bool = False) -> None:
        with self._lock:
            sim = self.sim
            if self.teleop is not None:
                sim.override_velocity(self.teleop, self._teleop_velocity())
            snap = sim.step()
            positions = sim.trajectory()[1][-1]
            self.analysis.advance(positions if self._columns is None
                                  else positions[self._columns])
            self.steps_total += 1
        now = time.monotonic()
        analyse = force_analysis or sim.done or now - self._last_analysis >= ANALYSIS_INTERVAL_S
        self.outbox.put_frame(self._frame(snap), self._analysis() if analyse else None)
        if analyse:
            self._last_analysis = now
        self._push_views(force=sim.done or force_analysis)
        if sim.done:
            self.playing = False
            self._emit_metrics()
            self._status()

    def _frame(self, snap: Any) -> dict[str, Any]:
        """The frame of the current step: the record's positions (a crowd's absent pedestrians
        are ``null``, not where the planners see them parked)."""
        times, positions = self.sim.trajectory()
        velocities = snap.velocities if self.crowd is None else \
            np.where(self.crowd.present[self.sim.step_index][:, None], snap.velocities, 0.0)
        return frame_message(self.sim.step_index, snap.time, positions[-1], velocities,
                             ts=time.time())

    def _emit_metrics(self) -> None:
        """The community metric set of the run so far (a ``metrics`` message; milliseconds)."""
        if self.sim is None or self.sim.step_index == 0:
            return
        try:
            episode = self.episode()
            values, scope = run_metrics(episode, self.crowd)
        except Exception:  # noqa: BLE001 - metrics must never stop the session
            log.exception("sandbox session %s: metrics failed", self.id[:8])
            return
        self.outbox.put(p.MetricsOut(t=rounded(episode.duration, 6), scope=scope,
                                     values=values).model_dump())

    def _emit_analysis_frame(self) -> None:
        """A frame of the current state with a fresh analysis (after load, pause)."""
        if self.sim is None:
            return
        self.outbox.put_frame(self._frame(self.sim.snapshot()), self._analysis())
        self._push_views(force=True)

    def _analysis(self) -> dict[str, Any]:
        """The ``analysis`` of a ``frames`` batch (:class:`protocol.AnalysisOut`)."""
        with self._lock:
            sim, analysis = self.sim, self.analysis
            k = sim.step_index
            times, positions = sim.trajectory()
            state = analysis.update_braid(times, positions if self._columns is None
                                          else positions[:, self._columns])
            pairs = analysis.pairs()
            if self._columns is not None:
                cols = self._columns
                pairs = [{**pair, "i": int(cols[pair["i"]]), "j": int(cols[pair["j"]])}
                         for pair in pairs]
            arrived = sim.arrived.tolist()
            t = float(sim.time)
            social = [social_momentum_summary(planner.diagnostics()) for planner in sim.planners
                      if planner.name == "sm"]
            collisions = analysis.collisions if self.crowd is None else sim.collision_count
        changes = []
        if state.complexity is not None and state.complexity != self._emitted_complexity:
            when = state.braid.crossing_times[-1] if state.braid and state.braid.crossing_times \
                else t
            changes.append((rounded(when, 4), rounded(state.complexity, 6)))
            self._emitted_complexity = state.complexity
        return {"k": int(k), "t": rounded(t, 6), "word": list(state.word),
                "braid_error": state.error, "complexity": rounded(state.complexity, 6),
                "complexity_changes": changes, "pairs": pairs, "arrived": arrived,
                "social_momentum": social, "collisions": collisions}

    def push_views(self) -> None:
        """Send the live run to the 3D views now (thread-safe)."""
        self._push_views(force=True)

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


__all__ = ["LiveData", "Outbox", "SandboxSession", "clamp_into"]
