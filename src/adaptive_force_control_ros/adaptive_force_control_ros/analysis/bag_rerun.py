"""Offline re-run ("what if"): the controller core fed a recorded run's inputs, open loop, without ROS.

The bag's joint states, wrenches and /reference messages go, in recorded (log-time) order
and with their log times as the node's clock, through the same ``ControlLoop`` the
controller node runs, built from the controller's parameters as the bag recorded them
(``bag_parameters``), or from a scenario file, with any ``--set`` changes on top. Run-time
parameter changes of the controller recorded on /parameter_events are applied at their
log time (unless ``--set`` fixes that key). The watchdog is checked every 10 ms of the
bag's clock, as the node's timer does. The bag is read with ``bags.bag_reading`` and its
messages decoded by ``bags.cdr_messages`` (no ROS runtime needed).

OPEN LOOP: the plant does not answer the re-run's commands. The states are the recorded
ones; a changed controller's commands are what it would have commanded at those states,
not the run it would have produced. With unchanged parameters the commands equal the
recorded ones (the ~/signals ``torque.*`` of each computed sample).

Writes ``rerun.csv`` (per sample: recorded and re-run (``new_*``) torque and estimates, and
the torque difference) and ``rerun.json`` (the summary), and prints the summary.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from adaptive_force_control.analysis.results_io import write_json, write_series_csv
from adaptive_force_control.configuration.controller_builders import build_control_loop
from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA
from adaptive_force_control.configuration.controller_updates import apply_parameter_changes
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, validate_node
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.control.control_loop import ControlLoop, InputTopics
from adaptive_force_control_ros.analysis.command_comparison import Samples, commanded_samples, compare
from adaptive_force_control_ros.bags.bag_parameters import node_parameters
from adaptive_force_control_ros.bags.bag_reading import Bag, BagError, open_bag
from adaptive_force_control_ros.bags.cdr_messages import Strings
from adaptive_force_control_ros.interface.message_values import joint_state_input, reference_from_cdr, wrench_input
from adaptive_force_control_ros.interface.topic_names import (
    JOINT_STATES_TOPIC,
    PARAMETER_EVENTS_TOPIC,
    REFERENCE_TOPIC,
    WRENCH_TOPIC,
)

TOPICS = InputTopics(JOINT_STATES_TOPIC, WRENCH_TOPIC, REFERENCE_TOPIC)
#: the topics the re-run reads and their types
INPUT_TYPES = {
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    WRENCH_TOPIC: "geometry_msgs/msg/WrenchStamped",
    REFERENCE_TOPIC: "trajectory_msgs/msg/JointTrajectory",
    PARAMETER_EVENTS_TOPIC: "rcl_interfaces/msg/ParameterEvent",
}
#: ns of the bag's clock between two watchdog checks (the node's WATCHDOG_PERIOD)
WATCHDOG_PERIOD_NS = 10_000_000
OPEN_LOOP_NOTE = (
    "OPEN LOOP: the plant does not answer the re-run's commands; the states are the recorded ones, so a "
    "changed controller's commands are what it would have commanded at those states, not the run it would "
    "have produced"
)
#: rcl_interfaces/msg/ParameterType -> the ParameterValue field holding the value
_PARAMETER_FIELDS = {
    1: "bool_value",
    2: "integer_value",
    3: "double_value",
    4: "string_value",
    5: "byte_array_value",
    6: "bool_array_value",
    7: "integer_array_value",
    8: "double_array_value",
    9: "string_array_value",
}


@dataclass
class RerunResult:
    """What the re-run computed."""

    samples: Samples = field(default_factory=Samples)
    commands: int = 0  # every torque the loop commanded (computed samples and safe answers)
    inputs: int = 0
    applied_changes: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    refused_changes: list[tuple[int, str]] = field(default_factory=list)
    rejected: dict[str, dict[str, int]] = field(default_factory=dict)
    compute_seconds: float = 0.0


def parameter_value(value: Any) -> Any:
    """A decoded rcl_interfaces/msg/ParameterValue as a Python value (None if not set)."""
    name = _PARAMETER_FIELDS.get(value.type)
    if name is None:
        return None
    content = getattr(value, name)
    return list(content) if name.endswith("_array_value") else content


def controller_parameters(bag: Path, controller: str, scenario: Path | None) -> tuple[dict[str, Any], str]:
    """The controller's parameters and where they came from: the scenario file if given, else the bag."""
    if scenario is not None:
        return dict(load_scenario(scenario).controller), f"scenario {scenario}"
    recorded = node_parameters(bag, controller)
    if recorded is None:
        raise ConfigError(
            f"{bag}: no recorded parameters of /{controller.lstrip('/')} (a bag recorded before self-describing "
            "bags, or the recorder could not ask the node); give --scenario FILE"
        )
    return {
        name: value for name, value in recorded.items() if name in CONTROLLER_NODE_SCHEMA
    }, f"the bag ({controller})"


