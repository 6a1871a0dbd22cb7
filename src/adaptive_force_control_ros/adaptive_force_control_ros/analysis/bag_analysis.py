"""Analyse a recorded run from its MCAP file alone: no ROS runtime, no installed messages.

Messages are decoded with mcap-ros2-support from the definitions stored in the file. The
controller's ~/signals and ~/estimates (stamped, element-named vectors) and /joint_states
are aligned by stamp into the same time series the in-process runner produces, and the
same metrics and figures are computed from them. Time is counted from the start of the
motion (the /reference header stamp), so a bag stamped on a robot's or the system's clock
reads like a simulated one. Where the bag holds the simulator's ~/ground_truth, the
plant's true errors against the recorded reference are computed too (``true_*`` metrics);
with the plant's true beta and mu (a scenario file, else the plant simulator's parameters
recorded in the bag) the final estimates' errors. What a bag does not allow (a robot's has
no ground truth) is listed with the reason under ``not_made``.

Two or more bags are each analysed into their own folder and compared (``bag_comparison``);
the command line is ``analyze_bag``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.exceptions import McapError
from mcap_ros2.reader import read_ros2_messages

from adaptive_force_control.analysis.metrics import compute_metrics, error_metrics, estimate_errors
from adaptive_force_control.analysis.results_io import write_json, write_series_csv
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, PLANT_NODE
from adaptive_force_control.control.loop_outputs import run_series, series_columns, series_joints
from adaptive_force_control.trajectories.reference_trajectory import NS, ReferenceBuffer
from adaptive_force_control_ros.bags.bag_parameters import node_parameters
from adaptive_force_control_ros.interface.message_values import reference_from_message, stamp_ns
from adaptive_force_control_ros.interface.topic_names import (
    ESTIMATES_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_STATES_TOPIC,
    REFERENCE_TOPIC,
    ROSOUT_TOPIC,
    SIGNALS_TOPIC,
    node_topic,
)

#: rcl_interfaces/msg/Log levels at or above which a plant log line explains an early end
_ERROR_LEVEL = 40


def _stamp_ns(msg: Any) -> int:
    return stamp_ns(msg.header.stamp)


class BagContents:
    """The messages of one run that the analysis needs, keyed by stamp (ns)."""

    def __init__(self, path: Path, controller: str, plant: str):
        self.signals: dict[int, list[float]] = {}
        self.estimates: dict[int, list[float]] = {}
        self.estimate_names: list[str] = []
        self.states: dict[int, tuple[list[str], list[float], list[float]]] = {}
        self.references: list[Any] = []  # /reference messages in recorded order
        self.ground_truth: dict[int, list[float]] = {}
        self.ground_truth_names: list[str] = []
        self.signal_names: list[str] = []
        self.plant_errors: list[str] = []
        self.topic_counts: dict[str, int] = {}
        signals_topic, estimates_topic = node_topic(controller, SIGNALS_TOPIC), node_topic(controller, ESTIMATES_TOPIC)
        for message in read_ros2_messages(str(path)):
            topic = message.channel.topic
            self.topic_counts[topic] = self.topic_counts.get(topic, 0) + 1
            msg = message.ros_msg
            if topic == signals_topic:
                self.signal_names = list(msg.name)
                self.signals[_stamp_ns(msg)] = list(msg.position)
            elif topic == estimates_topic:
                self.estimate_names = list(msg.name)
                self.estimates[_stamp_ns(msg)] = list(msg.position)
            elif topic == JOINT_STATES_TOPIC:
                self.states[_stamp_ns(msg)] = (list(msg.name), list(msg.position), list(msg.velocity))
            elif topic == REFERENCE_TOPIC:
                self.references.append(msg)
            elif topic == node_topic(plant, GROUND_TRUTH_TOPIC):
                self.ground_truth_names = list(msg.name)
                self.ground_truth[_stamp_ns(msg)] = list(msg.position)
            elif topic == ROSOUT_TOPIC and msg.name == plant.lstrip("/") and msg.level >= _ERROR_LEVEL:
                self.plant_errors.append(msg.msg)


def series_from_bag(
    path: Path, controller: str = f"/{CONTROLLER_NODE}", plant: str = PLANT_NODE
) -> tuple[dict[str, np.ndarray], BagContents]:
    """The run's time series, one row per sample the controller computed from the motion's start on."""
    try:
        contents = BagContents(path, controller, plant)
    except McapError as error:
        raise ValueError(f"{path}: not a readable MCAP file: {error}") from None
    _require_controller_topics(path, contents, controller)
    start = motion_start_ns(contents)
    stamps = sorted(stamp for stamp in contents.signals if stamp >= start)
    if not stamps:
        raise ValueError(f"{path}: no {controller}/signals message from the motion's start (first /reference) on")
    unmatched = sum(stamp not in contents.estimates for stamp in stamps)
    if unmatched:
        raise ValueError(
            f"{path}: {unmatched} of the {len(stamps)} {controller}/signals samples have no "
            f"{controller}/estimates message with their stamp"
        )
    names = contents.signal_names
    joints = series_joints(names)
    missing = (joints, [math.nan] * len(joints), [math.nan] * len(joints))  # a sample whose state was not recorded
    positions, velocities = [], []
    for stamp in stamps:
        state_names, position, velocity = contents.states.get(stamp, missing)
        order = [state_names.index(joint) for joint in joints]
        positions.append([position[i] for i in order])
        velocities.append([velocity[i] for i in order])
    series = run_series(
        (np.array(stamps) - start) / NS,
        positions,
        velocities,
        names,
        [contents.signals[s] for s in stamps],
        contents.estimate_names,
        [contents.estimates[s] for s in stamps],
    )
    if not contents.states:  # a bag without /joint_states: no q and dq/dt to show
        del series["q"], series["qd"]
    return series, contents


def _require_controller_topics(path: Path, contents: BagContents, controller: str) -> None:
    """Raise ValueError naming the controller's topics the bag holds no message of."""
    missing = [
        f"{controller}/{name}"
        for name, held in (("signals", contents.signals), ("estimates", contents.estimates))
        if not held
    ]
    if missing:
        raise ValueError(
            f"{path}: no {' and no '.join(missing)} messages: the analysis needs the controller's ~/signals "
            "and ~/estimates (was the controller running and recorded?)"
        )


