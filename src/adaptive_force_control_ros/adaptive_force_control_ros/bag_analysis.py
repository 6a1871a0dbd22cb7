"""Analyse a recorded run from its MCAP file alone: no ROS runtime, no installed messages.

Messages are decoded with mcap-ros2-support from the definitions stored in the file. The
controller's ~/signals and ~/estimates (stamped, element-named vectors) and /joint_states
are aligned by stamp into the same time series the in-process runner produces, and the
same metrics and figures are computed from them. Time is counted from the start of the
motion (the /reference header stamp), so a bag stamped on a robot's or the system's clock
reads like a simulated one. Where the bag holds the simulator's ~/ground_truth, the
plant's true errors against the recorded reference are computed too (``true_*`` metrics).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
from mcap_ros2.reader import read_ros2_messages

from adaptive_force_control.metrics import compute_metrics, error_metrics
from adaptive_force_control.reference_trajectory import NS, ReferenceBuffer
from adaptive_force_control.results_io import write_json, write_series_csv

from .reference_conversion import reference_from_message, stamp_ns

#: rcl_interfaces/msg/Log levels at or above which a plant log line explains an early end
_ERROR_LEVEL = 40

# (series name, signal prefix) taken from ~/signals, one column per element with that prefix
_SIGNAL_SERIES = (
    ("torque", "torque."),
    ("motion", "motion."),
    ("motion_velocity", "motion_velocity."),
    ("motion_reference", "motion_reference."),
    ("motion_velocity_reference", "motion_velocity_reference."),
    ("normal_force", "normal_force."),
    ("normal_force_reference", "normal_force_reference."),
    ("contact_force", "contact_force."),
    ("motion_error", "motion_error."),
    ("force_error", "force_error."),
    ("sliding_vector", "sliding_vector."),
)


def _stamp_ns(msg: Any) -> int:
    return stamp_ns(msg.header.stamp)


def _columns(names: list[str], prefix: str) -> list[int]:
    return [i for i, name in enumerate(names) if name.startswith(prefix)]


class BagContents:
    """The messages of one run that the analysis needs, keyed by stamp (ns)."""

    def __init__(self, path: Path, controller: str, plant: str):
        self.signals: dict[int, list[float]] = {}
        self.estimates: dict[int, list[float]] = {}
        self.states: dict[int, tuple[list[str], list[float], list[float]]] = {}
        self.references: list[Any] = []  # /reference messages in recorded order
        self.ground_truth: dict[int, list[float]] = {}
        self.ground_truth_names: list[str] = []
        self.signal_names: list[str] = []
        self.plant_errors: list[str] = []
        self.topic_counts: dict[str, int] = {}
        signals_topic, estimates_topic = f"{controller}/signals", f"{controller}/estimates"
        for message in read_ros2_messages(str(path)):
            topic = message.channel.topic
            self.topic_counts[topic] = self.topic_counts.get(topic, 0) + 1
            msg = message.ros_msg
            if topic == signals_topic:
                self.signal_names = list(msg.name)
                self.signals[_stamp_ns(msg)] = list(msg.position)
            elif topic == estimates_topic:
                self.estimates[_stamp_ns(msg)] = list(msg.position)
            elif topic == "/joint_states":
                self.states[_stamp_ns(msg)] = (list(msg.name), list(msg.position), list(msg.velocity))
            elif topic == "/reference":
                self.references.append(msg)
            elif topic == f"/{plant.lstrip('/')}/ground_truth":
                self.ground_truth_names = list(msg.name)
                self.ground_truth[_stamp_ns(msg)] = list(msg.position)
            elif topic == "/rosout" and msg.name == plant.lstrip("/") and msg.level >= _ERROR_LEVEL:
                self.plant_errors.append(msg.msg)


def series_from_bag(
    path: Path, controller: str = "/adaptive_controller", plant: str = "plant_sim"
) -> tuple[dict[str, np.ndarray], BagContents]:
    """The run's time series, one row per sample the controller computed from the motion's start on."""
    contents = BagContents(path, controller, plant)
    start = motion_start_ns(contents) if contents.signals else 0
    stamps = sorted(stamp for stamp in contents.signals if stamp >= start)
    if not stamps:
        raise ValueError(f"{path}: no {controller}/signals messages: was the controller running and recorded?")
    names = contents.signal_names
    values = np.array([contents.signals[s] for s in stamps])
    series: dict[str, np.ndarray] = {"time": (np.array(stamps) - start) / NS}
    joints = [name.removeprefix("torque.") for name in names if name.startswith("torque.")]
    for key, prefix in _SIGNAL_SERIES:
        series[key] = values[:, _columns(names, prefix)]
    if contents.states:
        positions, velocities = [], []
        for stamp in stamps:
            state_names, position, velocity = contents.states[stamp]
            order = [state_names.index(joint) for joint in joints]
            positions.append([position[i] for i in order])
            velocities.append([velocity[i] for i in order])
        series["q"], series["qd"] = np.array(positions), np.array(velocities)
    estimates = np.array([contents.estimates[s] for s in stamps])
    m = series["normal_force"].shape[1]
    series["parameter_estimate"] = estimates[:, :-m]
    series["friction_estimate"] = estimates[:, -m:]
    series["q_sigma_min"] = values[:, names.index("q_sigma_min")]
    return series, contents


def motion_start_ns(contents: BagContents) -> int:
    """The stamp the motion started at: the first /reference header (else the first sample's stamp)."""
    if contents.references:
        return _stamp_ns(contents.references[0])
    return min(contents.signals)


def true_errors(contents: BagContents) -> dict[str, np.ndarray] | None:
    """The plant's true e_p and e_f at each ~/ground_truth sample the recorded reference covers."""
    names = contents.signal_names
    constraints = [n.removeprefix("normal_force.") for n in names if n.startswith("normal_force.")]
    motions = [n.removeprefix("motion.") for n in names if n.startswith("motion.")]
    if not contents.ground_truth or not contents.references:
        return None
    references = ReferenceBuffer(keep=len(contents.references))
    for msg in contents.references:
        references.add(reference_from_message(msg, constraints, motions))
    truth = contents.ground_truth_names
    motion_columns = [truth.index(f"motion.{p}") for p in motions]
    force_columns = [truth.index(f"normal_force.{c}") for c in constraints]
    rows = {"time": [], "motion_error": [], "force_error": []}
    start = motion_start_ns(contents)
    for stamp in sorted(s for s in contents.ground_truth if s >= start):
        reference = references.sample(stamp)
        if reference is None:
            continue
        values = np.array(contents.ground_truth[stamp])
        rows["time"].append((stamp - start) / NS)
        rows["motion_error"].append(values[motion_columns] - reference.motion)
        rows["force_error"].append(values[force_columns] - reference.normal_force)
    return {key: np.array(value) for key, value in rows.items()} if rows["time"] else None


def analyse(
    bag: Path,
    out_dir: Path,
    duration: float | None,
    divergence_threshold: float,
    figures: bool,
    true_parameters: list[float] | None = None,
    true_friction: list[float] | None = None,
) -> dict[str, Any]:
    """metrics.json, timeseries.csv and figures of a recorded run, from the bag alone."""
    series, contents = series_from_bag(bag)
    t = series["time"]
    sample_time = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    # (a free-running driver's last sample may fall up to one jittered period before the end)
    ended_early = duration is not None and t[-1] < duration - 2.0 * sample_time
    metrics = compute_metrics(series, divergence_threshold, float(t[-1]) if ended_early else None)
    metrics.update(
        bag=str(bag),
        samples=len(t),
        topic_message_counts=contents.topic_counts,
        termination="ended early" if ended_early else "completed",
        termination_message=" | ".join(contents.plant_errors),
    )
    truth = true_errors(contents)
    if truth is not None:
        for key, value in error_metrics(truth["time"], truth["motion_error"], truth["force_error"]).items():
            metrics[f"true_{key}"] = value
        metrics["true_samples"] = len(truth["time"])
    write_json(metrics, out_dir / "metrics.json")
    write_series_csv(series, out_dir / "timeseries.csv")
    if figures:
        from adaptive_force_control.figures import plot_run

        plot_run(series, out_dir, title=bag.stem, true_parameters=true_parameters, true_friction=true_friction)
    return metrics


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--rerun" in argv:
        from .bag_rerun import main as rerun_main

        return rerun_main([arg for arg in argv if arg != "--rerun"])
    parser = argparse.ArgumentParser(
        prog="analyze_bag", description="Metrics and figures of a recorded run, computed from its MCAP file alone."
    )
    parser.add_argument(
        "--rerun",
        action="store_true",
        help="re-run the controller core on the bag's inputs, open loop (options: analyze_bag --rerun --help)",
    )
    parser.add_argument("bag", type=Path, help="the run's .mcap file")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the bag's folder)")
    parser.add_argument(
        "--duration", type=float, default=None, help="planned simulated time (s): a shorter run ended early"
    )
    parser.add_argument("--divergence-threshold", type=float, default=50.0, help="|e_f| (N) that counts as diverged")
    parser.add_argument("--scenario", type=Path, default=None, help="scenario file: true beta and mu for the figures")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    args = parser.parse_args(argv)
    if not args.bag.is_file():
        print(f"error: {args.bag}: no such file", file=sys.stderr)
        return 2
    true_parameters = true_friction = None
    if args.scenario is not None:
        from adaptive_force_control.scenario import load_scenario

        scenario = load_scenario(args.scenario)
        true_parameters, true_friction = scenario.plant["parameters"], scenario.plant["friction"]
    try:
        metrics = analyse(
            args.bag,
            args.out or args.bag.parent,
            args.duration,
            args.divergence_threshold,
            not args.no_figures,
            true_parameters,
            true_friction,
        )
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(
        f"{args.bag}: {metrics['samples']} samples, rms e_p = {metrics['rms_e_p']:.3e} m, "
        f"rms e_f = {metrics['rms_e_f']:.3f} N, diverged: {metrics['diverged']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
