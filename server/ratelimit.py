"""In-memory token buckets (per participant, or one for the whole server).

A bucket holds at most ``burst`` tokens and refills at ``rate_per_s``; each request takes one.
The state lives in the server process (one process serves the study), so a restart refills every
bucket. Keys are participant ids, never network addresses.
"""

from __future__ import annotations

import threading
import time
from typing import Callable, Hashable


class TokenBuckets:
    """Token buckets keyed by any hashable (thread-safe).

    Args:
        rate_per_s: tokens added per second.
        burst: bucket size (the most requests allowed at once).
        max_keys: when more keys than this are tracked, full (idle) buckets are forgotten.
        clock: monotonic seconds (for tests).
    """

    def __init__(self, rate_per_s: float, burst: int, *, max_keys: int = 100_000,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if rate_per_s <= 0 or burst < 1:
            raise ValueError("rate_per_s must be > 0 and burst >= 1")
        self.rate_per_s = float(rate_per_s)
        self.burst = float(burst)
        self.max_keys = max_keys
        self._clock = clock
        self._lock = threading.Lock()
        self._buckets: dict[Hashable, tuple[float, float]] = {}  # key -> (tokens, last time)

    def take(self, key: Hashable = None) -> float:
        """Take a token for ``key``: 0.0 when allowed, else the seconds until one is available."""
        now = self._clock()
        with self._lock:
            tokens, last = self._buckets.get(key, (self.burst, now))
            tokens = min(self.burst, tokens + (now - last) * self.rate_per_s)
            if tokens >= 1.0:
                self._buckets[key] = (tokens - 1.0, now)
                if len(self._buckets) > self.max_keys:
                    self._prune(now)
                return 0.0
            self._buckets[key] = (tokens, now)
            return (1.0 - tokens) / self.rate_per_s

    def _prune(self, now: float) -> None:
        for key, (tokens, last) in list(self._buckets.items()):
            if tokens + (now - last) * self.rate_per_s >= self.burst:
                del self._buckets[key]
