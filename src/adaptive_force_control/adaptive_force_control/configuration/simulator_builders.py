"""The plant simulator a plant section describes: on its sample grid (lockstep, real time) or as a
free-running driver, with the plant's sensors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from adaptive_force_control.configuration.plant_builders import build_plant, build_sensing
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.simulation.driver_timing import SensorSchedule, rate_period_ns
from adaptive_force_control.simulation.free_running_simulator import COMMAND_GRID, FreeRunningSimulator
from adaptive_force_control.simulation.sampled_simulator import SampledSimulator
from adaptive_force_control.simulation.sensors import SimulatedSensors
from adaptive_force_control.surfaces.surface import ConstraintSurface


@dataclass(frozen=True)
class SimulatedRobot:
    """The true robot model and surface of a plant section, and the plant with its sensors on them."""

    model: RobotModel
    surface: ConstraintSurface
    plant: Any
    sensors: SimulatedSensors


def build_simulated_robot(params: dict[str, Any], plant_overrides: dict[str, Any] | None = None) -> SimulatedRobot:
    """The plant (``plant_overrides`` replace parameters of the plant alone, such as its sample time) and
    its sensors."""
    model, surface = build_model(params), build_surface(params)
    plant = build_plant({**params, **(plant_overrides or {})}, model, surface)
    sensors = SimulatedSensors(plant, model, build_sensing(params, model, surface), params["sensor.mounting_angle"])
    return SimulatedRobot(model, surface, plant, sensors)


def build_sampled_simulator(params: dict[str, Any], mode: str = "lockstep") -> tuple[SampledSimulator, SimulatedRobot]:
    """The simulator on the sample grid (``mode`` lockstep or realtime), stopping at ``stop_time`` (0: never)."""
    robot = build_simulated_robot(params)
    stop = round(params["stop_time"] / params["sample_time"]) if params["stop_time"] > 0 else None
    simulator = SampledSimulator(
        robot.plant,
        robot.sensors,
        round(params["sample_time"] * 1e9),
        lockstep=mode == "lockstep",
        stop_sample=stop,
        command_timeout_ns=round(params["driver.command_timeout"] * 1e9),
        on_command_loss=params["driver.on_command_loss"],
    )
    return simulator, robot


def build_free_running_simulator(params: dict[str, Any]) -> tuple[FreeRunningSimulator, SimulatedRobot, list[str]]:
    """The free-running driver of ``driver.*``, and notes on how its plant was set up.

    The plant's own sample is a fine grid on which commands take effect (the physics ticks pace
    the sensors); the controller's sample_time plays no part here.
    """
    rate = params["driver.physics_rate"]
    tick_ns = rate_period_ns(rate)
    grid = 1.0 / (rate * COMMAND_GRID)
    overrides: dict[str, Any] = {"sample_time": grid}
    notes = []
    if params["engine"] == "mujoco" and params["mujoco.timestep"] > grid:
        # MuJoCo steps at most once per grid sample: the command grid is its physics step here
        overrides["mujoco.timestep"] = grid
        notes.append(f"MuJoCo steps at the driver's command grid, {grid * 1e3:.3g} ms")
    robot = build_simulated_robot(params, overrides)
    state_rng, wrench_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(params["driver.seed"]).spawn(2))
    schedules = [
        SensorSchedule(
            rate_period_ns(params[f"driver.{sensor}_rate"]),
            tick_ns,
            round(params[f"driver.{sensor}_jitter"] * 1e9),
            rng,
        )
        for sensor, rng in (("joint_state", state_rng), ("wrench", wrench_rng))
    ]
    simulator = FreeRunningSimulator(
        robot.plant,
        robot.sensors,
        tick_ns,
        *schedules,
        command_timeout_ns=round(params["driver.command_timeout"] * 1e9),
        on_command_loss=params["driver.on_command_loss"],
        stop_tick=round(params["stop_time"] * 1e9 / tick_ns) if params["stop_time"] > 0 else None,
    )
    return simulator, robot, notes