def motion_start_ns(contents: BagContents) -> int:
    """The stamp the motion started at: the first /reference header (else the first sample's stamp)."""
    if contents.references:
        return _stamp_ns(contents.references[0])
    return min(contents.signals)


def true_errors(contents: BagContents) -> dict[str, np.ndarray] | None:
    """The plant's true e_p and e_f at each ~/ground_truth sample the recorded reference covers."""
    names = contents.signal_names
    constraints = [names[i].removeprefix("normal_force.") for i in series_columns(names, "normal_force")]
    motions = [names[i].removeprefix("motion.") for i in series_columns(names, "motion")]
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


@dataclass(frozen=True)
class PlantTruth:
    """The plant's true beta and mu, and where they were read."""

    parameters: list[float]
    friction: list[float]
    source: str


class Analysis(NamedTuple):
    """One bag's analysis: its metrics (as in metrics.json) and time series."""

    metrics: dict[str, Any]
    series: dict[str, np.ndarray]


def plant_true_parameters(plant: dict[str, Any]) -> list[float]:
    """The plant's true beta: its ``parameters``, or (parameters_source = description) its URDF's with the payload."""
    if plant.get("parameters_source", "list") != "description":
        return list(plant["parameters"])
    from adaptive_force_control.configuration.robot_builders import build_model, true_parameters

    return true_parameters(plant, build_model(plant)).tolist()


def truth_from_scenario(path: Path) -> PlantTruth:
    """The true beta and mu of a scenario file's plant_sim section."""
    from adaptive_force_control.configuration.scenario import load_scenario

    plant = load_scenario(path).plant
    return PlantTruth(plant_true_parameters(plant), list(plant["friction"]), f"scenario {path}")


