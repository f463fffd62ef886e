"""The live interaction sessions of one app: loading them, pages attaching and leaving,
trials starting, stopping and ending.

:class:`InteractionManager` (one per app, ``app.state.interaction``) holds a
:class:`~server.interaction.live_session.LiveSession` for every session with a page connected
or a trial running. A running trial is one asyncio task (:meth:`InteractionManager._run`) that
steps it (:func:`~server.interaction.stepping.step_until_end`), its rows recorded by a
:class:`~server.interaction.recorder.Recorder`; every page is a
:class:`~server.interaction.connection.Connection` with its own bounded queue.

**Dropped browsers**: a seat's socket closing marks its agent disconnected (held still, its
states marked ``held``); the participant's page (or a new browser with the seat's rejoin link)
opens a socket with the seat's resume secret and takes the seat back. A second socket for a
seat replaces the first (a reload).
"""

from __future__ import annotations

import asyncio
import logging
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Optional

from sqlalchemy.exc import SQLAlchemyError

from planners.errors import SocnavError
from server.interaction import store
from server.interaction.connection import Connection
from server.interaction.design import LIMITS, TELEOP, Limits
from server.interaction.live import LiveTrial, trial_protocol
from server.interaction.live_session import LiveSession, RunningTrial
from server.interaction.recorder import Recorder
from server.interaction.stepping import Pacing, step_until_end, trial_timing
from server.sandbox.outbox import encode_message

log = logging.getLogger(__name__)

__all__ = ["InteractionManager", "TrialRefused"]


class TrialRefused(SocnavError):
    """A trial cannot start or stop now (the message says why); ``status`` the HTTP status."""

    def __init__(self, message: str, status: int = 409) -> None:
        super().__init__(message)
        self.status = status


class InteractionManager:
    """Every live interaction session of one app.

    Args:
        database: the app's :class:`~server.db.Database`.
        limits: the bounds (:data:`~server.interaction.design.LIMITS`).
        step_on_input: a new command is applied by a step taken at once (at most one step
            ahead of the clock), not at the next tick (:func:`.stepping.step_until_end`).
    """

    def __init__(self, database: Any, limits: Limits = LIMITS, *,
                 step_on_input: bool = True) -> None:
        self.database = database
        self.limits = limits
        self.step_on_input = step_on_input
        self.sessions: dict[str, LiveSession] = {}
        self.step_executor = ThreadPoolExecutor(max_workers=limits.max_live,
                                                thread_name_prefix="interaction-step")
        self.record_executor = ThreadPoolExecutor(max_workers=1,
                                                  thread_name_prefix="interaction-record")
        self._loading: dict[str, asyncio.Lock] = {}

    # ----------------------------------------------------------------- sessions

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
                loop = asyncio.get_running_loop()
                live = await loop.run_in_executor(None, LiveSession.load, self.database, code)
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
        """In a TE trial the robot is driven while a researcher page (not a viewer's) is open,
        and held otherwise."""
        run = live.running
        if run is not None and run.teleoperated:
            run.live.set_connected(0, any(c.role == "researcher" for c in live.researchers))

    def command(self, live: LiveSession, conn: Connection, vx: float, vy: float, seq: int) -> None:
        """A page's keys: its seat's disc (a researcher: the robot in TE; a viewer's are
        ignored, as the server refuses a viewer every state-changing request)."""
        run = live.running
        if run is None or conn.role == "viewer":
            return
        agent = conn.seat if conn.role == "participant" else 0
        if agent == 0 and not run.teleoperated:
            return
        run.live.command(agent, (vx, vy), seq)
        run.commanded.set()  # the stepping task may take the step applying it now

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

    async def _run(self, live: LiveSession, run: RunningTrial) -> None:
        """Step the trial at the simulation rate, broadcast, record; store its end."""
        started_wall = time.perf_counter()
        pacing = Pacing()
        status = "stopped"
        try:
            status = await step_until_end(live, run, self.step_executor, pacing,
                                          step_on_input=self.step_on_input)
        except asyncio.CancelledError:
            status = "stopped"
            raise
        except Exception:  # noqa: BLE001 - a planner failed: keep what was recorded
            log.exception("interaction trial %s failed", run.trial_id)
            status = "stopped"
        finally:
            await self._end(live, run, status, pacing, time.perf_counter() - started_wall)

    async def _end(self, live: LiveSession, run: RunningTrial, status: str, pacing: Pacing,
                   wall: float) -> None:
        """A trial's end (``wall`` seconds after it started): its last rows written, its
        status, events and timing stored, the pages told, the session forgotten if idle."""
        trial = run.live
        run.recorder.add(trial.take_rows())
        complete = await run.recorder.finish()
        steps = trial.step_index
        timing = trial_timing(live, run, wall=wall, pacing=pacing, complete=complete)
        events = trial.events()

        def finish() -> None:
            with self.database.session() as db:
                store.finish_trial(db, run.trial_id, status=status, last_step=steps,
                                   events=events, timing=timing)

        try:
            await asyncio.get_running_loop().run_in_executor(self.record_executor, finish)
        except SQLAlchemyError:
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
                except Exception:  # noqa: BLE001 - the shutdown goes on to every other
                    # session whatever one trial's task raised (its own failures are logged)
                    log.exception("interaction session %s: its trial task failed", live.code)
            for conn in live.connections():
                await conn.close(1001, "the server is stopping")
        self.step_executor.shutdown(wait=False)
        self.record_executor.shutdown(wait=True)

