"""The live interaction sessions: sockets, the stepping task, the recorder.

:class:`InteractionManager` (one per app, ``app.state.interaction``) holds a
:class:`LiveSession` for every session with a page connected or a trial running. A running
trial is one asyncio task (:meth:`InteractionManager._run`) that steps the trial's
:class:`~server.interaction.live.LiveTrial` at the simulation rate (``dt`` = 0.1 s: 10 steps/s
against the loop's clock, never catching up in a burst), each step computed on a small thread
pool of its own, so a slow planner never blocks the event loop and never takes the threads of
the legibility study's routes. After each step the frame is broadcast: every socket has a
bounded queue and its own sender task, so a slow page drops its oldest frames and never slows
the trial or the other pages.

**Recording**: every step's rows (every agent's state) are handed to a :class:`Recorder`,
which writes them about once a second on one recorder thread (one short transaction per
second, off the legibility study's writer thread). A failed write keeps its rows for the next
one; the trial's end waits for the last write and retries, so nothing is lost while the
database answers.

**Dropped browsers**: a seat's socket closing marks its agent disconnected (held still, its
states marked ``held``); the participant's page (or a new browser with the seat's rejoin link)
opens a socket with the seat's resume secret and takes the seat back. A second socket for a
seat replaces the first (a reload).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from planners.errors import SocnavError
from server.interaction import store
from server.interaction.design import LIMITS, TELEOP, Limits
from server.interaction.live import LiveTrial, StepRows, trial_protocol
from server.ratelimit import TokenBuckets
from server.sandbox.outbox import encode_message

log = logging.getLogger(__name__)

__all__ = ["InteractionManager", "LiveSession", "Connection", "Recorder", "TrialRefused"]


class TrialRefused(SocnavError):
    """A trial cannot start or stop now (the message says why); ``status`` the HTTP status."""

    def __init__(self, message: str, status: int = 409) -> None:
        super().__init__(message)
        self.status = status


class Connection:
    """One page's websocket: a bounded queue of outgoing texts drained by its own sender task,
    and a token bucket for what the page sends.

    Args:
        websocket: the accepted socket.
        role: ``"participant"`` or ``"researcher"``.
        seat: the participant's seat (its agent), ``None`` for a researcher.
        limits: the queue and rate limits.
    """

    def __init__(self, websocket: Any, *, role: str, seat: Optional[int], limits: Limits) -> None:
        self.websocket = websocket
        self.role = role
        self.seat = seat
        self.queue: asyncio.Queue[Optional[str]] = asyncio.Queue(maxsize=limits.queue_frames)
        self.bucket = TokenBuckets(limits.message_rate_per_s, limits.message_burst)
        self.dropped_in = 0   # messages from the page dropped by the rate limit
        self.dropped_out = 0  # frames dropped for a slow page
        self.closed = False
        self.sender: Optional[asyncio.Task] = None

    def start(self) -> None:
        self.sender = asyncio.create_task(self._send_loop())

    def put(self, text: Optional[str]) -> None:
        """Queue a text (``None``: the end); a full queue drops its oldest item (a frame,
        usually)."""
        if self.closed:
            return
        while True:
            try:
                self.queue.put_nowait(text)
                return
            except asyncio.QueueFull:
                try:
                    self.queue.get_nowait()
                    self.dropped_out += 1
                except asyncio.QueueEmpty:  # pragma: no cover - raced to empty
                    pass

    async def _send_loop(self) -> None:
        try:
            while True:
                text = await self.queue.get()
                if text is None:
                    break
                await self.websocket.send_text(text)
        except Exception:  # noqa: BLE001 - the socket is gone; the receive loop ends it
            self.closed = True

    async def close(self, code: int = 1000, reason: str = "", *, flush_s: float = 1.0) -> None:
        """Send what is queued (waiting at most ``flush_s``), then close the socket (best
        effort)."""
        if self.closed:
            return
        self.put(None)  # the sender's end
        self.closed = True
        if self.sender is not None:
            with contextlib.suppress(asyncio.TimeoutError, Exception):
                await asyncio.wait_for(asyncio.shield(self.sender), timeout=flush_s)
            self.sender.cancel()
            try:
                await self.sender
            except (asyncio.CancelledError, Exception):  # noqa: BLE001
                pass
        try:
            await self.websocket.close(code=code, reason=reason)
        except Exception:  # noqa: BLE001 - already closed
            pass


class Recorder:
    """Writes a trial's recorded rows to the database on one thread, about once a second;
    rows of a failed write are kept and written with the next.

    Args:
        database: the app's :class:`~server.db.Database`.
        trial_id: the ``interaction_trial`` row.
        executor: the recorder's thread (one: writes stay in order).
    """

    def __init__(self, database: Any, trial_id: int, executor: ThreadPoolExecutor) -> None:
        self.database = database
        self.trial_id = trial_id
        self.executor = executor
        self._pending: list[StepRows] = []
        self._lock = threading.Lock()
        self.stored = 0
        self.failures = 0
        self.write_seconds: list[float] = []

    def add(self, rows: StepRows) -> None:
        with self._lock:
            self._pending.append(rows)

    @property
    def pending(self) -> int:
        with self._lock:
            return sum(len(r) for r in self._pending)

    def write(self) -> int:
        """Write everything pending (on the recorder's thread); returns the rows written."""
        with self._lock:
            batch, self._pending = self._pending, []
        if not batch:
            return 0
        rows = [row for part in batch for row in part.as_dicts(self.trial_id)]
        started = time.perf_counter()
        try:
            with self.database.session() as session:
                store.insert_states(session, rows)
        except Exception as error:  # noqa: BLE001 - keep the rows, write them next time
            self.failures += 1
            log.warning("interaction trial %s: %d recorded rows not written yet (%s)",
                        self.trial_id, len(rows), error)
            with self._lock:
                self._pending = batch + self._pending
            return 0
        self.write_seconds.append(time.perf_counter() - started)
        self.stored += len(rows)
        return len(rows)

    def schedule(self) -> "asyncio.Future[int]":
        return asyncio.get_running_loop().run_in_executor(self.executor, self.write)

    async def finish(self, attempts: int = 20) -> bool:
        """Write what is left, retrying (0.25 s, 0.5 s, ... up to 2 s apart); whether nothing
        is left."""
        for attempt in range(attempts):
            await self.schedule()
            if not self.pending:
                return True
            await asyncio.sleep(min(0.25 * (attempt + 1), 2.0))
        return not self.pending


@dataclass
class RunningTrial:
    """A trial being stepped, and what its task needs."""

    trial_id: int
    number: int
    condition: str
    teleoperated: bool
    live: LiveTrial
    recorder: Recorder
    task: Optional[asyncio.Task] = None
    stop: bool = False


@dataclass
class LiveSession:
    """A session with pages connected or a trial running."""

    code: str
    session_id: int
    title: str
    seats: int
    trials: list[dict[str, Any]]      # [{"number", "condition", "teleoperated"}]
    joined: set[int] = field(default_factory=set)
    sockets: dict[int, Connection] = field(default_factory=dict)  # seat -> its page
    researchers: set[Connection] = field(default_factory=set)
    running: Optional[RunningTrial] = None
    ended: dict[int, str] = field(default_factory=dict)  # trial number -> status, this run

    def lobby(self) -> dict[str, Any]:
        """Who is in: every seat, joined or not, connected or not."""
        return {"type": "lobby", "seats": [
            {"seat": s, "joined": s in self.joined, "connected": s in self.sockets}
            for s in range(1, self.seats + 1)],
            "researchers": len(self.researchers)}

    def connections(self) -> list[Connection]:
        return [*self.sockets.values(), *self.researchers]

    def broadcast(self, message: dict[str, Any], *, researchers_only: bool = False) -> None:
        text = encode_message(message)  # encoded once for every page
        for conn in (self.researchers if researchers_only else self.connections()):
            conn.put(text)


class InteractionManager:
    """Every live interaction session of one app.

    Args:
        database: the app's :class:`~server.db.Database`.
        limits: the bounds (:data:`~server.interaction.design.LIMITS`).
    """

    def __init__(self, database: Any, limits: Limits = LIMITS) -> None:
        self.database = database
        self.limits = limits
        self.sessions: dict[str, LiveSession] = {}
        self.step_executor = ThreadPoolExecutor(max_workers=limits.max_live,
                                                thread_name_prefix="interaction-step")
        self.record_executor = ThreadPoolExecutor(max_workers=1,
                                                  thread_name_prefix="interaction-record")
        self._loading: dict[str, asyncio.Lock] = {}

    # ----------------------------------------------------------------- sessions

    def _load(self, code: str) -> LiveSession:
        with self.database.read_session() as db:
            row = store.get_session(db, code)
            seats = store.seats_of(db, row.id)
            trials = store.trials_of(db, row.id)
            return LiveSession(code=row.code, session_id=row.id, title=row.title,
                               seats=row.seats,
                               trials=[{"number": t.number, "condition": t.condition,
                                        "teleoperated": t.planner == TELEOP} for t in trials],
                               joined={s.seat for s in seats})

    async def session(self, code: str) -> LiveSession:
        """The live session of a code (loaded from the database on first use).

        Raises:
            server.errors.NotFound: no such session.
        """
        live = self.sessions.get(code)
        if live is not None:
            return live
        lock = self._loading.setdefault(code, asyncio.Lock())
        async with lock:
            live = self.sessions.get(code)
            if live is None:
                live = await asyncio.get_running_loop().run_in_executor(None, self._load, code)
                self.sessions[code] = live
        self._loading.pop(code, None)
        return live

    def _forget_if_idle(self, live: LiveSession) -> None:
        if not live.connections() and live.running is None:
            self.sessions.pop(live.code, None)

    def note_joined(self, code: str, seat: int) -> None:
        """A participant took seat ``seat`` (the join route): the lobby shows it."""
        live = self.sessions.get(code)
        if live is not None:
            live.joined.add(seat)
            live.broadcast(live.lobby())

    def live_count(self) -> int:
        return sum(1 for s in self.sessions.values() if s.running is not None)

    # ----------------------------------------------------------------- sockets

    def attach(self, live: LiveSession, conn: Connection) -> Optional[Connection]:
        """Add a page; returns the page it replaced (the same seat's older socket), if any."""
        replaced = None
        if conn.role == "participant":
            replaced = live.sockets.get(conn.seat)
            live.sockets[conn.seat] = conn
            live.joined.add(conn.seat)
            if live.running is not None:
                live.running.live.set_connected(conn.seat, True)
        else:
            live.researchers.add(conn)
            self._teleop_driver(live)
        conn.start()
        live.broadcast(live.lobby())
        return replaced

    def detach(self, live: LiveSession, conn: Connection) -> None:
        """A page's socket closed: its agent is held from the next step on."""
        if conn.role == "participant":
            if live.sockets.get(conn.seat) is conn:
                del live.sockets[conn.seat]
                if live.running is not None:
                    live.running.live.set_connected(conn.seat, False)
        else:
            live.researchers.discard(conn)
            self._teleop_driver(live)
        live.broadcast(live.lobby())
        self._forget_if_idle(live)

    def _teleop_driver(self, live: LiveSession) -> None:
        run = live.running
        if run is not None and run.teleoperated:
            run.live.set_connected(0, bool(live.researchers))

    def command(self, live: LiveSession, conn: Connection, vx: float, vy: float, seq: int) -> None:
        """A page's keys: its seat's disc (a researcher: the robot in TE)."""
        run = live.running
        if run is None:
            return
        agent = conn.seat if conn.role == "participant" else 0
        if agent == 0 and not run.teleoperated:
            return
        run.live.command(agent, (vx, vy), seq)

    # ----------------------------------------------------------------- trials

    async def start_trial(self, code: str, number: int, *, free_seats: bool = False
                          ) -> dict[str, Any]:
        """Start trial ``number`` of a session: its seats all taken, or with ``free_seats``
        the free ones' discs held still for the whole trial (a participant who did not come).

        Raises:
            TrialRefused: a trial of this session is running, seats are free (without
                ``free_seats``), too many trials run on this server (503), or the trial ran
                already.
        """
        live = await self.session(code)
        if live.running is not None:
            raise TrialRefused(f"trial {live.running.number} is running; stop it first")
        if self.live_count() >= self.limits.max_live:
            raise TrialRefused(f"{self.limits.max_live} interaction trials are running on this "
                               "server; start this one when one ends", status=503)
        if len(live.joined) < live.seats and not free_seats:
            raise TrialRefused(f"{len(live.joined)} of {live.seats} seats are taken; a trial "
                               "starts when every seat is (or with the free seats' discs held)",
                               status=409)
        loop = asyncio.get_running_loop()

        def prepare() -> tuple[Any, Any, float, float, int]:
            with self.database.session() as db:
                row = store.get_session(db, code)
                trial = store.get_trial(db, row.id, number)
                store.begin_trial(db, trial.id)
                return trial.id, (trial.condition, trial.planner, dict(trial.params)), \
                    row.trial_seconds, row.dt, trial.seed

        from server.errors import Refused
        try:
            trial_id, (condition, planner, params), duration, dt, seed = \
                await loop.run_in_executor(None, prepare)
        except Refused as error:
            raise TrialRefused(str(error), status=error.status_code) from None
        protocol = trial_protocol(humans=live.seats, duration=duration, dt=dt, planner=planner,
                                  params=params)
        teleop = planner == TELEOP
        trial = LiveTrial(protocol, seed=int(seed) % (2 ** 32), teleoperated=teleop)
        for seat in live.sockets:
            trial.set_connected(seat, True)
        run = RunningTrial(trial_id=trial_id, number=number, condition=condition,
                           teleoperated=teleop, live=trial,
                           recorder=Recorder(self.database, trial_id, self.record_executor))
        live.running = run
        self._teleop_driver(live)
        run.task = asyncio.create_task(self._run(live, run))
        return {"number": number, "condition": condition, "teleoperated": teleop,
                "duration": duration, "dt": dt}

    async def stop_trial(self, code: str) -> dict[str, Any]:
        """Stop the running trial of a session (its recording so far is kept, status
        ``stopped``); waits for it to be stored."""
        live = self.sessions.get(code)
        run = live.running if live is not None else None
        if run is None:
            raise TrialRefused("no trial of this session is running")
        run.stop = True
        await asyncio.shield(run.task)
        return {"number": run.number, "status": live.ended.get(run.number)}

    def trial_message(self, live: LiveSession, *, researcher: bool) -> Optional[dict[str, Any]]:
        """What a page joining now needs to draw the running trial (``None``: none runs)."""
        run = live.running
        if run is None:
            return None
        message = {"type": "trial_start", "number": run.number, "layout": run.live.layout()}
        if researcher:
            message["condition"] = run.condition
        return message

    async def _run(self, live: LiveSession, run: RunningTrial) -> None:
        """Step the trial at the simulation rate, broadcast, record; store its end."""
        loop = asyncio.get_running_loop()
        trial = run.live
        dt = trial.protocol.dt
        flush_every = max(1, int(round(1.0 / dt)))
        started_wall = time.perf_counter()
        start = loop.time()
        late = stalls = 0
        status = "stopped"
        for conn in live.sockets.values():
            conn.put(encode_message(self.trial_message(live, researcher=False)))
        for conn in live.researchers:
            conn.put(encode_message(self.trial_message(live, researcher=True)))
        live.broadcast(trial.frame())
        try:
            while not trial.done and not run.stop:
                k = trial.step_index + 1
                delay = start + k * dt - loop.time()
                if delay > 0:
                    await asyncio.sleep(delay)
                elif delay < -dt:
                    late += 1
                    if delay < -5 * dt:  # a stall: go on from now rather than burst
                        stalls += 1
                        start = loop.time() - k * dt
                await loop.run_in_executor(self.step_executor, trial.step)
                live.broadcast(trial.frame())
                if k % flush_every == 0:
                    run.recorder.add(trial.take_rows())
                    run.recorder.schedule()
            status = "done" if trial.done else "stopped"
        except asyncio.CancelledError:
            status = "stopped"
            raise
        except Exception:  # noqa: BLE001 - a planner failed: keep what was recorded
            log.exception("interaction trial %s failed", run.trial_id)
            status = "stopped"
        finally:
            wall = time.perf_counter() - started_wall
            run.recorder.add(trial.take_rows())
            complete = await run.recorder.finish()
            steps = trial.step_index
            compute = np.asarray(trial.step_seconds) * 1e3
            writes = np.asarray(run.recorder.write_seconds) * 1e3
            timing = {
                "steps": steps, "wall_s": round(wall, 3),
                "steps_per_s": round(steps / wall, 3) if wall > 0 else None,
                "target_steps_per_s": round(1.0 / dt, 3), "late_steps": late, "stalls": stalls,
                "step_ms_median": _q(compute, 50), "step_ms_p99": _q(compute, 99),
                "step_ms_max": _q(compute, 100),
                "write_ms_median": _q(writes, 50), "write_ms_max": _q(writes, 100),
                "writes": len(writes), "write_failures": run.recorder.failures,
                "rows_written": run.recorder.stored, "rows_unwritten": run.recorder.pending,
                "recording_complete": complete,
                "frames_dropped": sum(c.dropped_out for c in live.connections())}
            events = trial.events()

            def finish() -> None:
                with self.database.session() as db:
                    store.finish_trial(db, run.trial_id, status=status, last_step=steps,
                                       events=events, timing=timing)

            try:
                await loop.run_in_executor(self.record_executor, finish)
            except Exception:  # noqa: BLE001
                log.exception("interaction trial %s: its end was not stored", run.trial_id)
            live.ended[run.number] = status
            live.running = None
            live.broadcast({"type": "trial_end", "number": run.number, "status": status})
            live.broadcast({"type": "trial_timing", "number": run.number, "timing": timing},
                           researchers_only=True)
            self._forget_if_idle(live)

    async def forget(self, code: str) -> None:
        """A session is being deleted: close its pages (refused while a trial runs).

        Raises:
            TrialRefused: a trial of the session is running.
        """
        live = self.sessions.get(code)
        if live is None:
            return
        if live.running is not None:
            raise TrialRefused(f"trial {live.running.number} is running; stop it first")
        for conn in live.connections():
            conn.put(encode_message({"type": "error", "code": "refused",
                                     "message": "this session was deleted by the researcher"}))
            await conn.close(1000, "deleted")
        self.sessions.pop(code, None)

    async def shutdown(self) -> None:
        """Stop every running trial (recording kept) and close every page."""
        for live in list(self.sessions.values()):
            if live.running is not None:
                live.running.stop = True
                try:
                    await live.running.task
                except Exception:  # noqa: BLE001
                    pass
            for conn in live.connections():
                await conn.close(1001, "the server is stopping")
        self.step_executor.shutdown(wait=False)
        self.record_executor.shutdown(wait=True)


def _q(values: np.ndarray, q: float) -> Optional[float]:
    return round(float(np.percentile(values, q)), 3) if values.size else None