def truth_from_bag(bag: Path, plant: str = PLANT_NODE) -> PlantTruth | None:
    """The true beta and mu from the plant simulator's parameters recorded in the bag, or None."""
    recorded = node_parameters(bag, plant) or {}
    if "parameters" not in recorded or "friction" not in recorded:
        return None
    return PlantTruth(plant_true_parameters(recorded), list(recorded["friction"]), f"bag ({plant} parameters)")


def _not_made(item: str, reason: str) -> dict[str, str]:
    return {"item": item, "reason": reason}


def _why_no_true_errors(contents: BagContents, plant: str) -> str:
    if not contents.ground_truth:
        return (
            f"the bag has no /{plant}/ground_truth (only the free-running simulator publishes it; a robot has "
            "none, and in lockstep the measurements are the plant's own values)"
        )
    if not contents.references:
        return "the bag has no /reference to compare the ground truth with"
    return f"no /{plant}/ground_truth sample lies within the recorded /reference"


def not_made(
    contents: BagContents, truth: PlantTruth | None, true_errors_made: bool, plant: str = PLANT_NODE
) -> list[dict[str, str]]:
    """What the analysis could not make from this bag, each with the reason."""
    items = []
    if not true_errors_made:
        items.append(_not_made("true motion and force errors (true_* metrics)", _why_no_true_errors(contents, plant)))
    if truth is None:
        items.append(
            _not_made(
                "estimates vs true parameters (true beta, mu in the figures; final_*_hat_error)",
                f"no true parameters (no {plant} parameters in the bag, no --scenario)",
            )
        )
    if not contents.states:
        items.append(_not_made("joint positions and velocities (q, qd)", "the bag has no /joint_states"))
    if not contents.references:
        items.append(
            _not_made("time from the motion's start", "the bag has no /reference: time counts from the first sample")
        )
    return items


def analyse(
    bag: Path,
    out_dir: Path,
    duration: float | None,
    divergence_threshold: float,
    figures: bool,
    truth: PlantTruth | None = None,
) -> Analysis:
    """metrics.json, timeseries.csv and figures of a recorded run, from the bag alone.

    ``truth`` (the plant's true beta and mu) adds the final estimates' errors and the true
    values in the figures; what the bag does not allow is listed under ``not_made``.
    """
    series, contents = series_from_bag(bag)
    t = series["time"]
    sample_interval = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    # (a free-running driver's last sample may fall up to one jittered period before the end)
    ended_early = duration is not None and t[-1] < duration - 2.0 * sample_interval
    metrics = compute_metrics(series, divergence_threshold, float(t[-1]) if ended_early else None)
    metrics.update(
        bag=str(bag),
        samples=len(t),
        sample_interval=sample_interval,
        topic_message_counts=contents.topic_counts,
        termination="ended early" if ended_early else "completed",
        termination_message=" | ".join(contents.plant_errors),
    )
    truth_errors = true_errors(contents)
    if truth_errors is not None:
        errors = error_metrics(truth_errors["time"], truth_errors["motion_error"], truth_errors["force_error"])
        metrics.update({f"true_{key}": value for key, value in errors.items()})
        metrics["true_samples"] = len(truth_errors["time"])
    if truth is not None:
        try:
            metrics.update(estimate_errors(metrics, truth.parameters, truth.friction))
        except ValueError as error:
            raise ValueError(f"{bag}: true values from {truth.source}: {error}") from None
        metrics.update(plant_beta=truth.parameters, plant_mu=truth.friction, plant_parameters_source=truth.source)
    metrics["not_made"] = not_made(contents, truth, truth_errors is not None)
    write_json(metrics, out_dir / "metrics.json")
    write_series_csv(series, out_dir / "timeseries.csv")
    if figures:
        from adaptive_force_control.analysis.figures import plot_run

        plot_run(
            series,
            out_dir,
            title=bag.stem,
            true_parameters=truth.parameters if truth else None,
            true_friction=truth.friction if truth else None,
        )
    return Analysis(metrics, series)
