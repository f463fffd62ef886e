"""The messages a sandbox session has for its page: :class:`Outbox`.

The session's thread writes control messages and per-step frames; the websocket route's sender
task drains them. Consecutive frames are merged into ``frames`` batches (downsampled to at most
:data:`MAX_FRAMES_PER_BATCH` steps), so a slow page gets fewer, larger messages instead of a
growing backlog.
"""

from __future__ import annotations

import json
import threading
from collections import deque
from typing import Any, Callable, Optional

import numpy as np

#: At most this many steps go to the page in one ``frames`` message (older ones are dropped).
MAX_FRAMES_PER_BATCH = 30
#: The most items an undrained outbox keeps (the oldest are dropped beyond it).
MAX_QUEUED = 20_000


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
            if len(self._items) > MAX_QUEUED:  # nobody is draining: keep the newest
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


def encode_message(message: dict[str, Any]) -> str:
    """A message as the compact JSON text the page receives (a NaN goes as ``null``)."""
    try:
        return json.dumps(message, separators=(",", ":"), allow_nan=False)
    except ValueError:  # a NaN somewhere: send it as null rather than invalid JSON
        from planners.jsonsafe import json_ready

        return json.dumps(json_ready(message), separators=(",", ":"), allow_nan=False)


__all__ = ["MAX_FRAMES_PER_BATCH", "Outbox", "encode_message"]
