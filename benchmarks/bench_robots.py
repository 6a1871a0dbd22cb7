"""Benchmark of issue 9's robots in process: prints figures, asserts nothing.

    .venv/bin/python benchmarks/bench_robots.py [--scenario FILE]

For the UR5 on the table (default) on the rigid plant and on MuJoCo: the controller step and
the plant sample (median and p99 along the run), the whole run's wall time, and the tracking
errors after the first second side by side.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from bench_core import percentiles, step_timings

from adaptive_force_control.analysis.robot_errors import tracking_errors
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run

ENGINES = ("rigid", "mujoco")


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
        print(f"{engine}: plant sample    {percentiles(plant_ns)}   (measure excluded)")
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
