"""Benchmark of the ROS 2 stack through ./run.sh, per process layout: prints figures, asserts nothing.

    .venv/bin/python benchmarks/bench_stack.py [--duration S] [--repeats N] [--layouts L ...]

Layouts (./run.sh --help): separate (one process per node), composed (plant, trajectory and
controller in one process, the recorder in its own) and all-in-one (the recorder in it too).
Lockstep: simulated time over wall time (x real time). Real-time mode: the latency from a
JointState being published to the command for it arriving at the simulator (median, p99)
and the sample period's jitter, as the simulator measured them (DIR/plant_stats.json).
First, for scale, the same scenario in one process without ROS (the core's speed on this
machine now). Runs on an isolated ROS domain limited to this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYOUTS = {
    "separate": ["--separate"],
    "composed": ["--composed"],
    "all-in-one": ["--composed", "--recorder-in-process"],
}


def run_stack(out: Path, duration: float, realtime: bool, layout: list[str]) -> dict:
    env = {**os.environ, "ROS_DOMAIN_ID": str(random.randint(1, 101)), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    args = ["./run.sh", *layout, "--duration", str(duration), "--out", str(out), "--no-figures"]
    if realtime:
        args.append("--realtime")
    subprocess.run(args, cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    return json.loads((out / "plant_stats.json").read_text())


def in_process_wall(duration: float) -> float:
    """Wall seconds of the baseline scenario in one process (./run.sh --in-process), no ROS."""
    code = (
        "import sys, time\n"
        "from adaptive_force_control.runners.experiment import run\n"
        "from adaptive_force_control.configuration.scenario import load_scenario, override_scenario\n"
        "scenario = override_scenario(load_scenario(sys.argv[1]), {'experiment': {'duration': float(sys.argv[2])}})\n"
        "start = time.perf_counter(); run(scenario); print(time.perf_counter() - start)\n"
    )
    scenario = str(ROOT / "config" / "scenarios" / "baseline.yaml")
    result = subprocess.run(
        [sys.executable, "-c", code, scenario, str(duration)], check=True, capture_output=True, text=True
    )
    return float(result.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per mode and layout")
    parser.add_argument("--layouts", nargs="+", choices=list(LAYOUTS), default=list(LAYOUTS), help="process layouts")
    args = parser.parse_args()
    wall = in_process_wall(args.duration)
    print(f"in process, no ROS: {args.duration / wall:5.2f} x real time ({wall:.2f} s wall)")
    with tempfile.TemporaryDirectory() as folder:
        for layout in args.layouts:
            print(f"{layout}: lockstep, {args.duration} s simulated (plant, trajectory, controller, recorder):")
            for index in range(args.repeats):
                stats = run_stack(Path(folder) / f"lockstep{index}", args.duration, False, LAYOUTS[layout])
                speed = stats["simulated_time_s"] / stats["wall_time_s"]
                print(
                    f"  run {index + 1}: {speed:5.2f} x real time ({stats['wall_time_s']:.2f} s wall); "
                    f"sample period median {stats['period_median_s'] * 1e3:.2f} ms",
                    flush=True,
                )
            print(f"{layout}: real time, {args.duration} s:")
            for index in range(args.repeats):
                stats = run_stack(Path(folder) / f"realtime{index}", args.duration, True, LAYOUTS[layout])
                print(
                    f"  run {index + 1}: state->command latency median {stats['latency_median_s'] * 1e3:.3f} ms, "
                    f"p99 {stats['latency_p99_s'] * 1e3:.3f} ms; period median {stats['period_median_s'] * 1e3:.3f} "
                    f"ms, p99 {stats['period_p99_s'] * 1e3:.3f} ms, max {stats['period_max_s'] * 1e3:.3f} ms, "
                    f"std {stats['period_std_s'] * 1e3:.3f} ms",
                    flush=True,
                )


if __name__ == "__main__":
    main()
