"""Fill numba's on-disk cache: every shipped scenario for a few samples, so that no run compiles.

    python -m adaptive_force_control.runners.warm_cache [--scenarios-dir DIR] [--samples N]

Each scenario (``DIR/*.yaml``, default config/scenarios) runs in this process for ``--samples``
computed samples through the in-process runner (the controller, the plant, the sensor chain,
q_sigma_min), and its controller's ``warm_up()`` runs too (what the controller node does before
its first state); every kernel signature those runs use is then compiled and written to the
cache folder (adaptive_force_control.compiled.cache_directory()), or loaded from it when it is
there already. Prints what it ran, where the cache is and how long each scenario took.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from adaptive_force_control.compiled import INTERPRETED, cache_directory
from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run


def warm(path: Path, samples: int) -> tuple[str, float]:
    """Run the scenario at ``path`` for ``samples`` samples and warm its controller up: (termination, seconds)."""
    start = time.perf_counter()
    scenario = load_scenario(path)
    short = override_scenario(scenario, {"experiment": {"duration": samples * scenario.sample_time}})
    result = run(short)
    controller = build_controller(short.controller, build_model(short.controller), build_surface(short.controller))
    controller.warm_up()
    return result.termination, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios-dir", type=Path, default=Path("config/scenarios"), help="the scenarios to run")
    parser.add_argument("--samples", type=int, default=5, help="computed samples per scenario (at least 2)")
    parser.add_argument("--indent", type=int, default=0, help="spaces before each printed line")
    args = parser.parse_args(argv)
    if args.samples < 2:
        parser.error(f"--samples must be at least 2, got {args.samples}")
    paths = sorted(args.scenarios_dir.glob("*.yaml"))
    if not paths:
        parser.error(f"no scenario files (*.yaml) in {args.scenarios_dir}")
    pad = " " * max(args.indent, 0)
    if INTERPRETED:
        print(f"{pad}NUMBA_DISABLE_JIT=1: nothing is compiled; running the scenarios anyway", file=sys.stderr)
    print(f"{pad}cache folder {cache_directory()}", file=sys.stderr)
    started = time.perf_counter()
    for path in paths:
        try:
            termination, seconds = warm(path, args.samples)
        except ConfigError as error:
            print(f"error: {path}: {error}", file=sys.stderr)
            return 1
        print(f"{pad}{path.name}: {args.samples} samples ({termination}) in {seconds:.1f} s", file=sys.stderr)
    print(f"{pad}{len(paths)} scenarios warmed in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
