"""A free-running robot driver's timing: its physics loop on the wall clock, its sensors' schedules, command loss.

ROS-free pieces of the plant simulator's free_running mode (what a ros2_control driver with
joint-state and force-torque broadcasters does on its own clock). All times are integer
nanoseconds; the physics advances in ticks of ``tick_ns``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COMMAND_LOSS_ACTIONS = ("hold", "zero")


def rate_period_ns(rate: float) -> int:
    """The period of a rate in Hz, in whole nanoseconds."""
    return round(1e9 / rate)


class SensorSchedule:
    """The physics ticks at which one sensor samples.

    Sample k is due at k * period plus an offset drawn uniformly from [-jitter, +jitter],
    realised at the nearest physics tick, never before tick 0 and always after the tick of
    sample k - 1. With no jitter the samples lie on the nominal grid (to tick resolution).
    """

    def __init__(self, period_ns: int, tick_ns: int, jitter_ns: int = 0, rng: np.random.Generator | None = None):
        if period_ns < tick_ns or tick_ns <= 0:
            raise ValueError(f"period {period_ns} ns must be at least one tick ({tick_ns} ns)")
        if jitter_ns < 0 or 2 * jitter_ns >= period_ns:
            raise ValueError(f"jitter {jitter_ns} ns must be in [0, period / 2) (period {period_ns} ns)")
        if jitter_ns and rng is None:
            raise ValueError("a jittered schedule needs a random generator")
        self.period_ns = period_ns
        self.tick_ns = tick_ns
        self.jitter_ns = jitter_ns
        self.rng = rng
        self.index = 0  # the sample due next
        self.next_tick = max(0, self._tick_of(0))

    def _tick_of(self, index: int) -> int:
        offset = round(float(self.rng.uniform(-self.jitter_ns, self.jitter_ns))) if self.jitter_ns else 0
        instant = index * self.period_ns + offset
        return (instant + self.tick_ns // 2) // self.tick_ns  # nearest tick (floor division: also below 0)

    def due(self, tick: int) -> bool:
        """Whether a sample is taken at ``tick``; visit the ticks in increasing order, each once."""
        if tick < self.next_tick:
            return False
        self.index += 1
        self.next_tick = max(self._tick_of(self.index), tick + 1)
        return True


class PhysicsPacer:
    """Which physics ticks the wall clock has reached, with a bounded backlog.

    Tick i is due once ``i * tick_ns`` wall nanoseconds have passed since ``start``. A
    backlog of more than ``max_backlog`` ticks is not caught up: all but one of its ticks
    are skipped (the origin moves forward, so simulated time slips behind the wall clock).
    """

    def __init__(self, tick_ns: int, max_backlog: int):
        if tick_ns <= 0 or max_backlog < 1:
            raise ValueError(f"need tick_ns > 0 and max_backlog >= 1, got {tick_ns}, {max_backlog}")
        self.tick_ns = tick_ns
        self.max_backlog = max_backlog
        self.origin_ns = 0
        self.tick = 0  # the last tick reached
        self.skipped = 0  # ticks skipped in total

    def start(self, wall_ns: int) -> None:
        self.origin_ns = wall_ns
        self.tick = 0
        self.skipped = 0

    def due(self, wall_ns: int) -> tuple[int, int]:
        """(ticks to advance now, ticks skipped now); the first count is taken as done."""
        backlog = (wall_ns - self.origin_ns) // self.tick_ns - self.tick
        skipped = 0
        if backlog > self.max_backlog:
            skipped = backlog - 1
            self.origin_ns += skipped * self.tick_ns
            self.skipped += skipped
            backlog = 1
        backlog = max(backlog, 0)
        self.tick += backlog
        return backlog, skipped


@dataclass
class CommandWatchdog:
    """The torque a forward-command driver applies: the newest command, or what it does on command loss.

    Before the first command the initial torque is applied. Once ``timeout_ns`` have passed
    since the newest command the command is lost: ``hold`` keeps applying it (as a
    ros2_control forward_command_controller does), ``zero`` applies zero torque.
    """

    initial_torque: np.ndarray
    timeout_ns: int
    action: str = "hold"

    def __post_init__(self) -> None:
        if self.action not in COMMAND_LOSS_ACTIONS:
            raise ValueError(f"on command loss: one of {COMMAND_LOSS_ACTIONS}, got {self.action!r}")
        self.initial_torque = np.asarray(self.initial_torque, dtype=float).copy()
        self.command: np.ndarray | None = None
        self.received_ns: int | None = None
        self.lost = False
        self.loss_events = 0

    def receive(self, torque: np.ndarray, wall_ns: int) -> int | None:
        """Take a command; if it ends a command loss, the nanoseconds since the previous command."""
        gap = None
        if self.lost:
            self.lost = False
            gap = wall_ns - self.received_ns
        self.command = np.asarray(torque, dtype=float).copy()
        self.received_ns = wall_ns
        return gap

    def loss_ns(self) -> int | None:
        """When the newest command will count as lost (None: none yet, or lost already)."""
        if self.command is None or self.lost:
            return None
        return self.received_ns + self.timeout_ns

    def torque(self, wall_ns: int) -> tuple[np.ndarray, bool]:
        """(the torque to apply now, whether the command was lost just now)."""
        if self.command is None:
            return self.initial_torque, False
        became_lost = False
        if not self.lost and wall_ns - self.received_ns > self.timeout_ns:
            self.lost = became_lost = True
            self.loss_events += 1
        if self.lost and self.action == "zero":
            return np.zeros_like(self.command), became_lost
        return self.command, became_lost
