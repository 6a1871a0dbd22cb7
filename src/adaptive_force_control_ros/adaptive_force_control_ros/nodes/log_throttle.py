"""At most one log line every so many wall seconds about the same trouble (the counts are on /diagnostics)."""

from __future__ import annotations

import math
import time


class LogThrottle:
    """Lets a log line through when ``period`` wall seconds have passed since the last one it let through."""

    def __init__(self, period: float):
        self.period = period
        self.last = -math.inf

    def allow(self) -> bool:
        """Whether a line may go out now (if so, it counts as the last one)."""
        now = time.monotonic()
        if now - self.last < self.period:
            return False
        self.last = now
        return True

    def reset(self) -> None:
        """The next line goes out whenever it comes (e.g. after a change worth saying at once)."""
        self.last = -math.inf
