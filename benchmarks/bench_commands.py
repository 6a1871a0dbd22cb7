"""Whole in-process commands' wall time against a yardstick checkout, in the same run: prints, asserts nothing.

    .venv/bin/python benchmarks/bench_commands.py --yardstick CHECKOUT [--duration 60] [--repeats 3]

Times, each in a fresh process with imports and start-up included (what a user waits for),
``./run.sh --in-process --duration D --no-figures`` (the baseline scenario) and the start-up alone
(``--duration 0.01``), in this tree (its runner, the compiled core with its warm cache) and in the
yardstick (an older checkout, say ``git worktree add /tmp/yardstick 7e93cc3``: its sources first on
the path of this venv's Python), alternating the two so that both see the same machine. These
machines vary up to 5x from day to day: compare the ratio. Medians over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from yardstick import tree_env

ROOT = Path(__file__).resolve().parents[1]


def timed(tree: Path | None, duration: float) -> float:
    """Wall seconds of one in-process run of the baseline for ``duration`` s (None: this tree)."""
    with tempfile.TemporaryDirectory() as out:
        arguments = ["--in-process", "--duration", str(duration), "--no-figures", "--out", out]
        module = "adaptive_force_control.runners.cli" if tree is None else "adaptive_force_control.cli"
        command = [sys.executable, "-m", module, *arguments]
        start = time.perf_counter()
        subprocess.run(command, cwd=tree or ROOT, env=tree_env(tree or ROOT), check=True, capture_output=True)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--yardstick", type=Path, required=True, help="checkout of the older commit")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds of the whole run")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each, alternating")
    args = parser.parse_args()
    if not (args.yardstick / "src" / "adaptive_force_control").is_dir():
        parser.error(f"{args.yardstick} is not a checkout of this project (no src/adaptive_force_control)")
    for label, duration in ((f"whole --in-process --duration {args.duration:g}", args.duration), ("start-up", 0.01)):
        ours, theirs = [], []
        for repeat in range(args.repeats):
            ours.append(timed(None, duration))
            theirs.append(timed(args.yardstick.resolve(), duration))
            print(f"{label}, run {repeat + 1}: this tree {ours[-1]:.2f} s, yardstick {theirs[-1]:.2f} s", flush=True)
        mine, yard = statistics.median(ours), statistics.median(theirs)
        print(f"{label} (median): this tree {mine:.2f} s   yardstick {yard:.2f} s   ratio {mine / yard:.3f}")


if __name__ == "__main__":
    main()
