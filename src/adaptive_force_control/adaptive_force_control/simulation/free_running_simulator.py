"""The plant simulator as a free-running robot driver, ROS-free: its physics on the wall clock.

What a ros2_control driver with joint-state and force-torque broadcasters does on its own
clock. The physics advances on a grid of ticks that follows the wall clock (``PhysicsPacer``:
a backlog too long is skipped, not caught up). The plant is integrated up to each tick at
which a sensor samples (``SensorSchedule``, each sensor at its own rate, optionally
jittered), in stretches of constant torque: a command takes effect at the first plant sample
(COMMAND_GRID to a tick) at or after its arrival, never earlier, and a command loss when its
timeout runs out (``CommandWatchdog``). The samples due at a tick are stamped with its time:
``epoch_ns`` (system time at the start, or 0 for sim time) plus the physics time.

The torque up to the tick after the one reached is known when a tick is handled (a command
arriving later acts from there on), so that tick's sample is computed ahead and handed out
when it is due: a sample is published at its tick rather than a period later.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.plants.plant_interface import PlantFaultError
from adaptive_force_control.simulation.driver_timing import CommandWatchdog, PhysicsPacer, SensorSchedule
from adaptive_force_control.simulation.sensors import SensorSample, SimulatedSensors

#: plant samples per physics tick; a command takes effect at the first one after its arrival
COMMAND_GRID = 10
#: a backlog of physics steps longer than this (s) is skipped, not caught up
MAX_CATCH_UP = 0.05


@dataclass(frozen=True, slots=True)
class TickSample:
    """The sensors due at one physics tick and what they read (a due reading may still be late or lost)."""

    tick: int
    state_due: bool
    wrench_due: bool
    sample: SensorSample


@dataclass
class FreeRunningStep:
    """What one call handed out and what happened in it."""

    published: list[TickSample] = field(default_factory=list)
    advanced: int = 0  # physics ticks the wall clock advanced by
    skipped: int = 0  # physics ticks skipped (simulated time slips behind the wall clock)
    losses: list[np.ndarray] = field(default_factory=list)  # the torque applied at each command loss
    resumed_after_ns: list[int] = field(default_factory=list)  # each command that ended a loss: its gap
    finished: bool = False  # the stop tick was reached and every sample up to it handed out
    fault: PlantFaultError | SingularJacobianError | None = None


class FreeRunningSimulator:
    """The plant (its sample time one COMMAND_GRID-th of a tick), its sensors and their schedules."""

    def __init__(
        self,
        plant,
        sensors: SimulatedSensors,
        tick_ns: int,
        state_schedule: SensorSchedule,
        wrench_schedule: SensorSchedule,
        command_timeout_ns: int,
        on_command_loss: str,
        stop_tick: int | None = None,
    ):
        self.plant = plant
        self.sensors = sensors
        self.tick_ns = tick_ns
        self.state_schedule = state_schedule
        self.wrench_schedule = wrench_schedule
        self.pacer = PhysicsPacer(tick_ns, max(1, math.ceil(MAX_CATCH_UP * 1e9 / tick_ns)))
        self.watchdog = CommandWatchdog(plant.torque, command_timeout_ns, on_command_loss)
        self.stop_tick = stop_tick
        self.epoch_ns = 0
        self.pending_commands: deque[tuple[int, np.ndarray]] = deque()  # (arrival wall ns, torque)
        self.held: deque[TickSample] = deque()  # computed ahead of their tick
        self.integration_steps = 0

    @property
    def simulated_time(self) -> float:
        """The plant's time (s)."""
        return self.plant.samples * self.tick_ns / COMMAND_GRID * 1e-9

    def start(self, origin_wall_ns: int, epoch_ns: int) -> TickSample:
        """The wall clock's tick 0 at ``origin_wall_ns``; stamps from ``epoch_ns``: the samples of tick 0."""
        self.pacer.start(origin_wall_ns)
        self.epoch_ns = epoch_ns
        return self._take(0)

    def command(self, torque: np.ndarray, wall_ns: int) -> None:
        """A valid command that arrived at ``wall_ns``: applied from the first plant sample at or after it."""
        self.pending_commands.append((wall_ns, torque))

    def tick(self, wall_ns: int, ahead: bool = True) -> FreeRunningStep:
        """Integrate up to each sensor sample the wall clock has reached, and hand it out (in tick order).
        A call with no sample due only takes the commands that have come.

        ``ahead``: also compute the next tick's sample now (held until due). A driver hands the due
        samples out sooner with ``ahead=False`` and a second call at the same wall time: the same
        samples as one call, in the same order."""
        step = FreeRunningStep()
        step.advanced, step.skipped = self.pacer.due(wall_ns)
        reached = self.pacer.tick
        while self.held and self.held[0].tick <= reached:
            step.published.append(self.held.popleft())
        last = reached + 1 if ahead else reached
        while not self.held:
            event = min(self.state_schedule.next_tick, self.wrench_schedule.next_tick)
            if event > last or (self.stop_tick is not None and event > self.stop_tick):
                break
            if not self._advance_to(event, step):
                return step
            sample = self._take(event)
            if event <= reached:
                step.published.append(sample)
            else:
                self.held.append(sample)
        step.finished = self.stop_tick is not None and reached >= self.stop_tick and not self.held
        return step

    def _first_sample_at(self, wall_ns: int) -> int:
        """The first plant sample (COMMAND_GRID per physics tick) whose wall time is at or after ``wall_ns``."""
        return -((self.pacer.origin_ns - wall_ns) * COMMAND_GRID // self.tick_ns)

    def _advance_to(self, tick: int, step: FreeRunningStep) -> bool:
        """Step the plant to ``tick`` in stretches of constant torque; False if the plant stopped the run."""
        target = tick * COMMAND_GRID
        while self.plant.samples < target:
            start = self.plant.samples
            start_wall = self.pacer.origin_ns + start * self.tick_ns // COMMAND_GRID
            while self.pending_commands and self.pending_commands[0][0] <= start_wall:
                arrival, command = self.pending_commands.popleft()
                gap = self.watchdog.receive(command, arrival)
                if gap is not None:
                    step.resumed_after_ns.append(gap)
            torque, lost = self.watchdog.torque(start_wall)
            if lost:
                step.losses.append(torque)
            end = target
            if self.pending_commands:
                end = min(end, self._first_sample_at(self.pending_commands[0][0]))
            loss = self.watchdog.loss_ns()
            if loss is not None:
                end = min(end, self._first_sample_at(loss + 1))
            try:
                self.plant.step(torque, max(1, end - start))
            except (PlantFaultError, SingularJacobianError) as fault:
                step.fault = fault
                return False
            self.integration_steps += 1
        return True

    def _take(self, tick: int) -> TickSample:
        """What the sensors due at this physics tick (the plant's current one) read, through the chain."""
        state_due, wrench_due = self.state_schedule.due(tick), self.wrench_schedule.due(tick)
        sample = self.sensors.sample(self.epoch_ns + tick * self.tick_ns, state_due, wrench_due, wrench_first=True)
        return TickSample(tick, state_due, wrench_due, sample)
