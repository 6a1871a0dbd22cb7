"""In-process experiment: the lockstep graph's cores in one loop, no ROS (``lockstep_graph``).

Sample order (the same as the ROS graph in lockstep): at t_k the plant reports q, dq/dt
and the contact force under the torque still held from the previous sample, the
controller computes the torque from them and the reference at t_k, and the plant holds
that torque until t_{k+1}. Every input goes through the controller's ``ControlLoop``
(validation, the timing rule, watchdogs, the supervisor), as in the controller node.

With the plant's sensor chain on (``sensing.*``), the controller sees what the lockstep
simulator publishes: corrupted, delayed or missing measurements; a sample with nothing to
compute holds the torque, and only computed samples are rows. The plant's true values at
those rows are in ``RunResult.truth``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adaptive_force_control.configuration.controller_builders import build_control_loop
from adaptive_force_control.configuration.scenario import Scenario
from adaptive_force_control.configuration.simulator_builders import SimulatedRobot, build_sampled_simulator
from adaptive_force_control.configuration.trajectory_builders import build_reference_publisher
from adaptive_force_control.control.loop_outputs import run_series
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.plants.plant_interface import PlantFaultError
from adaptive_force_control.runners.lockstep_graph import LockstepGraph, NoCommandError, SimulatorOutputs
from adaptive_force_control.simulation.sensors import true_motion
from adaptive_force_control.trajectories.reference_trajectory import NS


@dataclass
class RunResult:
    """Time series of one run (one row per sample) and how it ended."""

    scenario: str
    series: dict[str, np.ndarray]
    termination: str = "completed"
    message: str = ""
    fault_time: float | None = None
    reversals: list[float] = field(default_factory=list)
    #: with sensing on: the plant's true normal_force, force_error and motion_error at each row
    truth: dict[str, np.ndarray] = field(default_factory=dict)
    #: what became of the inputs in the controller's loop (its timing rule's counts, rejected by kind)
    #: and its supervisor's safe-state entries by fault kind
    inputs: dict[str, int] = field(default_factory=dict)
    rejected: dict[str, dict[str, int]] = field(default_factory=dict)
    safe_state_entries: dict[str, int] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return self.series["time"]


ProgressCallback = Callable[[float, float], None]


def stderr_progress(label: str) -> ProgressCallback:
    """A progress callback printing simulated time every 10 % of the run."""
    state = {"next": 0.0}

    def report(t: float, duration: float) -> None:
        if t + 1e-12 >= state["next"] or t >= duration:
            print(f"[{label}] t = {t:6.2f} / {duration:.2f} s", file=sys.stderr, flush=True)
            state["next"] += 0.1 * duration

    return report


def build_graph(scenario: Scenario) -> tuple[LockstepGraph, SimulatedRobot]:
    """The scenario's nodes' cores: the lockstep simulator (stopping at the duration), the trajectory's
    horizons and the controller's loop, each built from its own section; and the simulated robot."""
    plant = {**scenario.plant, "stop_time": scenario.duration}
    simulator, robot = build_sampled_simulator(plant, mode="lockstep")
    if plant["sensing.tare_at_start"]:
        simulator.sensors.tare()
    outputs = SimulatorOutputs(tuple(plant["joints"]), plant["sensor.frame_id"])
    references = build_reference_publisher(scenario.trajectory)
    return LockstepGraph(simulator, outputs, references, build_control_loop(scenario.controller)), robot


def run(scenario: Scenario, progress: ProgressCallback | None = None, diagnostics: bool = True) -> RunResult:
    """Simulate the scenario; a plant fault ends the run early and is recorded, not raised.

    ``diagnostics`` false leaves out the series no metric needs (q_sigma_min, which costs an
    evaluation of M(r) and Q (27) at every sample), as a sweep does.
    """
    graph, robot = build_graph(scenario)
    loop, simulator = graph.loop, graph.simulator
    rows: dict[str, list[Any]] = {"time": [], "q": [], "qd": [], "signals": [], "estimates": []}
    truth: dict[str, list] = {"normal_force": [], "force_error": [], "motion_error": []}
    sensing = simulator.sensors.chain.enabled
    model, surface = robot.model, robot.surface  # the plant's: the truth is the simulated robot's
    termination, message, fault_time = "completed", "", None
    try:
        step = graph.start()
        while step.fault is None and not step.finished:
            answer = graph.answer()
            if answer.step is not None:
                if answer.output is None:  # in one process the law's failure ends the run
                    raise SingularJacobianError(loop.supervisor.fault)
                rows["time"].append(answer.stamp_ns / NS)
                rows["q"].append(answer.measurement.position)
                rows["qd"].append(answer.measurement.velocity)
                rows["signals"].append(loop.signals(answer, diagnostics))
                rows["estimates"].append(loop.estimates(answer))
                if sensing:
                    sampled, reference = answer.received, answer.step.reference
                    truth["normal_force"].append(sampled.normal_force)
                    truth["force_error"].append(sampled.normal_force - reference.normal_force)
                    truth["motion_error"].append(true_motion(model, surface, sampled) - reference.motion)
                if progress is not None:
                    progress(simulator.time, scenario.duration)
            step = graph.command(answer.torque)
        if step.fault is not None:
            raise step.fault
    except (PlantFaultError, SingularJacobianError, NoCommandError) as fault:
        termination = type(fault).__name__
        message = str(fault)
        fault_time = getattr(fault, "time", rows["time"][-1] if rows["time"] else 0.0)
    series = run_series(
        rows["time"],
        rows["q"],
        rows["qd"],
        loop.signal_names,
        rows["signals"],
        loop.estimate_names,
        rows["estimates"],
        diagnostics,
    )
    true_series = {name: np.array(values, dtype=float) for name, values in truth.items() if values}
    return RunResult(
        scenario.name,
        series,
        termination,
        message,
        fault_time,
        list(simulator.plant.reversals),
        true_series,
        inputs=dict(vars(loop.pairing.counts)),
        rejected={topic: dict(kinds) for topic, kinds in loop.rejected.items()},
        safe_state_entries=dict(loop.supervisor.counts.entries),
    )


def _run_quietly_or_not(scenario: Scenario, quiet: bool) -> RunResult:
    return run(scenario, progress=None if quiet else stderr_progress(scenario.name))


def run_many(scenarios: list[Scenario], quiet: bool = False) -> list[RunResult]:
    """Run several scenarios, in parallel processes when there is more than one core."""
    workers = min(len(scenarios), os.cpu_count() or 1)
    if workers <= 1:
        return [_run_quietly_or_not(scenario, quiet) for scenario in scenarios]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_run_quietly_or_not, scenarios, [quiet] * len(scenarios)))
