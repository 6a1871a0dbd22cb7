"""The plant simulator on its sample grid, ROS-free: lockstep (one sample per command) or real time.

Lockstep: sample k is published, then the simulator waits for the one command that answers
it, holds that torque for one sample and publishes sample k + 1. A sample whose joint state
or wrench does not arrive (the first ``sensing.delay`` samples, a dropped message) cannot be
answered: the torque is held over it too and the next sample is published without waiting.
This is the order of the in-process runner as well, which drives this same object.

Real time: until the first command the brakes hold the robot at t = 0 (sample 0 is offered
again while they are on); from then on each tick of the wall clock advances one sample with
the newest command (zero-order hold), and, like a driver's safety controller, a command older
than the command timeout is lost (zero torque, or held: ``CommandWatchdog``).

Every call returns what to publish and what happened (``SimulatorStep``); the node publishes,
logs and ends the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.plants.plant_interface import PlantFaultError
from adaptive_force_control.simulation.driver_timing import CommandWatchdog
from adaptive_force_control.simulation.sensors import SensorSample, SimulatedSensors


@dataclass
class SimulatorStep:
    """The samples to publish now, in order, and what else happened in this call."""

    published: list[SensorSample] = field(default_factory=list)
    released: bool = False  # the brakes came off (real time)
    command_lost: bool = False  # the command timed out at this tick (real time)
    resumed_after_ns: int | None = None  # a command ended a command loss of this long
    finished: bool = False  # the stop sample was reached
    fault: PlantFaultError | SingularJacobianError | None = None  # the plant ended the run


class SampledSimulator:
    """The plant, its sensors and the sample clock, in lockstep or real-time mode."""

    def __init__(
        self,
        plant,
        sensors: SimulatedSensors,
        period_ns: int,
        lockstep: bool,
        stop_sample: int | None = None,
        command_timeout_ns: int = 0,
        on_command_loss: str = "zero",
    ):
        self.plant = plant
        self.sensors = sensors
        self.period_ns = period_ns
        self.lockstep = lockstep
        self.stop_sample = stop_sample
        self.watchdog = CommandWatchdog(plant.torque, command_timeout_ns, on_command_loss)
        self.sample = 0  # the sample published last
        self.awaiting_command = False  # lockstep: the current sample is complete and not yet answered
        self.braked = not lockstep  # real time: held until the first command
        self.started = False

    @property
    def time(self) -> float:
        """The current sample's time (s)."""
        return self.sample * self.period_ns * 1e-9

    def start(self) -> SimulatorStep:
        """Publish sample 0; if it cannot be answered, go on at once (lockstep: hold the initial
        torque over it; real time: release the brakes)."""
        self.started = True
        step = SimulatorStep([self._publish()])
        if not step.published[0].complete:
            if self.lockstep:
                self._advance(self.plant.torque, step)
            else:
                self._release(step)
        return step

    def repeat(self) -> SensorSample:
        """The current sample once more (real time, brakes on: for a node that started late); it
        passes through the sensor chain again, like a new reading of the robot at rest."""
        return self.sensors.sample(self.sample * self.period_ns)

    def command(self, torque: np.ndarray, wall_ns: int) -> SimulatorStep:
        """A valid command arrived (wall clock ``wall_ns``): lockstep, it answers the awaiting sample;
        real time, it is held from the next tick on (the first one releases the brakes)."""
        step = SimulatorStep(resumed_after_ns=self.watchdog.receive(torque, wall_ns))
        if self.braked:
            self._release(step)
            self._advance(torque, step)
        elif self.lockstep and self.awaiting_command:
            self.awaiting_command = False
            self._advance(torque, step)
        return step

    def tick(self, wall_ns: int) -> SimulatorStep:
        """Real time: one sample of the wall clock with the watchdog's torque."""
        torque, lost = self.watchdog.torque(wall_ns)
        step = SimulatorStep(command_lost=lost)
        self._advance(torque, step)
        return step

    def _release(self, step: SimulatorStep) -> None:
        self.braked = False
        self.awaiting_command = False
        step.released = True

    def _advance(self, torque: np.ndarray, step: SimulatorStep) -> None:
        """Hold ``torque`` for a sample and publish the next; in lockstep go on holding it over the
        samples no command can answer."""
        while True:
            if self.stop_sample is not None and self.sample >= self.stop_sample:
                step.finished = True
                return
            try:
                self.plant.step(torque)
            except (PlantFaultError, SingularJacobianError) as fault:
                step.fault = fault
                return
            self.sample += 1
            sample = self._publish()
            step.published.append(sample)
            if sample.complete or not self.lockstep:
                return

    def _publish(self) -> SensorSample:
        sample = self.sensors.sample(self.sample * self.period_ns)
        self.awaiting_command = sample.complete
        return sample
