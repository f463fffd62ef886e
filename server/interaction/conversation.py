"""A page's conversation on an admitted interaction socket: the welcome, then ``move`` and
``ping`` messages until the page leaves (the wire protocol is described in
:mod:`server.api.routes.interaction`).

A page that keeps sending beyond its rate limit (:class:`~.connection.Connection`'s bucket)
has its messages dropped, and after :data:`MAX_DROPPED` of them it is told and closed.
"""

from __future__ import annotations

from typing import Any, Optional

from fastapi import WebSocket, WebSocketDisconnect

from server.interaction.admission import send
from server.interaction.connection import Connection
from server.interaction.design import LIMITS
from server.interaction.live_session import LiveSession
from server.interaction.manager import InteractionManager
from server.interaction.schemas import BadMessage, Move, Ping, parse_message
from server.sandbox.outbox import encode_message

__all__ = ["MAX_DROPPED", "welcome_message", "converse"]

#: A socket whose messages the rate limit dropped this many times is closed.
MAX_DROPPED = 200


def welcome_message(live: LiveSession, role: str, seat: Optional[dict[str, Any]]
                    ) -> dict[str, Any]:
    """The first message a page gets: the session, the running trial if any and the trials
    ended this run; a participant's seat (its helmet, its agent, the trials it answered and
    those ended), or for a researcher the conditions in order."""
    welcome = {"type": "welcome", "role": role, "title": live.title, "seats": live.seats,
               "trials": len(live.trials),
               "trial": live.trial_message(researcher=role != "participant"),
               "ended": [n for n, _ in live.ended.items()]}
    if seat:
        welcome.update(seat=seat["seat"], helmet=seat["helmet"], agent=seat["seat"],
                       answered=seat["answered"], ended=seat["ended"])
    else:
        welcome["conditions"] = live.trials
    return welcome


def _error(code: str, message: str) -> str:
    return encode_message({"type": "error", "code": code, "message": message})


def _handle(manager: InteractionManager, live: LiveSession, conn: Connection,
            text: Optional[str]) -> None:
    """One message from the page: keys as a velocity, or a ping; a bad one is answered."""
    try:
        message = parse_message(text)
    except BadMessage as error:
        conn.put(_error("bad_message", str(error)))
        return
    if isinstance(message, Move):
        try:
            manager.command(live, conn, message.vx, message.vy, message.seq)
        except ValueError as error:
            conn.put(_error("bad_message", str(error)))
    elif isinstance(message, Ping):
        conn.put(encode_message({"type": "pong", "t": message.t}))


async def converse(websocket: WebSocket, manager: InteractionManager, live: LiveSession,
                   role: str, seat: Optional[dict[str, Any]]) -> None:
    """Welcome the admitted page, attach it (replacing the seat's older page), answer its
    messages until it leaves or floods, then detach and close it."""
    conn = Connection(websocket, role=role, seat=seat["seat"] if seat else None, limits=LIMITS)
    await send(websocket, welcome_message(live, role, seat))
    replaced = manager.attach(live, conn)
    if replaced is not None:
        replaced.put(_error("replaced", "this seat was opened in another page"))
        await replaced.close(4000, "replaced")
    try:
        while not conn.closed:
            received = await websocket.receive()
            if received["type"] == "websocket.disconnect":
                break
            text = received.get("text")  # binary frames are refused by parse_message
            if conn.bucket.take() > 0:
                conn.dropped_in += 1
                if conn.dropped_in > MAX_DROPPED:
                    await send(websocket, {"type": "error", "code": "rate",
                                           "message": "too many messages; closed"})
                    break
                continue
            _handle(manager, live, conn, text)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        manager.detach(live, conn)
        await conn.close()
