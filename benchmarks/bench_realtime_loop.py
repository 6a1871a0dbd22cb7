"""The real-time loop with the controller's real-time process options off and on, idle and beside one
busy-loop process per core (prints, asserts nothing).

    .venv/bin/python benchmarks/bench_realtime_loop.py [--duration S] [--mode realtime|free-running]

Each run is `./run.sh --realtime` (or `--free-running`) on its own ROS domain (localhost only), with
`--no-realtime-process` for "off". It prints the fraction of joint states answered (commands /
states in the bag), the state -> command latency as the simulator saw it (state published ->
command received, wall clock: plant_stats.json), and the controller's own histograms from its last
/diagnostics report (stamp -> command on the controller's clock, which in --realtime is the
simulator's /clock, so only --free-running makes it a wall-clock figure; and the command period).
The "busy" runs start `python -c "while True: pass"` once per core, at normal priority, first.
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

from mcap_ros2.reader import read_ros2_messages

ROOT = Path(__file__).resolve().parents[1]


def last_report(bag: Path) -> dict[str, str]:
    """The controller's last /diagnostics values in the bag."""
    values: dict[str, str] = {}
    for message in read_ros2_messages(str(bag), topics=["/diagnostics"]):
        for status in message.ros_msg.status:
            if status.name.startswith("adaptive_controller"):
                values = {kv.key: kv.value for kv in status.values}
    return values


def one_run(mode: str, duration: float, options: bool, out: Path) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(161, 190)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    command = ["./run.sh", f"--{mode}", "--duration", str(duration), "--out", str(out), "--no-figures"]
    if not options:
        command.append("--no-realtime-process")
    result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    if not (out / "metrics.json").exists():
        return {"error": (result.stderr.strip().splitlines() or ["failed"])[-1]}
    metrics = json.loads((out / "metrics.json").read_text())
    stats = json.loads((out / "plant_stats.json").read_text())
    counts = metrics["topic_message_counts"]
    values = last_report(out / "run.mcap")
    return {
        "ended_early": result.returncode != 0 or "ended the run early" in result.stderr,
        "simulated_s": stats["simulated_time_s"],
        "answered": counts["/effort_controller/commands"] / counts["/joint_states"],
        "sim_latency_p50": stats.get("latency_median_s", stats.get("state_to_command_latency_median_s")),
        "sim_latency_p99": stats.get("latency_p99_s", stats.get("state_to_command_latency_p99_s")),
        "ctl_latency_p50": values.get("histogram.latency_s.p50"),
        "ctl_latency_p99": values.get("histogram.latency_s.p99"),
        "ctl_latency_max": values.get("histogram.latency_s.max"),
        "ctl_processing_p99": values.get("histogram.processing_s.p99"),
        "ctl_processing_max": values.get("histogram.processing_s.max"),
        "ctl_period_p99": values.get("histogram.period_s.p99"),
        "ctl_period_max": values.get("histogram.period_s.max"),
        "gc_in_step": values.get("gc.collections_in_step"),
        "scheduler": values.get("threads.loop.scheduler"),
    }


def ms(value: object) -> str:
    return "none" if value in (None, "none") else f"{float(value) * 1e3:.2f}"


def row(r: dict) -> str:
    keys = ("sim_latency_p50", "sim_latency_p99", "ctl_latency_p50", "ctl_latency_p99", "ctl_latency_max")
    latencies = [r[k] for k in (*keys, "ctl_processing_p99", "ctl_processing_max")]
    return (
        f"{r['answered'] * 100:7.2f}%  "
        + "  ".join(f"{ms(v):>7}" for v in latencies)
        + f"  {ms(r['ctl_period_p99']):>10}  {ms(r['ctl_period_max']):>10}  {r['gc_in_step']:>10}  "
        + f"{r['scheduler']:>11}  {r['simulated_s']:.2f} s"
        + (" (ended early)" if r["ended_early"] else "")
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time of each run (s)")
    parser.add_argument("--mode", choices=("realtime", "free-running"), default="realtime")
    args = parser.parse_args()
    print(f"{args.mode}, {args.duration} s a run; latencies and periods in ms")
    header = (
        "load  options  answered  sim p50  sim p99  ctl p50  ctl p99  ctl max  prc p99  prc max  "
        "period p99  period max  gc in step  loop thread  simulated"
    )
    print(header)
    with tempfile.TemporaryDirectory() as folder:
        for load in ("idle", "busy"):
            hogs = []
            if load == "busy":
                hogs = [
                    subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)
                ]
            try:
                for options in (False, True):
                    out = Path(folder) / f"{load}_{options}"
                    r = one_run(args.mode, args.duration, options, out)
                    if "error" in r:
                        print(f"{load:5} {'on' if options else 'off':8} error: {r['error']}")
                        continue
                    print(f"{load:5} {'on' if options else 'off':8} {row(r)}")
            finally:
                for hog in hogs:
                    hog.kill()
                    hog.wait()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
