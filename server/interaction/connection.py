"""One page's websocket in an interaction session: a bounded outgoing queue drained by the
connection's own sender task (a slow page drops its oldest frames and never slows the trial or
the other pages), and a token bucket for what the page sends."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any, Optional

from server.interaction.design import Limits
from server.ratelimit import TokenBuckets

log = logging.getLogger(__name__)

__all__ = ["Connection"]


class Connection:
    """One page's websocket: a bounded queue of outgoing texts drained by its own sender task,
    and a token bucket for what the page sends.

    Args:
        websocket: the accepted socket.
        role: ``"participant"``, ``"researcher"`` or ``"viewer"`` (a read-only researcher
            account: watches, never drives).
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
        except Exception as error:  # noqa: BLE001 - the sender must end on any socket failure
            # (starlette's RuntimeError, the ASGI server's own disconnect errors): the socket
            # is gone and the receive loop ends it
            log.debug("interaction socket: sending failed (%r)", error)
            self.closed = True

    async def close(self, code: int = 1000, reason: str = "", *, flush_s: float = 1.0) -> None:
        """Send what is queued (waiting at most ``flush_s``), then close the socket (best
        effort)."""
        if self.closed:
            return
        self.put(None)  # the sender's end
        self.closed = True
        if self.sender is not None:
            # The sender ends by itself on any socket error, so only the wait can fail.
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(asyncio.shield(self.sender), timeout=flush_s)
            self.sender.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self.sender
        try:
            await self.websocket.close(code=code, reason=reason)
        except Exception as error:  # noqa: BLE001 - closing is best effort on a socket that
            # may be gone already, whichever layer reports it
            log.debug("interaction socket: close failed (%r)", error)
