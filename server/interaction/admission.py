"""A socket's way into an interaction session: the caps on sockets (all of them, and those still
waiting for their hello, per client), the hello, and who it authenticates (a seat's resume
secret, or a logged-in researcher). Used by :mod:`server.api.routes.interaction`."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any, Optional

from fastapi import FastAPI, WebSocket
from starlette.websockets import WebSocketDisconnect

from server import auth
from server.errors import NotFound
from server.interaction import store
from server.interaction.manager import InteractionManager
from server.interaction.schemas import BadMessage, Hello, parse_message
from server.ratelimit import client_address
from server.sandbox.outbox import encode_message
from server.socket_gate import GateFull, HelloGate
from server.state import app_state

log = logging.getLogger(__name__)

#: Sockets open at once on this server (all sessions), and the seconds a socket may take to
#: say hello.
MAX_SOCKETS = 200
HELLO_TIMEOUT_S = 10.0
#: Of those, sockets that may wait for their hello at once, all clients and each client.
MAX_HELLO_PENDING = 50
MAX_HELLO_PENDING_PER_CLIENT = 8
#: What sending to or closing a socket raises when the client is gone already.
_GONE = (WebSocketDisconnect, OSError, RuntimeError)


async def send(websocket: WebSocket, message: dict[str, Any]) -> None:
    await websocket.send_text(encode_message(message))


def _socket_count(manager: InteractionManager, gate: HelloGate) -> int:
    """Sockets open: attached to a session, or still waiting for their hello."""
    return sum(len(s.connections()) for s in manager.sessions.values()) + gate.pending()


def hello_gate(app: FastAPI) -> HelloGate:
    """The app's :class:`HelloGate` (made on first use)."""
    state = app_state(app)
    if state.interaction_hello_gate is None:
        state.interaction_hello_gate = HelloGate(MAX_HELLO_PENDING, MAX_HELLO_PENDING_PER_CLIENT)
    return state.interaction_hello_gate


async def refuse_full(websocket: WebSocket, message: str) -> None:
    """Say ``full`` with why and close (1013); the client may be gone already."""
    with contextlib.suppress(*_GONE):
        await send(websocket, {"type": "error", "code": "full", "message": message})
        await websocket.close(code=1013)


async def _authenticate(websocket: WebSocket, code: str, hello: Hello) -> tuple[str, Any]:
    """``("participant", seat row)``, ``("researcher", None)`` or, for a viewer account (read
    only: it watches, it does not drive the robot), ``("viewer", None)``; raises
    ``PermissionError``."""
    db = websocket.app.state.database

    def check() -> tuple[str, Any]:
        with db.read_session() as session:
            if hello.role == "researcher":
                row = auth.resolve_session(session, websocket.cookies.get(auth.SESSION_COOKIE))
                if row is None:
                    raise PermissionError("log in as a researcher first")
                # as auth.researcher_from_request: only an owner changes anything
                return ("researcher" if row.user.role == "owner" else "viewer"), None
            seat = store.seat_by_secret(session, code, hello.secret)
            if seat is None:
                raise PermissionError("this seat secret does not open a seat of this session")
            answered = store.answered_trials(session, seat.id)
            numbers = {t.id: t.number for t in store.trials_of(session, seat.session_id)}
            ended = [t.number for t in store.trials_of(session, seat.session_id)
                     if t.status in ("done", "stopped", "interrupted")]
            return "participant", {"seat": seat.seat, "helmet": seat.helmet,
                                   "answered": sorted(numbers[i] for i in answered if i in numbers),
                                   "ended": ended}

    return await asyncio.get_running_loop().run_in_executor(None, check)


async def admit(websocket: WebSocket, code: str, manager: InteractionManager
                 ) -> Optional[tuple[Any, str, Any]]:
    """Accept a socket and wait for its hello: ``(live session, role, seat)``, or ``None`` once
    the socket has been refused and closed (full, no hello, a bad or unauthorised hello)."""
    gate = hello_gate(websocket.app)
    await websocket.accept()
    if _socket_count(manager, gate) >= MAX_SOCKETS:
        await refuse_full(websocket, "the server has too many interaction pages open")
        return None
    try:
        with gate.waiting(client_address(websocket)):
            text = await asyncio.wait_for(websocket.receive_text(), timeout=HELLO_TIMEOUT_S)
            hello = parse_message(text)
            if not isinstance(hello, Hello):
                raise BadMessage("the first message must be hello")
            live = await manager.session(code)
            role, seat = await _authenticate(websocket, code, hello)
            return live, role, seat
    except GateFull as error:
        await refuse_full(websocket, str(error))
    except (asyncio.TimeoutError, WebSocketDisconnect):
        with contextlib.suppress(*_GONE):
            await websocket.close(code=1008, reason="no hello")
    except Exception as error:  # noqa: BLE001 - the socket is answered and closed whatever
        # failed; the expected refusals say why, anything else is logged
        if isinstance(error, (BadMessage, PermissionError, NotFound)):
            message = str(error)
        else:
            log.exception("interaction socket for %s refused", code)
            message = "the server could not open this session; try again"
        with contextlib.suppress(*_GONE):
            await send(websocket, {"type": "error", "code": "refused", "message": message})
            await websocket.close(code=1008)
    return None