def parse_settings(settings: list[str]) -> dict[str, Any]:
    """``name=value`` pairs, each value read as YAML (``force_gain=[0.04]``, ``adaptation=false``)."""
    changes: dict[str, Any] = {}
    for setting in settings:
        name, separator, text = setting.partition("=")
        if not separator or not name:
            raise ConfigError(f"--set {setting!r}: expected name=value, e.g. force_gain=[0.04]")
        if name not in CONTROLLER_NODE_SCHEMA:
            raise ConfigError(f"--set {name}: not a parameter of the controller (see docs/configuration.md)")
        try:
            changes[name] = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise ConfigError(f"--set {setting!r}: value is not valid YAML: {error}") from None
    return changes


def rerun(
    bag: Path | Bag, parameters: dict[str, Any], fixed: set[str], controller: str = f"/{CONTROLLER_NODE}"
) -> RerunResult:
    """Feed the bag's inputs to a fresh ControlLoop; collect what it commands at each computed sample."""
    params = validate_node(CONTROLLER_NODE, parameters, CONTROLLER_NODE_SCHEMA)
    loop = build_control_loop(params, TOPICS)
    result = RerunResult()
    node = "/" + controller.lstrip("/")
    next_watch = None
    started = time.perf_counter()
    bag = open_bag(bag) if not isinstance(bag, Bag) else bag
    decoders = {topic: bag.decoder(topic, type_name) for topic, type_name in INPUT_TYPES.items() if topic in bag.topics}
    if REFERENCE_TOPIC in decoders:
        decoders[REFERENCE_TOPIC] = bytes  # the CDR bytes, which the node's raw subscription takes too
    reference_strings: Strings = {}
    for message in bag.messages(list(decoders)):
        topic, msg, now = message.topic, decoders[message.topic](message.data), message.log_time_ns
        if topic == PARAMETER_EVENTS_TOPIC:
            if msg.node == node:
                params = apply_recorded_change(loop, params, msg, now, fixed, result)
            continue
        if next_watch is not None and now >= next_watch:
            if loop.watch(now) is not None:
                result.commands += 1
            next_watch = now + WATCHDOG_PERIOD_NS
        result.inputs += 1
        accept(loop, topic, msg, now, reference_strings)
        if topic == JOINT_STATES_TOPIC and next_watch is None:
            next_watch = now + WATCHDOG_PERIOD_NS
        answer = loop.compute(partial(int, now))
        if answer is None:
            continue
        result.commands += 1
        if answer.step is not None and answer.output is not None:
            result.samples.torque[answer.stamp_ns] = np.array(answer.torque)
            result.samples.estimates[answer.stamp_ns] = np.array(loop.estimates(answer))
    result.compute_seconds = time.perf_counter() - started
    result.rejected = loop.rejected
    return result


def accept(loop: ControlLoop, topic: str, msg: Any, now: int, reference_strings: Strings) -> None:
    """One recorded input into the loop, as the node's subscription callbacks give it (a reference as bytes)."""
    if topic == JOINT_STATES_TOPIC:
        loop.accept_state(joint_state_input(msg), now)
    elif topic == WRENCH_TOPIC:
        loop.accept_wrench(wrench_input(msg), now)
    else:
        convert = partial(reference_from_cdr, msg, loop.constraints, loop.motions, reference_strings)
        loop.accept_reference(convert, now)


