"""The commands of two runs of the same inputs compared sample by sample (by the state's stamp), without ROS.

The commanded torque of each computed sample is the ``torque.*`` of the controller's
~/signals (the /effort_controller/commands message has no stamp); the estimates are
~/estimates. Used by the offline re-run and by the live replay into a controller node
(``python -m adaptive_force_control_ros.analysis.command_comparison ORIGINAL NEW --out DIR``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adaptive_force_control.analysis.results_io import write_json, write_series_csv
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE
from adaptive_force_control.control.loop_outputs import series_columns
from adaptive_force_control.trajectories.reference_trajectory import NS
from adaptive_force_control_ros.bags.bag_reading import Bag, BagError, open_bag
from adaptive_force_control_ros.interface.message_values import stamp_ns
from adaptive_force_control_ros.interface.topic_names import ESTIMATES_TOPIC, SIGNALS_TOPIC, node_topic

JOINT_STATE = "sensor_msgs/msg/JointState"


@dataclass
class Samples:
    """Torque and estimates of computed samples, keyed by the state's stamp (ns)."""

    torque: dict[int, np.ndarray] = field(default_factory=dict)
    estimates: dict[int, np.ndarray] = field(default_factory=dict)


def commanded_samples(bag: Path | Bag, controller: str = f"/{CONTROLLER_NODE}") -> Samples:
    """The torque (``torque.*`` of ~/signals: what was commanded) and the estimates of each computed sample."""
    bag = open_bag(bag) if not isinstance(bag, Bag) else bag
    signals_topic, estimates_topic = node_topic(controller, SIGNALS_TOPIC), node_topic(controller, ESTIMATES_TOPIC)
    topics = [topic for topic in (signals_topic, estimates_topic) if topic in bag.topics]
    decoders = {topic: bag.decoder(topic, JOINT_STATE) for topic in topics}
    samples = Samples()
    columns: list[int] | None = None
    for message in bag.messages(topics):
        msg = decoders[message.topic](message.data)
        if message.topic == signals_topic:
            if columns is None:
                columns = series_columns(msg.name, "torque")
            samples.torque[stamp_ns(msg.header.stamp)] = np.array([msg.position[i] for i in columns])
        else:
            samples.estimates[stamp_ns(msg.header.stamp)] = np.array(msg.position)
    return samples


def compare(new: Samples, recorded: Samples) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Summary figures and per-sample series of ``new`` against the ``recorded`` samples, by stamp."""
    common = sorted(set(new.torque) & set(recorded.torque))
    if not common:
        raise ValueError("no computed sample is in both runs (~/signals stamps): nothing to compare")
    torque = np.array([new.torque[s] for s in common])
    recorded_torque = np.array([recorded.torque[s] for s in common])
    difference = torque - recorded_torque
    series = {
        "time": (np.array(common) - common[0]) / NS,
        "stamp_ns": np.array(common, dtype=float),
        "recorded_torque": recorded_torque,
        "new_torque": torque,
        "torque_difference": difference,
    }
    summary: dict[str, Any] = {
        "samples_compared": len(common),
        "recorded_only": len(set(recorded.torque) - set(new.torque)),
        "new_only": len(set(new.torque) - set(recorded.torque)),
        "max_abs_torque_difference": float(np.max(np.abs(difference))),
        "rms_torque_difference": float(np.sqrt(np.mean(difference**2))),
        "max_abs_torque_difference_per_joint": np.max(np.abs(difference), axis=0).tolist(),
    }
    if all(s in new.estimates and s in recorded.estimates for s in common):
        estimates = np.array([new.estimates[s] for s in common])
        recorded_estimates = np.array([recorded.estimates[s] for s in common])
        summary["max_abs_estimate_difference"] = float(np.max(np.abs(estimates - recorded_estimates)))
        series["recorded_estimates"] = recorded_estimates
        series["new_estimates"] = estimates
    return summary, series


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="compare_commands",
        description="Compare the commands and estimates of two bags of the same inputs, sample by sample "
        "(e.g. a recorded run and its live replay into a controller). Writes OUT/replay.json and OUT/replay.csv.",
    )
    parser.add_argument("original", type=Path, help="the recorded run's .mcap")
    parser.add_argument("new", type=Path, help="the .mcap of the same inputs through a (possibly changed) controller")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--controller", default=f"/{CONTROLLER_NODE}", help="the controller node (default %(default)s)")
    args = parser.parse_args(argv)
    missing = [str(path) for path in (args.original, args.new) if not path.is_file()]
    if missing:
        print(f"error: {', '.join(missing)}: no such file", file=sys.stderr)
        return 2
    try:
        summary, series = compare(
            commanded_samples(args.new, args.controller), commanded_samples(args.original, args.controller)
        )
    except (BagError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    summary.update(original=str(args.original), new=str(args.new))
    write_json(summary, args.out / "replay.json")
    write_series_csv(series, args.out / "replay.csv")
    print(
        f"{summary['samples_compared']} samples compared: "
        f"max |d tau| = {summary['max_abs_torque_difference']:.3e} N m, "
        f"rms {summary['rms_torque_difference']:.3e} N m; only in the original: {summary['recorded_only']}, "
        f"only in the new run: {summary['new_only']}; written: {args.out / 'replay.json'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
