"""Benchmark of the ROS 2 stack through ./run.sh: prints figures, asserts nothing.

    .venv/bin/python benchmarks/bench_stack.py [--duration S] [--repeats N]

Lockstep: simulated time over wall time (x real time). Real-time mode: the latency from a
JointState being published to the command for it arriving at the simulator (median, p99)
and the sample period's jitter, as the simulator measured them (DIR/plant_stats.json).
Runs on an isolated ROS domain limited to this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_stack(out: Path, duration: float, realtime: bool) -> dict:
    env = {**os.environ, "ROS_DOMAIN_ID": str(random.randint(1, 101)), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    args = ["./run.sh", "--duration", str(duration), "--out", str(out), "--no-figures"]
    if realtime:
        args.append("--realtime")
    subprocess.run(args, cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    return json.loads((out / "plant_stats.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per mode")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        print(f"lockstep, {args.duration} s simulated (plant, trajectory, controller, recorder):")
        for index in range(args.repeats):
            stats = run_stack(Path(folder) / f"lockstep{index}", args.duration, realtime=False)
            speed = stats["simulated_time_s"] / stats["wall_time_s"]
            print(
                f"  run {index + 1}: {speed:5.2f} x real time ({stats['wall_time_s']:.2f} s wall); "
                f"sample period median {stats['period_median_s'] * 1e3:.2f} ms"
            )
        print(f"real time, {args.duration} s:")
        for index in range(args.repeats):
            stats = run_stack(Path(folder) / f"realtime{index}", args.duration, realtime=True)
            print(
                f"  run {index + 1}: state->command latency median {stats['latency_median_s'] * 1e3:.3f} ms, "
                f"p99 {stats['latency_p99_s'] * 1e3:.3f} ms; period median {stats['period_median_s'] * 1e3:.3f} ms, "
                f"p99 {stats['period_p99_s'] * 1e3:.3f} ms, max {stats['period_max_s'] * 1e3:.3f} ms, "
                f"std {stats['period_std_s'] * 1e3:.3f} ms"
            )


if __name__ == "__main__":
    main()
