"""When a player publishes what: bag time to steady wall time, pauses, and /clock ticks (no ROS import)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from typing import NamedTuple

from adaptive_force_control_ros.bags.bag_reading import BagMessage


class ClockTick(NamedTuple):
    """A /clock message the player publishes: the bag time (ns) it says."""

    time_ns: int


PlaybackEvent = BagMessage | ClockTick


def event_time_ns(event: PlaybackEvent) -> int:
    return event.time_ns if isinstance(event, ClockTick) else event.log_time_ns


def with_clock_ticks(messages: Iterable[BagMessage], period_ns: int) -> Iterator[PlaybackEvent]:
    """The messages, each preceded by a ClockTick of its log time where that time advanced,
    and a ClockTick every ``period_ns`` of bag time during gaps between messages."""
    last: int | None = None
    for message in messages:
        if last is not None:
            tick = last + period_ns
            while tick < message.log_time_ns:
                yield ClockTick(tick)
                last = tick
                tick += period_ns
        if last is None or message.log_time_ns > last:
            yield ClockTick(message.log_time_ns)
            last = message.log_time_ns
        yield message


class PlaybackClock:
    """Bag time on the steady clock: bag time t is due at wall start + (t - t0) / rate + time paused.

    ``rate`` math.inf plays as fast as possible (everything is due at once). A pause stops
    the playback clock; after it, pacing continues where it stopped (nothing is caught up).
    Wall times are seconds of a monotonic clock, passed in by the caller.
    """

    def __init__(self, rate: float, paused: bool = False):
        if not rate > 0:
            raise ValueError(f"rate must be > 0 (math.inf: as fast as possible), got {rate}")
        self.rate = rate
        self._origin_wall: float | None = None
        self._origin_bag_ns = 0
        self._paused_since: float | None = -math.inf if paused else None
        self.paused_seconds = 0.0

    @property
    def paced(self) -> bool:
        return not math.isinf(self.rate)

    @property
    def paused(self) -> bool:
        return self._paused_since is not None

    def start(self, bag_ns: int, now: float) -> None:
        """Bag time ``bag_ns`` is due at ``now`` (also to restart a loop)."""
        self._origin_wall, self._origin_bag_ns = now, bag_ns
        if self._paused_since is not None:
            self._paused_since = now

    def due(self, bag_ns: int) -> float:
        """The wall time at which bag time ``bag_ns`` is due (-inf unpaced, inf while paused or not started)."""
        if self._origin_wall is None or self._paused_since is not None:
            return math.inf
        if not self.paced:
            return -math.inf
        return self._origin_wall + (bag_ns - self._origin_bag_ns) * 1e-9 / self.rate

    def pause(self, now: float) -> bool:
        """Stop the playback clock; False if it was already paused."""
        if self._paused_since is not None:
            return False
        self._paused_since = now
        return True

    def resume(self, now: float) -> bool:
        """Let the playback clock run on from where it stopped; False if it was not paused."""
        if self._paused_since is None:
            return False
        if self._origin_wall is not None:
            stopped = now - self._paused_since
            self._origin_wall += stopped
            self.paused_seconds += stopped
        self._paused_since = None
        return True


class LatenessStats:
    """How late messages went out behind their schedule: a histogram of 10 µs bins up to 0.1 s, and the max."""

    BIN_S = 1e-5
    BINS = 10_000

    def __init__(self) -> None:
        self._counts = [0] * (self.BINS + 1)
        self.count = 0
        self.max_s = 0.0

    def add(self, lateness_s: float) -> None:
        self._counts[min(self.BINS, max(0, int(lateness_s / self.BIN_S)))] += 1
        self.count += 1
        self.max_s = max(self.max_s, lateness_s)

    def quantile(self, q: float) -> float:
        """The upper edge of the bin holding quantile ``q`` (the max if beyond the histogram)."""
        wanted = q * self.count
        seen = 0
        for index, count in enumerate(self._counts):
            seen += count
            if seen >= wanted and count:
                return self.max_s if index == self.BINS else min(self.max_s, (index + 1) * self.BIN_S)
        return self.max_s
