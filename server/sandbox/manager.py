"""The registry of live sandbox sessions, with a limit on how many run at once."""

from __future__ import annotations

import secrets
import threading
from typing import Optional

from planners.errors import SocnavError
from server.sandbox.outbox import Outbox
from server.sandbox.session import SandboxSession


class SessionLimitReached(SocnavError):
    """Every sandbox slot is taken; the message says so and what to do."""


class SessionManager:
    """Creates, finds and closes :class:`SandboxSession` s.

    Args:
        max_sessions: how many sessions may run at once (each has a stepping thread).
    """

    def __init__(self, max_sessions: int = 8) -> None:
        if max_sessions < 1:
            raise ValueError(f"max_sessions must be >= 1, got {max_sessions}")
        self.max_sessions = int(max_sessions)
        self._sessions: dict[str, SandboxSession] = {}
        self._lock = threading.Lock()

    def create(self, *, outbox: Optional[Outbox] = None) -> SandboxSession:
        """A new, started session with a fresh unguessable id.

        Raises:
            SessionLimitReached: when ``max_sessions`` sessions are running.
        """
        with self._lock:
            if len(self._sessions) >= self.max_sessions:
                raise SessionLimitReached(
                    f"the sandbox is full: {len(self._sessions)} sessions are running, the limit "
                    f"of this server. Close another sandbox tab, or try again in a moment.")
            session_id = secrets.token_urlsafe(16)
            session = SandboxSession(session_id, outbox=outbox)
            self._sessions[session_id] = session
        return session.start()

    def get(self, session_id: str) -> Optional[SandboxSession]:
        with self._lock:
            return self._sessions.get(session_id)

    def close(self, session_id: str) -> bool:
        """Stop and forget a session (its thread ends, its 3D views detach); False if unknown."""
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