def apply_recorded_change(
    loop: ControlLoop, params: dict[str, Any], event: Any, now: int, fixed: set[str], result: RerunResult
) -> dict[str, Any]:
    """A recorded run-time change of the controller's parameters, applied as the node applied it;
    the parameters in force afterwards."""
    changes = {
        parameter.name: parameter_value(parameter.value)
        for parameter in event.changed_parameters
        if parameter.name in CONTROLLER_NODE_SCHEMA and parameter.name not in fixed
    }
    if not changes:
        return params
    params, refusal = apply_parameter_changes(loop, params, changes)
    if refusal is None:
        result.applied_changes.append((now, changes))
    else:
        result.refused_changes.append((now, refusal))
    return params


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The re-run of one bag: files in the output folder, the summary returned."""
    parameters, source = controller_parameters(args.bag, args.controller, args.scenario)
    changes = parse_settings(args.set)
    parameters = {**parameters, **changes}
    bag = open_bag(args.bag)
    result = rerun(bag, parameters, set(changes), args.controller)
    recorded = commanded_samples(bag, args.controller)
    summary, series = compare(result.samples, recorded)
    samples = len(result.samples.torque)
    summary.update(
        bag=str(args.bag),
        open_loop=OPEN_LOOP_NOTE,
        parameters_from=source,
        changed_parameters=changes,
        recorded_runtime_changes_applied=[{"log_time_ns": t, "changes": c} for t, c in result.applied_changes],
        recorded_runtime_changes_refused=[{"log_time_ns": t, "reason": r} for t, r in result.refused_changes],
        rerun_samples=samples,
        recorded_samples=len(recorded.torque),
        rerun_commands=result.commands,
        inputs=result.inputs,
        rejected_inputs=result.rejected,
        rerun_seconds=result.compute_seconds,
        samples_per_second=samples / result.compute_seconds if result.compute_seconds > 0 else None,
    )
    out = args.out or args.bag.parent
    write_json(summary, out / "rerun.json")
    write_series_csv(series, out / "rerun.csv")
    return summary


def print_summary(summary: dict[str, Any], out: Path) -> None:
    print(summary["open_loop"])
    print(f"parameters: {summary['parameters_from']}, changed: {summary['changed_parameters'] or 'none'}")
    print(
        f"{summary['rerun_samples']} samples re-run ({summary['samples_per_second']:.0f} samples/s); "
        f"{summary['samples_compared']} compared with the recorded commands: max |d tau| = "
        f"{summary['max_abs_torque_difference']:.3e} N m, rms {summary['rms_torque_difference']:.3e} N m; "
        f"recorded only: {summary['recorded_only']}, re-run only: {summary['new_only']}"
    )
    print(f"written: {out / 'rerun.json'}, {out / 'rerun.csv'}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The re-run's options (``analyze_bag --rerun BAG ...``)."""
    parser.add_argument("bag", type=Path, help="the recorded run's .mcap file")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the bag's folder)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a controller parameter (YAML value, e.g. force_gain=[0.04]); repeatable",
    )
    parser.add_argument(
        "--scenario", type=Path, default=None, help="take the controller's parameters from this file, not the bag"
    )
    parser.add_argument(
        "--controller",
        default=f"/{CONTROLLER_NODE}",
        help="the controller node in the bag (default %(default)s)",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="analyze_bag --rerun",
        description="Re-run the controller core on a recorded run's inputs (open loop), with the recorded "
        "parameters or changed ones, and compare its commands with the recorded ones.",
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    if not args.bag.is_file():
        print(f"error: {args.bag}: no such file", file=sys.stderr)
        return 2
    try:
        summary = run(args)
    except (ConfigError, BagError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print_summary(summary, args.out or args.bag.parent)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
