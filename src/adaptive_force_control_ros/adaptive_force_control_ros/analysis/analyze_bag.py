"""``analyze_bag``: recorded runs analysed from their MCAP files alone, one bag or several compared.

    analyze_bag run.mcap --out DIR                 one bag's metrics.json, timeseries.csv, figures
    analyze_bag A.mcap B.mcap --out DIR            each bag in DIR/<label>/, and their comparison in DIR
    analyze_bag --rerun run.mcap --out DIR ...     the controller re-run on the bag's inputs (bag_rerun)

Exit status 0 when analysed, 2 with the reason on an unusable argument or bag.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from adaptive_force_control_ros.analysis.bag_analysis import (
    Analysis,
    PlantTruth,
    analyse,
    truth_from_bag,
    truth_from_scenario,
)
from adaptive_force_control_ros.analysis.bag_comparison import check_labels, default_labels, write_comparison


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="analyze_bag",
        description="Metrics and figures of recorded runs, computed from their MCAP files alone. One bag: its "
        "analysis. Two or more: each one's analysis in OUT/<label>/, and their comparison in OUT.",
    )
    parser.add_argument("bags", type=Path, nargs="+", metavar="bag", help="a run's .mcap file")
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (one bag: default the bag's folder; required to compare)"
    )
    parser.add_argument(
        "--rerun",
        action="store_true",
        help="re-run the controller core on one bag's inputs, open loop (its options: analyze_bag --rerun --help)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, help="planned simulated time (s): a shorter run ended early"
    )
    parser.add_argument("--divergence-threshold", type=float, default=50.0, help="|e_f| (N) that counts as diverged")
    parser.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="scenario file: the true beta and mu (default: the plant_sim parameters recorded in each bag)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    comparison = parser.add_argument_group("comparing two or more bags")
    comparison.add_argument(
        "--labels", nargs="+", default=None, help="one name per bag (default: the bag's folder name, made unique)"
    )
    return parser


def _check_files(args: argparse.Namespace) -> None:
    given = [*args.bags, *([args.scenario] if args.scenario is not None else [])]
    missing = [str(path) for path in given if not path.is_file()]
    if missing:
        raise ValueError(f"{', '.join(missing)}: no such file")


def _print_summary(bag: Path, metrics: dict[str, Any]) -> None:
    """One line of results, then what was not made and why."""
    print(
        f"{bag}: {metrics['samples']} samples, rms e_p = {metrics['rms_e_p']:.3e} m, "
        f"rms e_f = {metrics['rms_e_f']:.3f} N, diverged: {metrics['diverged']}"
    )
    for entry in metrics["not_made"]:
        print(f"  not made: {entry['item']}: {entry['reason']}")


def _analyse_bag(args: argparse.Namespace, bag: Path, out_dir: Path, truth: PlantTruth | None) -> Analysis:
    """One bag's analysis into out_dir, its true values from ``truth`` else from the bag; summary printed."""
    analysis = analyse(
        bag, out_dir, args.duration, args.divergence_threshold, not args.no_figures, truth or truth_from_bag(bag)
    )
    _print_summary(bag, analysis.metrics)
    return analysis


def _analyse_one(args: argparse.Namespace, truth: PlantTruth | None) -> int:
    """The analysis of one bag in --out (default: the bag's folder)."""
    if args.labels is not None:
        raise ValueError("--labels names the runs of a comparison: give two or more bags")
    _analyse_bag(args, args.bags[0], args.out or args.bags[0].parent, truth)
    return 0


def _compare(args: argparse.Namespace, truth: PlantTruth | None) -> int:
    """Each bag's analysis in OUT/<label>/, and their comparison in OUT."""
    if args.out is None:
        raise ValueError(f"comparing {len(args.bags)} bags needs --out DIR")
    if args.labels is not None:
        check_labels(args.labels, len(args.bags))
    labels = args.labels or default_labels(args.bags)
    analyses = {
        label: _analyse_bag(args, bag, args.out / label, truth) for label, bag in zip(labels, args.bags, strict=True)
    }
    series = None if args.no_figures else {label: analysis.series for label, analysis in analyses.items()}
    write_comparison({label: analysis.metrics for label, analysis in analyses.items()}, args.out, series)
    print(f"comparison of {len(labels)} runs: {args.out / 'comparison.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """analyze_bag: exit 0 when analysed, 2 with the reason on an unusable argument or bag."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--rerun" in argv:
        from adaptive_force_control_ros.analysis.bag_rerun import main as rerun_main

        return rerun_main([arg for arg in argv if arg != "--rerun"])
    args = _parser().parse_args(argv)
    try:
        _check_files(args)
        truth = truth_from_scenario(args.scenario) if args.scenario is not None else None
        mode = _analyse_one if len(args.bags) == 1 else _compare
        return mode(args, truth)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
