"""Submission rate limit: a sliding window per token (per owner), in each API process.

``RateLimiter.hit(key)`` records one submission of ``key`` and raises :class:`RateLimited`
(answered with 429, ``Retry-After`` and the limit's name) when ``key`` already made
``limit`` submissions in the last ``window_s`` seconds. Every submission attempt that passes
authentication counts, valid or not: validating a study costs CPU too. The window is kept
in memory, so each API process counts on its own (run one API process, or divide the limit
by their number) and a restart forgets it.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque


class RateLimited(Exception):
    def __init__(self, key: str, limit: int, window_s: float, retry_after_s: float):
        super().__init__(f"{key!r} made {limit} submissions in the last {window_s:g} s")
        self.key, self.limit, self.window_s = key, limit, window_s
        self.retry_after = max(1, math.ceil(retry_after_s))


class RateLimiter:
    def __init__(self, limit: int, window_s: float, *, clock=time.monotonic, max_keys: int = 100_000):  # noqa: ANN001
        self.limit, self.window_s, self.clock, self.max_keys = int(limit), float(window_s), clock, max_keys
        self._hits: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def hit(self, key: str) -> None:
        """Count one submission of ``key``; RateLimited (nothing counted) past the limit."""
        if self.limit <= 0:
            return
        now = self.clock()
        with self._lock:
            hits = self._hits.setdefault(key, deque())
            while hits and hits[0] <= now - self.window_s:
                hits.popleft()
            if len(hits) >= self.limit:
                raise RateLimited(key, self.limit, self.window_s, hits[0] + self.window_s - now)
            hits.append(now)
            if len(self._hits) > self.max_keys:  # forget idle keys (bounded memory)
                for k in [k for k, d in self._hits.items() if not d or d[-1] <= now - self.window_s]:
                    del self._hits[k]
