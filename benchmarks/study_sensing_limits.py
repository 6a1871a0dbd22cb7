"""Where the loop's limits are under realistic sensing: in-process scenario sweeps, printed as tables.

    python benchmarks/study_sensing_limits.py [--seeds N] [--gf1-duration S] [--baseline-duration S]
                                              [--cutoffs HZ ...] [--workers N]

(a) The G_f = 1 instability onset (config/scenarios/gf_1.yaml) against the force-noise std,
    without and with the controller's force filter: onset = the first sample with the
    controller's |e_f| above the scenario's divergence threshold, or the plant stopping the
    run (contact lost), whichever is first (as metrics.compute_metrics and the claims measure
    it); median and range over the seeds.
(b) The baseline (config/scenarios/baseline.yaml): rms e_f, rms e_p (the plant's true errors,
    not the measured ones) and whether it stayed stable, against force noise x measurement
    delay, against joint-velocity noise, and against force noise x filter cutoff.
Every run is in-process (the same code as the ROS graph in lockstep) and runs in parallel.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from adaptive_force_control.analysis.metrics import compute_metrics, error_metrics
from adaptive_force_control.configuration.scenario import Scenario, load_scenario, override_scenario
from adaptive_force_control.runners.experiment import RunResult, run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
FORCE_NOISE = (0.0, 0.01, 0.1, 0.3, 1.0, 3.0)  # N, std per sensor-frame component
DELAYS = (0, 1, 2, 3)  # samples
VELOCITY_NOISE = (0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1)  # rad/s


@dataclass(frozen=True)
class Case:
    """One run of the study: which table it belongs to, its coordinates there, and its scenario."""

    table: str
    key: tuple
    seed: int
    scenario: Scenario


@dataclass(frozen=True)
class Outcome:
    case: Case
    onset: float | None  # divergence time (s), None: stayed below the threshold
    rms_e_f: float | None  # true, N
    rms_e_p: float | None  # true, m
    simulated: float  # s


def scenario(name: str, duration: float, plant: dict, controller: dict) -> Scenario:
    base = load_scenario(SCENARIOS / f"{name}.yaml")
    return override_scenario(base, {"experiment": {"duration": duration}, "plant": plant, "controller": controller})


def evaluate(case: Case) -> Outcome:
    result: RunResult = run(case.scenario)
    threshold = case.scenario.experiment["divergence_threshold"]
    metrics = compute_metrics(result.series, threshold, result.fault_time)
    errors = result.truth or result.series  # without sensing the measured errors are the true ones
    true = error_metrics(result.time, errors["motion_error"], errors["force_error"])
    simulated = float(result.time[-1]) if result.time.size else 0.0
    return Outcome(case, metrics["divergence_time"], true["rms_e_f"], true["rms_e_p"], simulated)


def cases(args: argparse.Namespace) -> list[Case]:
    out: list[Case] = []
    for noise in FORCE_NOISE:
        for cutoff in (0.0, *args.cutoffs):
            for seed in range(args.seeds):
                sc = scenario(
                    "gf_1",
                    args.gf1_duration,
                    {"sensing.force_noise": noise, "sensing.seed": seed},
                    {"force_filter_cutoff": cutoff},
                )
                out.append(Case("gf1", (noise, cutoff), seed, sc))
    for noise in (0.0, 0.1, 1.0, 3.0):
        for delay in DELAYS:
            plant = {"sensing.force_noise": noise, "sensing.delay": delay}
            out.append(Case("delay", (noise, delay), 0, scenario("baseline", args.baseline_duration, plant, {})))
        for cutoff in args.cutoffs:
            plant = {"sensing.force_noise": noise}
            controller = {"force_filter_cutoff": cutoff}
            sc = scenario("baseline", args.baseline_duration, plant, controller)
            out.append(Case("filter", (noise, cutoff), 0, sc))
    for noise in VELOCITY_NOISE:
        plant = {"sensing.velocity_noise": noise}
        out.append(Case("velocity", (noise,), 0, scenario("baseline", args.baseline_duration, plant, {})))
    return out


def run_all(all_cases: list[Case], workers: int) -> list[Outcome]:
    outcomes: list[Outcome] = []
    started = time.monotonic()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(evaluate, case): case for case in all_cases}
        for done, future in enumerate(as_completed(futures), start=1):
            outcome = future.result()
            outcomes.append(outcome)
            case = outcome.case
            onset = "stable" if outcome.onset is None else f"onset {outcome.onset:.3f} s"
            print(
                f"[{done}/{len(all_cases)} {time.monotonic() - started:5.1f} s] {case.table} {case.key} "
                f"seed {case.seed}: {onset}",
                file=sys.stderr,
                flush=True,
            )
    return outcomes


def _onset_cell(onsets: list[float | None], duration: float) -> str:
    if all(onset is None for onset in onsets):
        return f"stable to {duration:g} s"
    values = [duration if onset is None else onset for onset in onsets]
    stable = sum(onset is None for onset in onsets)
    cell = f"{statistics.median(values):.3f} ({min(values):.3f}-{max(values):.3f})"
    return cell + (f", {stable} stable" if stable else "")


def _error_cell(outcome: Outcome) -> str:
    verdict = "stable" if outcome.onset is None else f"unstable at {outcome.onset:.3f} s"
    return f"{outcome.rms_e_f:.3f} / {outcome.rms_e_p * 1e3:.4f} / {verdict}"


def print_tables(outcomes: list[Outcome], args: argparse.Namespace) -> None:
    by_table: dict[str, dict[tuple, list[Outcome]]] = {}
    for outcome in outcomes:
        by_table.setdefault(outcome.case.table, {}).setdefault(outcome.case.key, []).append(outcome)
    cutoffs = (0.0, *args.cutoffs)
    print(f"\n(a) G_f = 1: instability onset (s), median (range) over {args.seeds} seeds, {args.gf1_duration:g} s runs")
    header = ["force noise std (N)"] + ["no filter" if c == 0.0 else f"filter {c:g} Hz" for c in cutoffs]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for noise in FORCE_NOISE:
        cells = [_onset_cell([o.onset for o in by_table["gf1"][(noise, c)]], args.gf1_duration) for c in cutoffs]
        print(f"| {noise:g} | " + " | ".join(cells) + " |")
    duration = args.baseline_duration
    print(f"\n(b1) baseline, {duration:g} s: true rms e_f (N) / rms e_p (mm) / stable, force noise x delay")
    header = ["force noise std (N)"] + [f"delay {d} ({d * 5} ms)" for d in DELAYS]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for noise in (0.0, 0.1, 1.0, 3.0):
        print(f"| {noise:g} | " + " | ".join(_error_cell(by_table["delay"][(noise, d)][0]) for d in DELAYS) + " |")
    print(f"\n(b2) baseline, {duration:g} s: true rms e_f (N) / rms e_p (mm) / stable, joint-velocity noise")
    print("| velocity noise std (rad/s) | rms e_f / rms e_p / stable |\n|---|---|")
    for noise in VELOCITY_NOISE:
        print(f"| {noise:g} | {_error_cell(by_table['velocity'][(noise,)][0])} |")
    print(f"\n(b3) baseline, {duration:g} s: true rms e_f (N) / rms e_p (mm) / stable, force noise x force filter")
    header = ["force noise std (N)"] + ["no filter" if c == 0.0 else f"filter {c:g} Hz" for c in cutoffs]
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for noise in (0.0, 0.1, 1.0, 3.0):
        cells = [_error_cell(by_table["delay"][(noise, 0)][0])]
        cells += [_error_cell(by_table["filter"][(noise, c)][0]) for c in args.cutoffs]
        print(f"| {noise:g} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds per G_f = 1 cell (default 3)")
    parser.add_argument("--gf1-duration", type=float, default=4.0, help="simulated s of each G_f = 1 run (default 4)")
    parser.add_argument(
        "--baseline-duration", type=float, default=10.0, help="simulated s of each baseline run (default 10)"
    )
    parser.add_argument(
        "--cutoffs", type=float, nargs="+", default=[10.0, 30.0], help="force filter cutoffs (Hz; default 10 30)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel processes (default: cores)")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.workers < 1 or min(args.cutoffs) <= 0.0:
        parser.error("--seeds and --workers must be at least 1, --cutoffs positive")
    all_cases = cases(args)
    print(f"{len(all_cases)} in-process runs on {args.workers} worker(s) ...", file=sys.stderr, flush=True)
    started = time.monotonic()
    outcomes = run_all(all_cases, args.workers)
    print_tables(outcomes, args)
    print(f"\n{len(all_cases)} runs in {time.monotonic() - started:.0f} s wall", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
