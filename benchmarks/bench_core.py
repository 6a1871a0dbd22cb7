"""Benchmark of the ROS-free core: prints figures, asserts nothing.

    .venv/bin/python benchmarks/bench_core.py [--scenario FILE]

Reports the median and p99 time of one controller step and of one plant sample, the wall
time of the whole scenario in-process, and how that time and the result change with the
number of RK4 substeps per sample (the error is against the finest setting).
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np

from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.runners.experiment import run


def percentiles(samples_ns: list[int]) -> str:
    us = np.array(samples_ns) / 1e3
    return f"median {np.median(us):8.1f} us   p99 {np.percentile(us, 99):8.1f} us"


def step_timings(scenario) -> tuple[list[int], list[int]]:
    """Per-call times of controller.step and plant.step along the scenario's own trajectory."""
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, build_model(scenario.controller), surface)
    trajectory = build_trajectory(scenario.trajectory)
    controller_ns, plant_ns = [], []
    for _ in range(round(scenario.duration / scenario.sample_time)):
        measured = plant.measure()
        reference = trajectory.at(measured.time)
        measurement = Measurement(measured.position, measured.velocity, measured.contact_force)
        start = time.perf_counter_ns()
        output = controller.step(measurement, reference)
        middle = time.perf_counter_ns()
        plant.step(output.torque)
        end = time.perf_counter_ns()
        controller_ns.append(middle - start)
        plant_ns.append(end - middle)
    return controller_ns, plant_ns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", type=Path, default=Path("config/scenarios/baseline.yaml"))
    parser.add_argument("--repeats", type=int, default=3, help="scenario runs per substep setting (best is kept)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    print(
        f"scenario {scenario.name}: {scenario.duration} s at T = {scenario.sample_time} s, "
        f"substeps = {scenario.plant['substeps']}"
    )
    controller_ns, plant_ns = step_timings(copy.deepcopy(scenario))
    print(f"controller step (law 22 + adaptation 23-24): {percentiles(controller_ns)}")
    print(f"plant sample (measure excluded):             {percentiles(plant_ns)}")

    settings = (1, 2, 4, 8, 16)
    finest = run(override_scenario(scenario, {"plant": {"substeps": settings[-1]}}))
    print("\nsubsteps   wall time (s)   x real time   max |e_p - finest| (m)   max |e_f - finest| (N)")
    for substeps in settings:
        variant = override_scenario(scenario, {"plant": {"substeps": substeps}})
        walls = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            result = run(variant)
            walls.append(time.perf_counter() - start)
        wall = min(walls)
        n = min(len(result.time), len(finest.time))
        dp = np.max(np.abs(result.series["motion_error"][:n] - finest.series["motion_error"][:n]))
        df = np.max(np.abs(result.series["force_error"][:n] - finest.series["force_error"][:n]))
        print(f"{substeps:8d}   {wall:13.3f}   {scenario.duration / wall:11.1f}   {dp:22.3e}   {df:22.3e}")


if __name__ == "__main__":
    main()
