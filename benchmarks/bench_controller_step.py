"""The controller step's median time in this tree against a yardstick checkout, same run: prints, asserts nothing.

    .venv/bin/python benchmarks/bench_controller_step.py [--yardstick CHECKOUT] [--repeats N] [--seconds S]

For the SCARA baseline (config/scenarios/baseline.yaml) and the UR5 on the table
(config/scenarios/ur5_table.yaml): each tree, in a fresh process of this venv with its sources
first on the path (alternating the trees, ``--repeats`` times), closes the loop on its own rigid
plant for ``--seconds`` of the scenario and times each ``controller.step`` call alone
(perf_counter_ns; the plant is excluded). This tree's controller is warmed up first
(``warm_up()``: the compiled kernels are loaded from the cache before the loop). Prints each
tree's median, the median of the per-run medians, and the ratio this tree / yardstick. These
machines vary up to 5x from day to day: compare the ratio.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from yardstick import run_json

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"SCARA": "baseline.yaml", "UR5": "ur5_table.yaml"}
#: runs in a fresh interpreter: the median controller step (us) along the closed loop
CODE = """
import json, sys, time
import numpy as np
from adaptive_force_control.control.controller import Measurement
try:
    from adaptive_force_control.configuration.controller_builders import build_controller
    from adaptive_force_control.configuration.plant_builders import build_plant
    from adaptive_force_control.configuration.robot_builders import build_model, build_surface
    from adaptive_force_control.configuration.scenario import load_scenario
    from adaptive_force_control.configuration.trajectory_builders import build_trajectory
except ImportError:  # a checkout from before the configuration package (7e93cc3)
    from adaptive_force_control.scenario import (
        build_controller, build_model, build_plant, build_surface, build_trajectory, load_scenario,
    )
scenario = load_scenario(sys.argv[1])
seconds = float(sys.argv[2])
model, surface = build_model(scenario.plant), build_surface(scenario.plant)
plant = build_plant(scenario.plant, model, surface)
controller = build_controller(scenario.controller, build_model(scenario.controller), surface)
trajectory = build_trajectory(scenario.trajectory)
if hasattr(controller, "warm_up"):
    controller.warm_up()
steps = []
for _ in range(round(seconds / scenario.sample_time)):
    measured = plant.measure()
    reference = trajectory.at(measured.time)
    measurement = Measurement(measured.position, measured.velocity, measured.contact_force)
    start = time.perf_counter_ns()
    output = controller.step(measurement, reference)
    steps.append(time.perf_counter_ns() - start)
    plant.step(output.torque)
print(json.dumps({"median_us": float(np.median(steps)) / 1e3, "samples": len(steps)}))
"""


def median_step(tree: Path, scenario: Path, seconds: float) -> dict:
    """The median controller step of one closed-loop run with the sources of ``tree`` first on the path."""
    return run_json(tree, CODE, str(scenario), str(seconds))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--yardstick", type=Path, default=None, help="another checkout to time beside (7e93cc3)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per tree and robot (alternating)")
    parser.add_argument("--seconds", type=float, default=2.0, help="scenario time of each closed-loop run")
    args = parser.parse_args()
    trees = {"this tree": ROOT, **({"yardstick": args.yardstick.resolve()} if args.yardstick else {})}
    for robot, file in SCENARIOS.items():
        scenario = ROOT / "config" / "scenarios" / file
        medians: dict[str, list[float]] = {name: [] for name in trees}
        for repeat in range(args.repeats):
            for name, tree in trees.items():
                outcome = median_step(tree, scenario, args.seconds)
                medians[name].append(outcome["median_us"])
                print(f"{robot} run {repeat + 1}: {name:9s} median step {outcome['median_us']:8.1f} us", flush=True)
        summary = {name: statistics.median(values) for name, values in medians.items()}
        line = "   ".join(f"{name} {value:.1f} us" for name, value in summary.items())
        if args.yardstick:
            line += f"   ratio {summary['this tree'] / summary['yardstick']:.3f}"
        print(f"{robot} controller step (median of {args.repeats} run medians): {line}\n", flush=True)


if __name__ == "__main__":
    main()
