"""The registry of live sandbox sessions: a bounded pool of worker processes.

Every session is a :class:`~server.sandbox.proxy.SessionProxy` whose simulation runs in a
worker process of its own (:mod:`server.sandbox.worker`); at most ``max_sessions`` run at once,
so the sandbox's processes are bounded whatever the traffic, and each steps within its
step-rate budget at a lowered scheduling priority.
"""

from __future__ import annotations

import secrets
import threading
from typing import Optional

from planners.errors import SocnavError
from server.sandbox.proxy import SessionProxy, ViewPump


class SessionLimitReached(SocnavError):
    """Every sandbox slot is taken; the message says so and what to do."""


class SessionManager:
    """Creates, finds and closes sandbox sessions (:class:`SessionProxy`).

    Args:
        max_sessions: how many sessions (worker processes) may run at once.
        max_steps_per_s: each session's step-rate budget (``None``: unbounded).
        nice: how much each worker lowers its scheduling priority (0: not at all).
        max_view_draws_per_s: the 3D views' redraw budget, all sessions together
            (:class:`ViewPump`: viser draws in the server process).
    """

    def __init__(self, max_sessions: int = 8, *, max_steps_per_s: Optional[float] = 100.0,
                 nice: int = 19, max_view_draws_per_s: float = 20.0) -> None:
        if max_sessions < 1:
            raise ValueError(f"max_sessions must be >= 1, got {max_sessions}")
        self.max_sessions = int(max_sessions)
        self.max_steps_per_s = max_steps_per_s
        self.nice = int(nice)
        self.views = ViewPump(max_view_draws_per_s)
        self._sessions: dict[str, SessionProxy] = {}
        self._starting = 0
        self._lock = threading.Lock()

    def create(self) -> SessionProxy:
        """A new session (its worker process started) with a fresh unguessable id. Blocking
        (a process start): call it from a worker thread, not the event loop.

        Raises:
            SessionLimitReached: when ``max_sessions`` sessions are running.
        """
        with self._lock:
            if len(self._sessions) + self._starting >= self.max_sessions:
                raise SessionLimitReached(
                    f"the sandbox is full: {len(self._sessions) + self._starting} sessions are "
                    f"running, the limit of this server. Close another sandbox tab, or try "
                    f"again in a moment.")
            self._starting += 1
        try:
            session = SessionProxy(secrets.token_urlsafe(16), max_steps_per_s=self.max_steps_per_s,
                                   nice=self.nice, views=self.views)
        finally:
            with self._lock:
                self._starting -= 1
        with self._lock:
            self._sessions[session.id] = session
        return session

    def get(self, session_id: str) -> Optional[SessionProxy]:
        with self._lock:
            return self._sessions.get(session_id)

    def close(self, session_id: str) -> bool:
        """Stop and forget a session (its worker ends, its 3D views detach); False if unknown."""
        with self._lock:
            session = self._sessions.pop(session_id, None)
        if session is None:
            return False
        session.close()
        return True

    def close_all(self) -> None:
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for session in sessions:
            session.close()

    def ids(self) -> list[str]:
        with self._lock:
            return list(self._sessions)

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)
