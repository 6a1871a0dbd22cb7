"""The simulated robot's sensors: the joint states and the wrist wrench it publishes, as values.

At a sampling instant the plant is measured (under the torque still held), the wrist
sensor's reading is formed in its own frame (``sensor_frames``), and both streams go
through the sensor chain (bias, noise, delay, drops): what comes out is what a driver
publishes now, stamped with its true sampling time. The plant simulator node turns these
values into JointState and WrenchStamped messages; the in-process runner hands the same
values to the controller's loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.plant_interface import PlantMeasurement
from adaptive_force_control.sensing import sensor_frames
from adaptive_force_control.sensing.sensor_chain import SensorChain
from adaptive_force_control.sensing.sensor_frames import sensor_reading
from adaptive_force_control.surfaces.surface import ConstraintSurface


@dataclass(frozen=True, slots=True)
class JointStateReading:
    """A joint-state message: q and dq/dt in joint order, and the plant when it was sampled
    (its applied torque is the message's effort)."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray
    sampled: PlantMeasurement


@dataclass(frozen=True, slots=True)
class WrenchReading:
    """A wrench message: the force the wrist sensor reads, in its own frame (2 or 3 components)."""

    stamp_ns: int
    force: np.ndarray


@dataclass(frozen=True, slots=True)
class SensorSample:
    """What the sensors publish at one sampling instant (None: not due, late or lost), and the
    plant at that instant."""

    stamp_ns: int
    state: JointStateReading | None
    wrench: WrenchReading | None
    measured: PlantMeasurement

    @property
    def complete(self) -> bool:
        """Whether both readings of this instant came, so that a command can answer it."""
        return self.state is not None and self.wrench is not None


class SimulatedSensors:
    """The joint encoders and the wrist force sensor of a simulated plant, through its sensor chain."""

    def __init__(self, plant, model: RobotModel, chain: SensorChain, mounting_angle: float):
        self.plant = plant
        self.model = model
        self.chain = chain
        self.mounting_angle = mounting_angle
        sensor_frames.warm_up(model, mounting_angle)  # the reading's kernel loaded now, not at the first sample

    def reading_of(self, measured: PlantMeasurement) -> np.ndarray:
        """The true (noise-free) force reading of a plant measurement, in the sensor frame."""
        return sensor_reading(self.model, measured.position, measured.contact_force, self.mounting_angle)

    def sample(
        self, stamp_ns: int, state_due: bool = True, wrench_due: bool = True, wrench_first: bool = False
    ) -> SensorSample:
        """Measure the plant now and pass the due readings through the chain. ``wrench_first``: the
        order the streams are sampled in (each has its own random streams: the order only matters
        for readers of the values, never for the numbers)."""
        measured = self.plant.measure()
        state = wrench = None
        if wrench_first and wrench_due:
            wrench = self._wrench(stamp_ns, measured)
        if state_due:
            arrived = self.chain.sample_state(stamp_ns, measured.position, measured.velocity, measured)
            if arrived is not None:
                state = JointStateReading(*arrived)
        if wrench_due and not wrench_first:
            wrench = self._wrench(stamp_ns, measured)
        return SensorSample(stamp_ns, state, wrench, measured)

    def _wrench(self, stamp_ns: int, measured: PlantMeasurement) -> WrenchReading | None:
        arrived = self.chain.sample_wrench(stamp_ns, self.reading_of(measured))
        return None if arrived is None else WrenchReading(*arrived)

    def tare(self) -> str:
        """Tare the force sensor at the plant's present load; a sentence saying when and how clean."""
        measured = self.plant.measure()
        return f"t = {measured.time:.4f} s: {self.chain.tare_wrench(self.reading_of(measured))}"


def true_motion(model: RobotModel, surface: ConstraintSurface, measured: PlantMeasurement) -> np.ndarray:
    """The plant's true motion coordinates r_p at a measurement."""
    return surface.task_coordinates(model.forward_kinematics(measured.position))[surface.constraint_count :]


def true_task_values(model: RobotModel, surface: ConstraintSurface, measured: PlantMeasurement) -> list[float]:
    """The plant's true r_p, lambda and applied torque at a measurement (a simulator's ground truth)."""
    return [*true_motion(model, surface, measured), *measured.normal_force, *measured.applied_torque]
