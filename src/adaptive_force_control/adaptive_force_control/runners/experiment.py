"""In-process experiment: the plant, the trajectory and the controller in one loop.

Sample order (the same as the ROS graph in lockstep): at t_k the plant reports q, dq/dt
and the contact force under the torque still held from the previous sample, the
controller computes the torque from them and the reference at t_k, and the plant holds
that torque until t_{k+1}.

With the plant's sensor chain on (``sensing.*``), the controller sees what the lockstep
simulator would publish (lockstep_sensing): corrupted, delayed or missing measurements; a
sample with nothing to compute holds the torque, and only computed samples are rows. The
plant's true values at those rows are in ``RunResult.truth``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from adaptive_force_control.configuration.controller_builders import build_supervised_controller
from adaptive_force_control.configuration.plant_builders import build_plant, build_sensing
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import Scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.loop_outputs import DIAGNOSTIC_SERIES, RUN_SERIES
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.plants.rigid_plant import PlantFaultError
from adaptive_force_control.sensing.lockstep_sensing import LockstepSensing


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


def run(scenario: Scenario, progress: ProgressCallback | None = None, diagnostics: bool = True) -> RunResult:
    """Simulate the scenario; a plant fault ends the run early and is recorded, not raised.

    ``diagnostics`` false leaves out the series no metric needs (q_sigma_min, which costs an
    evaluation of M(r) and Q (27) at every sample), as a sweep does.
    """
    model = build_model(scenario.plant)  # the true robot (with the plant's payload, if any)
    surface = build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller_model = build_model(scenario.controller)  # what the controller knows of it
    supervised = build_supervised_controller(scenario.controller, controller_model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    sensing = LockstepSensing(
        build_sensing(scenario.plant, model, surface),
        model,
        scenario.sample_time,
        scenario.plant["sensor.mounting_angle"],
        scenario.controller["sensor.mounting_angle"],
        scenario.controller["max_sample_interval"],
    )
    if scenario.plant["sensing.tare_at_start"]:
        sensing.tare_wrench(plant.measure())
    truth: dict[str, list] = {"normal_force": [], "force_error": [], "motion_error": []}
    steps = round(scenario.duration / scenario.sample_time)
    rows: dict[str, list] = {name: [] for name in RUN_SERIES if diagnostics or name not in DIAGNOSTIC_SERIES}
    termination, message, fault_time = "completed", "", None
    for k in range(steps + 1):
        try:
            measured = plant.measure()
            sensed = sensing.receive(measured)
            if sensed is None:  # no command answers this sample: the plant holds its torque
                if k < steps:
                    plant.step(plant.torque)
                continue
            reference = trajectory.at(sensed.reference_time)
            stepped = supervised.step(sensed.measurement, reference, sensed.interval)
            if stepped.output is None:  # in one process the law's failure ends the run
                raise SingularJacobianError(supervised.supervisor.fault)
            signals, command, reference = stepped.output.signals, stepped.command, stepped.reference
            row = {
                "time": sensed.time,
                "q": sensed.measurement.position,
                "qd": sensed.measurement.velocity,
                "torque": command.torque,
                "motion": signals.motion,
                "motion_velocity": signals.motion_velocity,
                "motion_reference": reference.motion,
                "motion_velocity_reference": reference.motion_velocity,
                "normal_force": signals.normal_force,
                "normal_force_reference": reference.normal_force,
                "contact_force": sensed.measurement.contact_force,
                "motion_error": signals.motion_error,
                "force_error": signals.force_error,
                "sliding_vector": signals.sliding_vector,
                "parameter_estimate": signals.parameter_estimate,
                "friction_estimate": signals.friction_estimate,
            }
            if diagnostics:
                row["q_sigma_min"] = signals.q_sigma_min
            for name, value in row.items():
                rows[name].append(value)
            if sensing.chain.enabled:
                true_motion = surface.task_coordinates(model.forward_kinematics(sensed.truth.position))
                truth["normal_force"].append(sensed.truth.normal_force)
                truth["force_error"].append(sensed.truth.normal_force - reference.normal_force)
                truth["motion_error"].append(true_motion[surface.constraint_count :] - reference.motion)
            if progress is not None:
                progress(measured.time, scenario.duration)
            if k < steps:
                plant.step(command.torque)
        except (PlantFaultError, SingularJacobianError) as fault:
            termination = type(fault).__name__
            message = str(fault)
            fault_time = getattr(fault, "time", rows["time"][-1] if rows["time"] else 0.0)
            break
    series = {name: np.array(values, dtype=float) for name, values in rows.items()}
    true_series = {name: np.array(values, dtype=float) for name, values in truth.items() if values}
    return RunResult(scenario.name, series, termination, message, fault_time, list(plant.reversals), true_series)


def _run_quietly_or_not(scenario: Scenario, quiet: bool) -> RunResult:
    return run(scenario, progress=None if quiet else stderr_progress(scenario.name))


def run_many(scenarios: list[Scenario], quiet: bool = False) -> list[RunResult]:
    """Run several scenarios, in parallel processes when there is more than one core."""
    workers = min(len(scenarios), os.cpu_count() or 1)
    if workers <= 1:
        return [_run_quietly_or_not(scenario, quiet) for scenario in scenarios]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_run_quietly_or_not, scenarios, [quiet] * len(scenarios)))
