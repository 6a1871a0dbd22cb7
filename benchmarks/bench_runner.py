"""The in-process runner's wall time against a yardstick timed in the same run: prints, asserts nothing.

    .venv/bin/python benchmarks/bench_runner.py [--yardstick CHECKOUT] [--scenario FILE] [--repeats N]

Times ``runners.experiment.run`` of the scenario (default the paper's baseline, its 10 s) in this
tree and, with ``--yardstick``, in another checkout of the project (say an older commit:
``git worktree add /tmp/yardstick <commit>``), alternating the two so that both see the same
machine; each timing is a fresh process (imports excluded). These machines vary up to 5x from day
to day: compare the ratio, not the seconds. Also prints the largest difference between the two
trees' series (the numbers must not move) and, per computed sample, what the difference costs.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np
from yardstick import run_json

ROOT = Path(__file__).resolve().parents[1]
#: runs in a fresh interpreter of the venv: the run's wall time, its samples and its series
CODE = """
import json, sys, time
import numpy as np
try:
    from adaptive_force_control.configuration.scenario import load_scenario
    from adaptive_force_control.runners.experiment import run
except ImportError:  # a checkout from before the configuration and runners packages
    from adaptive_force_control.scenario import load_scenario
    from adaptive_force_control.experiment import run
scenario = load_scenario(sys.argv[1])
start = time.perf_counter()
result = run(scenario)
elapsed = time.perf_counter() - start
series = {name: np.asarray(values).tolist() for name, values in result.series.items()}
print(json.dumps({"seconds": elapsed, "termination": result.termination, "series": series}))
"""


def timed_run(tree: Path, scenario: Path) -> dict:
    """One run of the scenario with the sources of ``tree`` first on the path."""
    return run_json(tree, CODE, str(scenario))


def largest_difference(a: dict, b: dict) -> tuple[float, str]:
    """The largest |a - b| over the series both have (and which series)."""
    worst, where = 0.0, ""
    for name in sorted(set(a) & set(b)):
        x, y = np.asarray(a[name], dtype=float), np.asarray(b[name], dtype=float)
        if x.shape != y.shape:
            return float("inf"), f"{name} (shapes {x.shape} and {y.shape})"
        difference = float(np.max(np.abs(x - y))) if x.size else 0.0
        if difference > worst:
            worst, where = difference, name
    return worst, where


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--yardstick", type=Path, default=None, help="another checkout of the project to time beside")
    parser.add_argument("--scenario", type=Path, default=ROOT / "config" / "scenarios" / "baseline.yaml")
    parser.add_argument("--repeats", type=int, default=5, help="runs per tree (the median is kept)")
    args = parser.parse_args()
    trees = {"this tree": ROOT, **({"yardstick": args.yardstick.resolve()} if args.yardstick else {})}
    times: dict[str, list[float]] = {name: [] for name in trees}
    last: dict[str, dict] = {}
    for repeat in range(args.repeats):
        for name, tree in trees.items():
            outcome = timed_run(tree, args.scenario)
            times[name].append(outcome["seconds"])
            last[name] = outcome
            print(f"run {repeat + 1}: {name:9s} {outcome['seconds']:.3f} s ({outcome['termination']})", flush=True)
    samples = len(last["this tree"]["series"]["time"])
    print(f"\n{args.scenario.name}: {samples} computed samples per run, median of {args.repeats} runs")
    for name, values in times.items():
        print(f"  {name:9s} {statistics.median(values):.3f} s  (min {min(values):.3f}, max {max(values):.3f})")
    if args.yardstick:
        now, before = statistics.median(times["this tree"]), statistics.median(times["yardstick"])
        print(f"  ratio this tree / yardstick: {now / before:.3f}")
        print(f"  difference per computed sample: {(now - before) / samples * 1e6:+.1f} us")
        worst, where = largest_difference(last["this tree"]["series"], last["yardstick"]["series"])
        print(f"  largest difference of the series: {worst:.3g} ({where})")


if __name__ == "__main__":
    main()
