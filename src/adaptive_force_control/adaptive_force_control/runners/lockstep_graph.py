"""The lockstep graph in one process: the nodes' cores passing values where the nodes pass messages.

The plant simulator's core (``SampledSimulator``, lockstep) publishes each sample's joint
state and wrench through the sensor chain; the trajectory node's core
(``ReferencePublisher``) sees each joint state's stamp and hands out a new horizon when one is
due; the controller's ``ControlLoop`` takes them in the order the controller node takes its
waiting inputs (reference, wrench, joint state), is watched for stale inputs, and computes.
Its command answers the sample, as the command message does in the graph. So the in-process
run is the lockstep graph's run by construction: the same validation, timing rule,
watchdogs, supervisor and law, on the same values, minus DDS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control.control.control_loop import ControlLoop, LoopAnswer
from adaptive_force_control.control.loop_inputs import JointStateInput, WrenchInput
from adaptive_force_control.simulation.sampled_simulator import SampledSimulator, SimulatorStep
from adaptive_force_control.simulation.sensors import SensorSample
from adaptive_force_control.trajectories.reference_publisher import ReferencePublisher


class NoCommandError(RuntimeError):
    """A sample the controller's loop does not answer: in the graph the simulator would wait for it forever."""

    def __init__(self, time: float, message: str):
        super().__init__(message)
        self.time = time


@dataclass(frozen=True)
class SimulatorOutputs:
    """How the simulator node fills its messages: the joint names of a state, the wrench's frame."""

    joints: tuple[str, ...]
    sensor_frame: str


def joint_state_input(sample: SensorSample, joints: tuple[str, ...]) -> JointStateInput:
    """The joint-state message of a sample, as a value."""
    state = sample.state
    return JointStateInput(state.stamp_ns, joints, state.position, state.velocity)


def wrench_input(sample: SensorSample, frame: str) -> WrenchInput:
    """The wrench message of a sample, as a value: the sensor's force (padded to x, y, z), no moment."""
    force = sample.wrench.force
    return WrenchInput(sample.wrench.stamp_ns, frame, (*force.tolist(), *[0.0] * (3 - len(force))), (0.0, 0.0, 0.0))


class LockstepGraph:
    """The simulator, the reference's horizons and the controller's loop, one sample per command."""

    def __init__(
        self,
        simulator: SampledSimulator,
        outputs: SimulatorOutputs,
        references: ReferencePublisher,
        loop: ControlLoop,
    ):
        if not simulator.lockstep:
            raise ValueError("the in-process graph runs the simulator in lockstep")
        self.simulator = simulator
        self.outputs = outputs
        self.references = references
        self.loop = loop
        self._step: SimulatorStep | None = None

    def start(self) -> SimulatorStep:
        """Sample 0 (and any samples no command can answer after it)."""
        self._step = self.simulator.start()
        return self._step

    def answer(self) -> LoopAnswer:
        """Deliver what the simulator published last and let the loop answer the sample it awaits;
        NoCommandError if the loop does not."""
        step = self._step
        now_ns = self.simulator.sample * self.simulator.period_ns
        for sample in step.published:
            self.deliver(sample, now_ns)
        watched = self.loop.watch(now_ns)
        answer = self.loop.compute(lambda: now_ns)
        if answer is None and watched is not None:
            answer = LoopAnswer(watched.torque, now_ns)
        if answer is None:
            missing = "; ".join(self.loop.pairing.missing_inputs()) or "its inputs were refused"
            raise NoCommandError(
                self.simulator.time,
                f"t = {self.simulator.time:.4f} s: the controller does not answer the sample ({missing}; "
                f"rejected so far: {self.loop.rejected or 'none'})",
            )
        return answer

    def command(self, torque: np.ndarray) -> SimulatorStep:
        """The command answers the awaiting sample: the simulator holds it and publishes the next."""
        self._step = self.simulator.command(torque, self.simulator.sample * self.simulator.period_ns)
        return self._step

    def deliver(self, sample: SensorSample, now_ns: int) -> None:
        """One published sample's messages, as the graph delivers them to the trajectory node and the controller."""
        loop = self.loop
        if sample.state is not None:
            self.references.observe(sample.state.stamp_ns)
            if self.references.due():
                horizon = self.references.next_horizon()
                loop.accept_reference(lambda: horizon, now_ns)
        if sample.wrench is not None:
            loop.accept_wrench(wrench_input(sample, self.outputs.sensor_frame), now_ns)
        if sample.state is not None:
            loop.accept_state(joint_state_input(sample, self.outputs.joints), now_ns, sample.state.sampled)
