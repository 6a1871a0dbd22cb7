"""A progress bar on stderr: cells done of the total, elapsed time and an estimate of the time left.

On a terminal it redraws one line with a carriage return; otherwise (a log, a pipe) it prints
a line each time another ``line_step`` of the cells is done, and one at the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

BAR_WIDTH = 24


def clock(seconds: float) -> str:
    """Seconds as m:ss (h:mm:ss past an hour)."""
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class ProgressBar:
    """Counts cells as they finish; ``advance`` after each batch, ``close`` at the end."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None, line_step: float = 0.05) -> None:
        self.label, self.total, self.done = label, total, 0
        self._stream = stream or sys.stderr
        self._tty = self._stream.isatty()
        self._line_step = line_step
        self._next_line = 0.0
        self._start = time.monotonic()

    def line(self) -> str:
        elapsed = time.monotonic() - self._start
        fraction = self.done / self.total if self.total else 1.0
        eta = clock(elapsed / self.done * (self.total - self.done)) if self.done else "?"
        filled = round(BAR_WIDTH * fraction)
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        return (
            f"{self.label} [{bar}] {self.done}/{self.total} cells {100 * fraction:3.0f}% "
            f"elapsed {clock(elapsed)} eta {eta}"
        )

    def advance(self, cells: int) -> None:
        self.done += cells
        if self._tty:
            self._stream.write("\r" + self.line())
            self._stream.flush()
        elif self.done >= self._next_line * self.total or self.done == self.total:
            print(self.line(), file=self._stream, flush=True)
            while self._next_line * self.total <= self.done and self._next_line <= 1.0:
                self._next_line += self._line_step

    def close(self) -> None:
        """End the bar's line on a terminal; in a log, print the final count if it was not printed."""
        if self._tty:
            self._stream.write("\r" + self.line() + "\n")
            self._stream.flush()
        elif self.done < self.total:
            print(self.line(), file=self._stream, flush=True)


class SilentProgress:
    """A progress bar that shows nothing (``--quiet``)."""

    def __init__(self, label: str, total: int) -> None:
        self.label, self.total = label, total

    def advance(self, cells: int) -> None:
        """Nothing to show."""

    def close(self) -> None:
        """Nothing to end."""
