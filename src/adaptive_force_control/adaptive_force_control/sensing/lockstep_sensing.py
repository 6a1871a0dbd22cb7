"""What the controller computes at each sample of a lockstep loop whose sensors go through the chain.

The rule of the simulator's lockstep mode, which the in-process runner follows too so that
both give the same run: at sample k the joint state and the wrench that arrive now are
published (one delay for both streams, so they carry the same stamp: the sampling time
k - delay). The controller computes only a state whose wrench of the same stamp has come
(its pairing, with wrench_skew below T as in lockstep); when either message is missing
(the first ``delay`` samples, or a dropped one) no command answers sample k, and the
simulator holds the torque it applies for one more sample without waiting. The motion
starts at the stamp of the first joint state that arrives (as the trajectory node starts
it); (18), (23)-(24) integrate over the stamps' interval since the previous computed
sample, clipped to ``max_interval`` (as the controller node's pairing does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.rigid_plant import PlantMeasurement
from adaptive_force_control.sensing.sensor_chain import SensorChain
from adaptive_force_control.sensing.sensor_frames import contact_force_from_sensor, sensor_reading
from adaptive_force_control.trajectories.reference_trajectory import NS


@dataclass(slots=True)
class SensedSample:
    """One sample the controller computes: its measurement, when, and over which interval."""

    stamp_ns: int  # sampling time of the measurement
    time: float  # the same, in s (the plant's time at sampling)
    reference_time: float  # time since the motion's start, at which the reference is sampled
    measurement: Measurement  # what the controller receives (contact force in the task frame)
    interval: float | None  # s since the previous computed sample (clipped); None: nominal T
    truth: PlantMeasurement  # the plant at the sampling time


class LockstepSensing:
    """The chain between the plant's samples and the controller, sample by sample (in-process)."""

    def __init__(
        self,
        chain: SensorChain,
        model: RobotModel,
        sample_time: float,
        mounting_angle: float,
        controller_mounting_angle: float,
        max_interval: float,
    ):
        self.chain = chain
        self.model = model
        self.period_ns = round(sample_time * NS)
        self.mounting_angle = mounting_angle
        self.controller_mounting_angle = controller_mounting_angle
        self.max_interval = max_interval
        self.sample = 0
        self.start: float | None = None  # plant time of the first joint state that arrived
        self.last_computed_ns: int | None = None

    def tare_wrench(self, measured: PlantMeasurement) -> str:
        """Tare the force sensor at the plant's present load (see SensorChain.tare_wrench)."""
        return self.chain.tare_wrench(self.true_reading(measured))

    def true_reading(self, measured: PlantMeasurement) -> np.ndarray:
        return sensor_reading(self.model, measured.position, measured.contact_force, self.mounting_angle)

    def receive(self, measured: PlantMeasurement) -> SensedSample | None:
        """Pass the plant's sample through the chain: what the controller computes now, or None."""
        stamp_ns = self.sample * self.period_ns
        self.sample += 1
        if not self.chain.enabled:
            measurement = Measurement(measured.position, measured.velocity, measured.contact_force)
            return SensedSample(stamp_ns, measured.time, measured.time, measurement, None, measured)
        state = self.chain.sample_state(stamp_ns, measured.position, measured.velocity, measured)
        wrench = self.chain.sample_wrench(stamp_ns, self.true_reading(measured))
        if state is not None and self.start is None:
            self.start = state[3].time
        if state is None or wrench is None:
            return None
        stamp, position, velocity, truth = state
        force = contact_force_from_sensor(self.model, position, wrench[1], self.controller_mounting_angle)
        interval = None
        if self.last_computed_ns is not None:
            interval = min((stamp - self.last_computed_ns) / NS, self.max_interval)
        self.last_computed_ns = stamp
        return SensedSample(
            stamp, truth.time, truth.time - self.start, Measurement(position, velocity, force), interval, truth
        )
