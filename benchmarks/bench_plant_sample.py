"""The rigid plant's sample against a yardstick timed in the same run: prints, asserts nothing.

    .venv/bin/python benchmarks/bench_plant_sample.py [--yardstick CHECKOUT] [--repeats N] [--duration S]

Times ``plant.step`` (one sample: every substep and event) along each scenario's own closed loop
(the controller computes the torques; only the plant is timed), for the SCARA (baseline.yaml) and
the UR5 on the table (ur5_table.yaml), in this tree and, with ``--yardstick``, in another checkout
(say ``/work/baseline``, commit 7e93cc3), alternating the two, each timing a fresh process (imports
and the first sample excluded: a warm numba cache is assumed, see compiled.py). Also prints what
fraction of one core the SCARA's physics (``measure`` + ``step``) costs at a 1 kHz physics rate
(sample time 1 ms). These machines vary up to 5x from day to day: compare the ratios.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from yardstick import run_json

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"SCARA": "baseline.yaml", "UR5": "ur5_table.yaml"}
#: runs in a fresh interpreter: median plant.step and measure + step (microseconds) along the closed loop
CODE = """
import json, sys, time
import numpy as np
try:
    from adaptive_force_control.configuration.controller_builders import build_controller
    from adaptive_force_control.configuration.plant_builders import build_plant
    from adaptive_force_control.configuration.robot_builders import build_model, build_surface
    from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
    from adaptive_force_control.configuration.trajectory_builders import build_trajectory
except ImportError:  # a checkout from before the configuration package
    from adaptive_force_control.model_builders import build_model, build_surface
    from adaptive_force_control.scenario import (
        build_controller, build_plant, build_trajectory, load_scenario, override_scenario,
    )
from adaptive_force_control.control.controller import Measurement

path, duration, sample_time = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
changes = {"experiment": {"duration": duration}}
scenario = load_scenario(path)
if sample_time > 0.0:
    changes["plant"] = {"sample_time": sample_time}
    changes["controller"] = {"sample_time": sample_time}
scenario = override_scenario(scenario, changes)
model, surface = build_model(scenario.plant), build_surface(scenario.plant)
plant = build_plant(scenario.plant, model, surface)
controller = build_controller(scenario.controller, build_model(scenario.controller), surface)
trajectory = build_trajectory(scenario.trajectory)
step_ns, physics_ns = [], []
for _ in range(round(scenario.duration / scenario.sample_time)):
    start = time.perf_counter_ns()
    measured = plant.measure()
    middle = time.perf_counter_ns()
    output = controller.step(Measurement(measured.position, measured.velocity, measured.contact_force),
                             trajectory.at(measured.time))
    before = time.perf_counter_ns()
    plant.step(output.torque)
    end = time.perf_counter_ns()
    step_ns.append(end - before)
    physics_ns.append(end - before + middle - start)
print(json.dumps({"step_us": float(np.median(step_ns[1:])) / 1e3, "physics_us": float(np.median(physics_ns[1:])) / 1e3,
                  "samples": len(step_ns)}))
"""


def timed(tree: Path, scenario: str, duration: float, sample_time: float = 0.0) -> dict:
    """Median plant timings of one closed-loop run with the sources of ``tree`` first on the path."""
    return run_json(tree, CODE, str(tree / "config" / "scenarios" / scenario), str(duration), str(sample_time))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--yardstick", type=Path, default=None, help="another checkout to time beside")
    parser.add_argument("--repeats", type=int, default=3, help="runs per tree and robot (the median is kept)")
    parser.add_argument("--duration", type=float, default=1.0, help="seconds of each closed-loop run")
    args = parser.parse_args()
    trees = {"this tree": ROOT, **({"yardstick": args.yardstick.resolve()} if args.yardstick else {})}
    for robot, scenario in SCENARIOS.items():
        medians: dict[str, list[float]] = {name: [] for name in trees}
        for _ in range(args.repeats):
            for name, tree in trees.items():
                medians[name].append(timed(tree, scenario, args.duration)["step_us"])
        line = f"{robot:5s} plant sample (median):"
        for name, values in medians.items():
            line += f"  {name} {statistics.median(values):8.1f} us"
        if args.yardstick:
            ratio = statistics.median(medians["this tree"]) / statistics.median(medians["yardstick"])
            line += f"  ratio {ratio:.3f}"
        print(line, flush=True)
    for name, tree in trees.items():
        physics = statistics.median(
            timed(tree, SCENARIOS["SCARA"], args.duration, sample_time=0.001)["physics_us"] for _ in range(args.repeats)
        )
        print(
            f"SCARA physics at 1 kHz ({name}): measure + step {physics:.1f} us per sample = "
            f"{physics * 1e-6 * 1000.0:.3f} of a core"
        )


if __name__ == "__main__":
    main()
