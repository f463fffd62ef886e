"""Counting websockets that have not said hello yet, in all and per client.

A socket between its accept and its hello holds a coroutine and a file descriptor but belongs
to no session yet, so the per-session caps do not see it; :class:`HelloGate` bounds them (all
clients together and each client apart), so sockets that never say hello cannot pile up.
"""

from __future__ import annotations

import threading
from collections import Counter
from contextlib import contextmanager
from typing import Iterator, Optional

from planners.errors import SocnavError


class GateFull(SocnavError):
    """Too many sockets wait for their hello (the message says whose)."""


class HelloGate:
    """``with gate.waiting(client): ...`` around a socket's hello phase.

    Args:
        max_total: sockets that may wait for their hello at once, all clients together.
        max_per_client: of those, how many one client (an address) may hold.
    """

    def __init__(self, max_total: int, max_per_client: int) -> None:
        if max_total < 1 or max_per_client < 1:
            raise ValueError("the gate's limits must be >= 1")
        self.max_total = int(max_total)
        self.max_per_client = int(max_per_client)
        self._per_client: Counter[str] = Counter()
        self._total = 0
        self._lock = threading.Lock()

    def pending(self, client: Optional[str] = None) -> int:
        """Sockets waiting now: all of them, or ``client``'s."""
        with self._lock:
            return self._total if client is None else self._per_client[client or ""]

    @contextmanager
    def waiting(self, client: Optional[str]) -> Iterator[None]:
        """Hold one place while the block runs; :class:`GateFull` if none is free."""
        key = client or ""
        with self._lock:
            if self._total >= self.max_total:
                raise GateFull("the server has too many pages connecting; try again in a moment")
            if self._per_client[key] >= self.max_per_client:
                raise GateFull("too many pages from your address are connecting at once")
            self._total += 1
            self._per_client[key] += 1
        try:
            yield
        finally:
            with self._lock:
                self._total -= 1
                self._per_client[key] -= 1
                if self._per_client[key] <= 0:
                    del self._per_client[key]
