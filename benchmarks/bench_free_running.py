"""Figures of the controller driving the free-running simulator (prints, asserts nothing).

    .venv/bin/python benchmarks/bench_free_running.py [--duration S] [--jitter S ...] [--repeat N]

Each run is `./run.sh --free-running --jitter J` on its own ROS domain (localhost only); it
prints the fraction of joint states answered, the latency from a state's stamp to its
command (the controller's /diagnostics: on the controller's clock, which the simulator's
stamps share), as the simulator saw it (state published -> command received), and the
plant's true errors against the lockstep (= in-process) run over the same duration.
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

import numpy as np
from mcap_ros2.reader import read_ros2_messages

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / "adaptive_force_control"), str(ROOT / "src" / "adaptive_force_control_ros")]

from adaptive_force_control.analysis.metrics import compute_metrics  # noqa: E402
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario  # noqa: E402
from adaptive_force_control.runners.experiment import run  # noqa: E402

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"


def controller_latency(bag: Path) -> tuple[float, float]:
    """Median and p99 over the run of the controller's per-report latency figures (s)."""
    medians, p99s = [], []
    for message in read_ros2_messages(str(bag), topics=["/diagnostics"]):
        values = {kv.key: kv.value for status in message.ros_msg.status for kv in status.values}
        if values.get("latency_s.median", "none") != "none":
            medians.append(float(values["latency_s.median"]))
            p99s.append(float(values["latency_s.p99"]))
    return float(np.median(medians)), float(np.median(p99s))


def one_run(duration: float, jitter: float, out: Path) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(1, 101)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    command = ["./run.sh", "--free-running", "--duration", str(duration), "--out", str(out), "--no-figures"]
    if jitter > 0:
        command += ["--jitter", str(jitter)]
    result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    if result.returncode != 0:
        return {"error": result.stderr.strip().splitlines()[-1] if result.stderr else "failed"}
    metrics = json.loads((out / "metrics.json").read_text())
    stats = json.loads((out / "plant_stats.json").read_text())
    counts = metrics["topic_message_counts"]
    figures = {
        "diverged": metrics["diverged"],
        "answered": counts["/effort_controller/commands"] / counts["/joint_states"],
        "true_rms_e_f_after_2s": metrics["true_rms_e_f_after_2s"],
        "true_rms_e_p": metrics["true_rms_e_p"],
        "simulator_latency_median": stats["state_to_command_latency_median_s"],
        "simulator_latency_p99": stats["state_to_command_latency_p99_s"],
        "simulator_cpu": stats["cpu_time_s"] / stats["wall_time_s"],
    }
    figures["controller_latency_median"], figures["controller_latency_p99"] = controller_latency(out / "run.mcap")
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="motion time of each run (s)")
    parser.add_argument("--jitter", type=float, nargs="+", default=[0.0, 0.001, 0.002], help="joint-state jitter (s)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per jitter level")
    args = parser.parse_args()
    scenario = override_scenario(load_scenario(BASELINE), {"experiment": {"duration": args.duration}})
    lockstep = compute_metrics(run(scenario).series)
    print(
        f"lockstep ({args.duration} s): rms e_f (t >= 2 s) {lockstep['rms_e_f_after_2s']:.3f} N, "
        f"rms e_p {lockstep['rms_e_p'] * 1e3:.4f} mm"
    )
    with tempfile.TemporaryDirectory() as folder:
        for jitter in args.jitter:
            for index in range(args.repeat):
                figures = one_run(args.duration, jitter, Path(folder) / f"run_{jitter}_{index}")
                if "error" in figures:
                    print(f"jitter {jitter * 1e3:.1f} ms: run failed: {figures['error']}")
                    continue
                print(
                    f"jitter {jitter * 1e3:.1f} ms: answered {figures['answered']:.1%}, "
                    f"e_f x{figures['true_rms_e_f_after_2s'] / lockstep['rms_e_f_after_2s']:.2f}, "
                    f"e_p x{figures['true_rms_e_p'] / lockstep['rms_e_p']:.2f}, diverged {figures['diverged']}; "
                    f"latency stamp->command (controller) median {figures['controller_latency_median'] * 1e3:.2f} "
                    f"p99 {figures['controller_latency_p99'] * 1e3:.2f} ms, published->received (simulator) "
                    f"median {figures['simulator_latency_median'] * 1e3:.2f} "
                    f"p99 {figures['simulator_latency_p99'] * 1e3:.2f} ms; "
                    f"simulator CPU {figures['simulator_cpu']:.0%}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
