"""Command line of the in-process runner: one scenario, the paper's set, a sensitivity study or a sweep."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from adaptive_force_control.analysis.claims import PAPER_SCENARIOS, RunData, evaluate_claims, run_data
from adaptive_force_control.analysis.metrics import compute_metrics
from adaptive_force_control.analysis.report import claims_table, render_report
from adaptive_force_control.analysis.results_io import write_json, write_series_csv
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import PLANT_ENGINES, build_model, true_parameters
from adaptive_force_control.configuration.scenario import Scenario, load_scenario, override_scenario
from adaptive_force_control.runners.experiment import RunResult, run, run_many, stderr_progress

#: the choices Section 4 leaves open, each as a change to the default scenario
SENSITIVITY_VARIANTS: dict[str, dict[str, dict[str, Any]]] = {
    "default (elbow up, sgn(0) = 0, lambda(0) = 0)": {},
    "elbow down": {"plant": {"elbow": "down"}},
    "sgn(0) holds the last direction": {"controller": {"sign_at_rest": "hold"}},
    "preloaded: lambda(0) = lambda_d(0) = -10 N": {"plant": {"initial_normal_force": [-10.0]}},
    "mu_hat(0) = 0.1": {"controller": {"initial_friction": [0.1]}},
}


def _with_overrides(scenario: Scenario, overrides: dict[str, dict[str, Any]], duration: float | None) -> Scenario:
    changes = dict(overrides)
    if duration is not None:
        changes["experiment"] = {**changes.get("experiment", {}), "duration": duration}
    return override_scenario(scenario, changes) if changes else scenario


def _write_run(scenario: Scenario, result: RunResult, out_dir: Path, figures: bool) -> dict[str, Any]:
    """metrics.json, timeseries.csv and the single-run figures of one run."""
    metrics = compute_metrics(result.series, scenario.experiment["divergence_threshold"], result.fault_time)
    metrics.update(
        scenario=scenario.name,
        termination=result.termination,
        termination_message=result.message,
        friction_reversal_times=result.reversals,
    )
    write_json(metrics, out_dir / "metrics.json")
    write_series_csv(result.series, out_dir / "timeseries.csv")
    write_json(
        {
            "plant": scenario.plant,
            "trajectory": scenario.trajectory,
            "adaptive_controller": scenario.controller,
            "experiment": scenario.experiment,
        },
        out_dir / "parameters.json",
    )
    if figures:
        from adaptive_force_control.analysis.figures import plot_run

        plot_run(
            result.series,
            out_dir,
            title=scenario.name,
            true_parameters=list(true_parameters(scenario.plant, build_model(scenario.plant))),
            true_friction=scenario.plant["friction"],
        )
    return metrics


def _paper_scenarios(directory: Path, duration: float | None, overrides: dict | None = None) -> list[Scenario]:
    return [
        _with_overrides(load_scenario(directory / f"{name}.yaml"), overrides or {}, duration)
        for name in PAPER_SCENARIOS
    ]


def run_single(args: argparse.Namespace) -> int:
    engine = {"plant": {"engine": args.engine}} if args.engine else {}
    scenario = _with_overrides(load_scenario(args.scenario), engine, args.duration)
    out_dir = args.out or Path("out") / scenario.name
    result = run(scenario, progress=None if args.quiet else stderr_progress(scenario.name))
    metrics = _write_run(scenario, result, out_dir, not args.no_figures)
    print(
        f"{scenario.name}: {result.termination}; rms e_p = {metrics['rms_e_p']:.3e} m, "
        f"rms e_f = {metrics['rms_e_f']:.3f} N; results in {out_dir}"
    )
    if result.message:
        print(f"{scenario.name}: {result.message}", file=sys.stderr)
    return 0


def run_paper(args: argparse.Namespace) -> int:
    scenarios = _paper_scenarios(args.scenarios_dir, args.duration)
    results = run_many(scenarios, args.quiet)
    out_dir = args.out or Path("out") / "paper"
    metrics = {
        scenario.name: _write_run(scenario, result, out_dir / scenario.name, not args.no_figures)
        for scenario, result in zip(scenarios, results, strict=True)
    }
    data = {result.scenario: run_data(result.series, result.reversals, result.fault_time) for result in results}
    claims = evaluate_claims(data, np.array(scenarios[0].plant["parameters"]))
    figures: list[str] = []
    if not args.no_figures:
        from adaptive_force_control.analysis.figures import plot_comparisons

        paths = plot_comparisons({result.scenario: result.series for result in results}, out_dir)
        figures = [path.name for path in paths]
    notes = {result.scenario: result.message for result in results}
    (out_dir / "report.md").write_text(render_report(metrics, claims, notes, figures))
    write_json({claim.key: dataclasses.asdict(claim) for claim in claims}, out_dir / "claims.json")
    for claim in claims:
        print(f"[{'reproduced' if claim.reproduced else 'NOT reproduced'}] {claim.statement}: {claim.evidence}")
    print(f"{sum(c.reproduced for c in claims)} of {len(claims)} claims reproduced; report: {out_dir / 'report.md'}")
    return 0


def run_sensitivity(args: argparse.Namespace) -> int:
    out_dir = args.out or Path("out") / "sensitivity"
    lines = ["# How much the choices Section 4 leaves open change the results", ""]
    for label, overrides in SENSITIVITY_VARIANTS.items():
        print(f"sensitivity: {label}", file=sys.stderr)
        scenarios = _paper_scenarios(args.scenarios_dir, args.duration, overrides)
        results = run_many(scenarios, quiet=True)
        data: dict[str, RunData] = {
            result.scenario: run_data(result.series, result.reversals, result.fault_time) for result in results
        }
        claims = evaluate_claims(data, np.array(scenarios[0].plant["parameters"]))
        reproduced = sum(claim.reproduced for claim in claims)
        lines += [f"## {label}: {reproduced} of {len(claims)} claims reproduced", "", *claims_table(claims), ""]
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sensitivity.md").write_text("\n".join(lines))
    print(f"sensitivity study: {out_dir / 'sensitivity.md'}")
    return 0


def run_sweep_file(args: argparse.Namespace) -> int:
    """--sweep: every cell of the sweep file, then sweep.csv, sweep.json and sweep_map.png."""
    from adaptive_force_control.sweeps.definition import load_sweep
    from adaptive_force_control.sweeps.engines import ClusterUnavailableError, open_engine
    from adaptive_force_control.sweeps.outputs import write_sweep_csv, write_sweep_json
    from adaptive_force_control.sweeps.progress import ProgressBar, SilentProgress
    from adaptive_force_control.sweeps.rows import METRICS, status_counts
    from adaptive_force_control.sweeps.sweep import SweepInterruptedError, run_sweep

    definition = load_sweep(args.sweep)
    metric = args.metric or definition.metric
    if metric not in METRICS:
        raise ConfigError(f"--metric: must be one of {list(METRICS)}, got {metric!r}")
    if args.engine:
        raise ConfigError("--engine does not apply to --sweep: set plant_sim.engine in the sweep file or its scenario")
    if args.cluster and args.workers:
        raise ConfigError("--workers sets the local process pool; a --cluster has its own workers")
    out_dir = args.out or Path("out") / f"sweep_{definition.name}"

    progress = SilentProgress if args.quiet else ProgressBar
    try:
        with open_engine(args.workers, args.cluster) as engine:
            result = run_sweep(definition, engine, progress, args.duration)
    except ClusterUnavailableError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except SweepInterruptedError as error:
        print(f"sweep {definition.name}: {error}", file=sys.stderr)
        return 130
    write_sweep_csv(result, out_dir / "sweep.csv")
    write_sweep_json(result, out_dir / "sweep.json")
    figure = None
    if not args.no_figures:
        from adaptive_force_control.sweeps.figure import plot_sweep

        figure = plot_sweep(result, metric, out_dir)
        if figure is None:
            print(f"sweep {definition.name}: no map for a grid of more than two axes", file=sys.stderr)
    counts = ", ".join(f"{count} {status}" for status, count in status_counts(result.rows).items())
    print(
        f"sweep {definition.name}: {len(result.rows)} cells of {result.duration:g} s ({counts}) in "
        f"{result.wall_time:.1f} s on {result.engine}; results in {out_dir}"
    )
    if not result.complete:
        print(f"sweep {definition.name}: interrupted; the cells not run are marked 'not run'", file=sys.stderr)
        return 130
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="experiment",
        description="Run the adaptive motion/force controller against the simulated plant in one process "
        "(no ROS graph) and write metrics.json, timeseries.csv and figures; or run a sweep file's cells (--sweep).",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--paper", action="store_true", help="run every Section 4 scenario and write report.md")
    mode.add_argument(
        "--sensitivity", action="store_true", help="rerun the paper set under each choice the paper leaves open"
    )
    mode.add_argument(
        "--sweep",
        type=Path,
        metavar="FILE",
        help="run every cell of a sweep file (a grid or a list of scenario overrides) on all cores and write "
        "sweep.csv, sweep.json and sweep_map.png (default out/sweep_<name>; docs/sweeps.md)",
    )
    parser.add_argument(
        "--in-process", action="store_true", help="accepted for symmetry with run.sh; this runner is always in-process"
    )
    parser.add_argument(
        "--scenario", type=Path, default=Path("config/scenarios/baseline.yaml"), help="scenario parameter file"
    )
    parser.add_argument(
        "--scenarios-dir", type=Path, default=Path("config/scenarios"), help="where --paper finds its scenarios"
    )
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/<scenario>)")
    parser.add_argument("--duration", type=float, default=None, help="override the simulated time (s)")
    parser.add_argument(
        "--engine",
        choices=PLANT_ENGINES,
        default=None,
        help="the plant's physics: rigid, or mujoco (a URDF arm on a plane); default: the scenario's",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="--sweep: worker processes (default: every core; 1: this process)"
    )
    parser.add_argument(
        "--metric", default=None, help="--sweep: the metric of the map (default: the sweep file's, else rms_e_f)"
    )
    parser.add_argument(
        "--cluster",
        default=None,
        metavar="ADDRESS",
        help="--sweep: run the cells on the Dask cluster at this scheduler address (needs the distributed package)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.duration is not None and args.duration <= 0.0:
        print("error: --duration must be positive", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print("error: --workers must be at least 1", file=sys.stderr)
        return 2
    try:
        if args.paper:
            return run_paper(args)
        if args.sensitivity:
            return run_sensitivity(args)
        if args.sweep:
            return run_sweep_file(args)
        return run_single(args)
    except ConfigError as error:
        print(f"configuration error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
