"""Benchmark of issue 9's robots in process: prints figures, asserts nothing.

    PYTHONPATH=src/adaptive_force_control .venv/bin/python benchmarks/bench_robots.py [--scenario FILE]

For the UR5 on the table (default) on the rigid plant and on MuJoCo: the controller step and
the plant sample (median and p99 along the run), the whole run's wall time, and the tracking
errors after the first second side by side.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from adaptive_force_control.analysis.robot_errors import tracking_errors
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.experiment import run
from adaptive_force_control.scenario import (
    build_controller,
    build_model,
    build_plant,
    build_surface,
    build_trajectory,
    load_scenario,
    override_scenario,
)

ENGINES = ("rigid", "mujoco")


def percentiles(samples_ns: list[int]) -> str:
    us = np.array(samples_ns) / 1e3
    return f"median {np.median(us):8.1f} us   p99 {np.percentile(us, 99):8.1f} us"


def step_timings(scenario) -> tuple[list[int], list[int]]:
    """Per-call times of controller.step and plant.step (measure included) along the run."""
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, build_model(scenario.controller), surface)
    trajectory = build_trajectory(scenario.trajectory)
    controller_ns, plant_ns = [], []
    for _ in range(round(scenario.duration / scenario.sample_time)):
        start = time.perf_counter_ns()
        measured = plant.measure()
        middle = time.perf_counter_ns()
        measurement = Measurement(measured.position, measured.velocity, measured.contact_force)
        output = controller.step(measurement, trajectory.at(measured.time))
        after_controller = time.perf_counter_ns()
        plant.step(output.torque)
        end = time.perf_counter_ns()
        controller_ns.append(after_controller - middle)
        plant_ns.append(end - after_controller + middle - start)
    return controller_ns, plant_ns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", type=Path, default=Path("config/scenarios/ur5_table.yaml"))
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    print(f"scenario {scenario.name}: {scenario.duration} s at T = {scenario.sample_time} s")
    errors = {}
    for engine in ENGINES:
        variant = override_scenario(scenario, {"plant": {"engine": engine}})
        controller_ns, plant_ns = step_timings(variant)
        print(f"\n{engine}: controller step {percentiles(controller_ns)}")
        print(f"{engine}: plant sample    {percentiles(plant_ns)}")
        start = time.perf_counter()
        result = run(variant)
        wall = time.perf_counter() - start
        print(
            f"{engine}: whole run {wall:.2f} s wall ({scenario.duration / wall:.2f} x real time), {result.termination}"
        )
        errors[engine] = tracking_errors(result.series, settle_time=1.0)
    print(f"\nafter t = 1 s{'':16s}" + "".join(f"{engine:>12s}" for engine in ENGINES))
    for key in errors[ENGINES[0]]:
        print(f"{key:29s}" + "".join(f"{errors[engine][key]:12.4g}" for engine in ENGINES))


if __name__ == "__main__":
    main()
