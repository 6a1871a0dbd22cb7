"""Fill numba's on-disk cache and build the kernels' library: every shipped scenario for a few samples, so that
no run compiles.

    python -m adaptive_force_control.runners.warm_cache [--scenarios-dir DIR] [--samples N] [--no-library]

Each scenario (``DIR/*.yaml``, default config/scenarios) runs for ``--samples`` computed samples
through the in-process runner (the controller, the plant, the sensor chain, q_sigma_min), and its
controller's ``warm_up()`` runs too (what the controller node does before its first state): every
kernel signature those runs use is compiled and written to the cache folder
(adaptive_force_control.kernel_cache.cache_directory()), or loaded from it when it is there
already. Then a second process runs the scenarios again, its kernels all loaded from that cache (so
that the kernels it compiled are just those Python called), and builds them into the ahead-of-time
library (``runners.kernel_library``: extension modules the runs that follow import without numba;
``--no-library`` leaves it out). Both run in processes of their own, compiling just in time
(``AFC_KERNELS=jit``) at LLVM's optimisation level 1 (see ``again``). Then it removes the caches of
other states of the sources and marks this one warm (``python -m adaptive_force_control.kernel_cache
--is-warm`` then exits 0: the install step asks it). Prints what it ran, where the cache is and how
long each scenario and each of the library's modules took.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from adaptive_force_control import kernel_cache
from adaptive_force_control.compiled import AHEAD_OF_TIME, INTERPRETED
from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners import kernel_library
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


def say(pad: str, line: str) -> None:
    print(f"{pad}{line}", file=sys.stderr, flush=True)


#: set in the processes of the warm-up itself (started by ``again``)
WARMING = "AFC_WARMING_KERNELS"


def again(arguments: list[str]) -> int:
    """Run the warm-up with ``arguments`` in a fresh process compiling just in time; its exit status.

    It compiles at LLVM's optimisation level 1 (``NUMBA_OPT=1``, unless NUMBA_OPT is set): without
    fast-math the level cannot change a number, and measured here it changed no speed either (the
    library's SCARA step 11.5-11.7 µs at level 1 against 11.5-12.0 at level 3, the plant's sample
    17.5 against 17.3 µs), while the library compiled in 78 s instead of 263 s.
    """
    command = [sys.executable, "-m", "adaptive_force_control.runners.warm_cache", *arguments]
    environment = {**os.environ, "AFC_KERNELS": "jit", WARMING: "1"}
    environment.setdefault("NUMBA_OPT", "1")
    return subprocess.run(command, env=environment, check=False).returncode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios-dir", type=Path, default=Path("config/scenarios"), help="the scenarios to run")
    parser.add_argument("--samples", type=int, default=5, help="computed samples per scenario (at least 2)")
    parser.add_argument("--indent", type=int, default=0, help="spaces before each printed line")
    parser.add_argument("--no-library", action="store_true", help="warm the cache only; build no kernels' library")
    parser.add_argument("--library-workers", type=int, default=None, help="processes compiling the library (default 1)")
    parser.add_argument(
        "--build-library", action="store_true", help="only build the library (loads the kernels from a warm cache)"
    )
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(arguments)
    if args.library_workers is not None and args.library_workers < 1:
        parser.error(f"--library-workers must be at least 1, got {args.library_workers}")
    if args.samples < 2:
        parser.error(f"--samples must be at least 2, got {args.samples}")
    paths = sorted(args.scenarios_dir.glob("*.yaml"))
    if not paths:
        parser.error(f"no scenario files (*.yaml) in {args.scenarios_dir}")
    if os.environ.get(WARMING) != "1" or AHEAD_OF_TIME:  # the warm-up runs in processes compiling just in time
        return again(arguments)
    pad = " " * max(args.indent, 0)
    if args.build_library:
        print(
            f"{pad}the scenarios again, their kernels loaded from the cache as a run does, for the library",
            file=sys.stderr,
        )
    elif INTERPRETED:
        print(f"{pad}NUMBA_DISABLE_JIT=1: nothing is compiled; running the scenarios anyway", file=sys.stderr)
    print(f"{pad}cache folder {kernel_cache.cache_directory()}", file=sys.stderr)
    started = time.perf_counter()
    for path in paths:
        try:
            termination, seconds = warm(path, args.samples)
        except ConfigError as error:
            print(f"error: {path}: {error}", file=sys.stderr)
            return 1
        print(f"{pad}{path.name}: {args.samples} samples ({termination}) in {seconds:.1f} s", file=sys.stderr)
    if args.build_library:
        return 0 if kernel_library.build(lambda line: say(pad, line), args.library_workers) else 1
    if not INTERPRETED and not args.no_library:
        again([*arguments, "--build-library"])
    for stale in kernel_cache.prune_stale_caches():
        print(f"{pad}removed the stale cache {stale} (other sources)", file=sys.stderr)
    if not INTERPRETED:
        kernel_cache.mark_warm()
    print(f"{pad}{len(paths)} scenarios warmed in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
