"""Benchmark of scenario sweeps: prints figures, asserts nothing.

    .venv/bin/python benchmarks/bench_sweep.py \
        [--count 1000] [--duration 1.0] [--workers N] [--batch-size B] [--scenario FILE]

Runs one sweep of ``count`` cells through the same path as ``./run.sh --sweep``: a grid over
adaptive_controller.force_gain (``count`` values from 0.005 to 0.1, all below Property 6's
bound) on the scenario. One cell ("a scenario") is one in-process run of ``duration``
simulated seconds (duration / T samples of plant, controller and sensing) plus its metrics.
Prints the wall time (checking the cells and running them), cells per second, the mean and
spread of a cell's own wall time, the machine's load, the serial estimate (the sum of the cells' wall times, what
one process would take) and the speed-up over it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

import numpy as np
import yaml

from adaptive_force_control.sweeps.definition import load_sweep
from adaptive_force_control.sweeps.engines import open_engine
from adaptive_force_control.sweeps.progress import ProgressBar
from adaptive_force_control.sweeps.rows import status_counts
from adaptive_force_control.sweeps.sweep import auto_batch_size, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def gain_sweep_file(directory: Path, scenario: Path, count: int, duration: float) -> Path:
    """A sweep file of ``count`` force gains on the scenario."""
    gains = [float(gain) for gain in np.linspace(0.005, 0.1, count)]
    path = directory / "bench_sweep.yaml"
    document = {
        "name": "bench",
        "scenario": str(scenario.resolve()),
        "duration": duration,
        "grid": {"adaptive_controller.force_gain": gains},
    }
    path.write_text(yaml.safe_dump(document))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=1000, help="cells (scenarios) in the sweep")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per scenario")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    parser.add_argument("--batch-size", type=int, default=None, help="cells per submission (default: automatic)")
    parser.add_argument("--scenario", type=Path, default=ROOT / "config" / "scenarios" / "baseline.yaml")
    args = parser.parse_args()
    workers = args.workers or os.cpu_count() or 1
    load_before = os.getloadavg()[0]
    batch = args.batch_size or auto_batch_size(args.count, workers)
    with tempfile.TemporaryDirectory() as directory:
        definition = load_sweep(gain_sweep_file(Path(directory), args.scenario, args.count, args.duration))
        with open_engine(workers) as engine:
            result = run_sweep(definition, engine, ProgressBar, batch_size=batch)
    cell_times = [row.wall_time for row in result.rows if row.wall_time is not None]
    serial = sum(cell_times)
    running = result.wall_time - result.check_time
    print(
        f"sweep of {args.count} scenarios; a scenario = {args.scenario.name} for {args.duration:g} s simulated "
        f"({round(args.duration / 0.005)} samples at T = 5 ms) + its metrics"
    )
    print(f"engine: {result.engine}, {batch} cells per batch; outcome: {status_counts(result.rows)}")
    print(
        f"machine: {os.cpu_count()} cores, 1-minute load average {load_before:.1f} before, "
        f"{os.getloadavg()[0]:.1f} after"
    )
    print(
        f"wall time: {result.wall_time:.1f} s (checking the cells {result.check_time:.1f} s, "
        f"running them {running:.1f} s); {args.count / result.wall_time:.1f} cells/s"
    )
    print(
        f"a cell's own wall time: mean {statistics.mean(cell_times) * 1e3:.0f} ms, "
        f"median {statistics.median(cell_times) * 1e3:.0f} ms, max {max(cell_times) * 1e3:.0f} ms"
    )
    print(
        f"serial estimate (sum of the cells' wall times): {serial:.1f} s; "
        f"running phase {serial / running:.2f}x faster on {workers} workers"
    )


if __name__ == "__main__":
    main()
