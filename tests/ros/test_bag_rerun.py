"""The offline re-run: the controller core fed a recorded lockstep run's inputs, from the bag alone.

The bag is made by ./run.sh through the ROS graph (its own random domain, localhost only);
the re-run reads the controller's parameters from it (self-describing bag).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from array import array
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from adaptive_force_control.analysis.results_io import read_series_csv
from adaptive_force_control_ros.bags.bag_reading import open_bag
from support.bag_files import copy_bag
from support.ros_processes import ROOT, isolated_env, run_sh, start_module, stop

STORE = get_typestore(Stores.ROS2_JAZZY)
DURATION = 2.0
SAMPLES = 401  # 2 s at 5 ms, t = 0 included


def analyze_bag(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "adaptive_force_control_ros.analysis.analyze_bag", *args],
        cwd=ROOT,
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("recorded")
    result = run_sh(["--duration", str(DURATION), "--out", str(out), "--no-figures"])
    assert result.returncode == 0, result.stdout + result.stderr
    return out / "run.mcap"


def rerun(bag: Path, out: Path, *options: str) -> dict:
    result = analyze_bag("--rerun", str(bag), "--out", str(out), *options)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "OPEN LOOP" in result.stdout
    return json.loads((out / "rerun.json").read_text())


def parameter_event(node: str, name: str, values: list[float]) -> bytes:
    """A /parameter_events message: ``name`` of ``node`` changed to the double array ``values``."""
    types = STORE.types
    value = types["rcl_interfaces/msg/ParameterValue"](
        type=8,
        bool_value=False,
        integer_value=0,
        double_value=0.0,
        string_value="",
        byte_array_value=np.zeros(0, dtype=np.uint8),
        bool_array_value=np.zeros(0, dtype=np.bool_),
        integer_array_value=np.zeros(0, dtype=np.int64),
        double_array_value=np.array(values),
        string_array_value=[],
    )
    event = types["rcl_interfaces/msg/ParameterEvent"](
        stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
        node=node,
        new_parameters=[],
        changed_parameters=[types["rcl_interfaces/msg/Parameter"](name=name, value=value)],
        deleted_parameters=[],
    )
    return STORE.serialize_cdr(event, "rcl_interfaces/msg/ParameterEvent")


def test_rerun_with_the_recorded_parameters_reproduces_every_recorded_command(recorded: Path, tmp_path: Path) -> None:
    summary = rerun(recorded, tmp_path)
    assert summary["parameters_from"].startswith("the bag")
    assert summary["recorded_samples"] == summary["rerun_samples"] == summary["samples_compared"] == SAMPLES
    assert summary["recorded_only"] == summary["new_only"] == 0
    assert summary["max_abs_torque_difference"] <= 1e-9
    assert summary["max_abs_estimate_difference"] <= 1e-12
    series = read_series_csv(tmp_path / "rerun.csv")
    assert len(series["time"]) == SAMPLES
    np.testing.assert_allclose(series["new_torque"], series["recorded_torque"], rtol=0, atol=1e-9)
    assert np.max(np.abs(series["recorded_torque"])) > 1.0  # a real run, not zeros on both sides


def test_rerun_with_a_changed_gain_differs_and_says_by_how_much(recorded: Path, tmp_path: Path) -> None:
    summary = rerun(recorded, tmp_path, "--set", "force_gain=[0.04]")
    assert summary["changed_parameters"] == {"force_gain": [0.04]}
    assert summary["samples_compared"] == SAMPLES
    assert summary["max_abs_torque_difference"] > 0.1
    series = read_series_csv(tmp_path / "rerun.csv")
    difference = series["new_torque"] - series["recorded_torque"]
    np.testing.assert_allclose(series["torque_difference"], difference, rtol=0, atol=1e-12)
    assert summary["max_abs_torque_difference"] == pytest.approx(np.max(np.abs(difference)), rel=1e-12)


def test_rerun_from_the_scenario_file_equals_the_rerun_from_the_bag(recorded: Path, tmp_path: Path) -> None:
    summary = rerun(recorded, tmp_path, "--scenario", str(ROOT / "config" / "scenarios" / "baseline.yaml"))
    assert summary["parameters_from"].startswith("scenario")
    assert summary["max_abs_torque_difference"] <= 1e-9


def test_recorded_runtime_change_is_applied_at_its_time_unless_set(recorded: Path, tmp_path: Path) -> None:
    """A gain change on /parameter_events at t = 1 s: the re-run follows it from then on; --set pins the gain."""
    with recorded.open("rb") as stream:
        start = make_reader(stream).get_summary().statistics.message_start_time
    change_at = start + 1_000_000_000
    changed = tmp_path / "changed.mcap"
    event = parameter_event("/adaptive_controller", "force_gain", [0.04])
    copy_bag(recorded, changed, keep_metadata=True, extra=[("/parameter_events", change_at, event)])
    summary = rerun(changed, tmp_path / "follows")
    assert [entry["changes"] for entry in summary["recorded_runtime_changes_applied"]] == [{"force_gain": [0.04]}]
    series = read_series_csv(tmp_path / "follows" / "rerun.csv")
    difference = np.max(np.abs(series["torque_difference"]), axis=1)
    before = series["stamp_ns"] < change_at - 10_000_000
    after = series["stamp_ns"] > change_at + 10_000_000
    assert np.max(difference[before]) <= 1e-9
    assert np.max(difference[after]) > 0.1
    pinned = rerun(changed, tmp_path / "pinned", "--set", "force_gain=[0.02]")
    assert pinned["recorded_runtime_changes_applied"] == []
    assert pinned["max_abs_torque_difference"] <= 1e-9


def test_rerun_errors_are_clear(recorded: Path, tmp_path: Path) -> None:
    bare = tmp_path / "bare.mcap"
    copy_bag(recorded, bare)
    cases = [
        ((str(bare),), "no recorded parameters of /adaptive_controller"),
        ((str(recorded), "--set", "no_such_gain=1"), "not a parameter of the controller"),
        ((str(recorded), "--set", "force_gain"), "expected name=value"),
        ((str(recorded), "--set", "force_gain=[-1.0]"), "force_gain"),
        ((str(tmp_path / "missing.mcap"),), "no such file"),
    ]
    for args, expected in cases:
        result = analyze_bag("--rerun", *args, "--out", str(tmp_path / "err"))
        assert result.returncode == 2, (args, result.stdout, result.stderr)
        assert expected in result.stderr and "Traceback" not in result.stderr, (args, result.stderr)


def test_the_bag_tools_reader_decodes_every_input_as_rclpy_does(recorded: Path) -> None:
    """Every joint state, wrench, /reference and ~/signals message of a run recorded through DDS: the
    hand-written CDR reader gives each field as rclpy's deserialize_message does."""
    types = {
        "/joint_states": JointState,
        "/ft_sensor/wrench": WrenchStamped,
        "/reference": JointTrajectory,
        "/adaptive_controller/signals": JointState,
    }
    bag = open_bag(recorded)
    decoders = {topic: bag.decoder(topic) for topic in types}
    counts = dict.fromkeys(types, 0)

    def assert_same(read: Any, expected: Any, where: str) -> None:
        if hasattr(expected, "get_fields_and_field_types"):
            for name in expected.get_fields_and_field_types():
                assert_same(getattr(read, name), getattr(expected, name), f"{where}.{name}")
        elif isinstance(expected, (list, tuple, array)):
            assert len(read) == len(expected), where
            for index, (a, b) in enumerate(zip(read, expected, strict=True)):
                assert_same(a, b, f"{where}[{index}]")
        else:
            assert read == expected and type(read) is type(expected), f"{where}: {read!r} != {expected!r}"

    for message in bag.messages(types):
        counts[message.topic] += 1
        expected = deserialize_message(message.data, types[message.topic])
        assert_same(decoders[message.topic](message.data), expected, f"{message.topic} at {message.log_time_ns}")
    assert counts["/joint_states"] == counts["/ft_sensor/wrench"] == counts["/adaptive_controller/signals"] == SAMPLES
    assert counts["/reference"] >= 2


def test_the_rerun_needs_no_ros_runtime(recorded: Path, tmp_path: Path) -> None:
    """The re-run in a process where rclpy and every message package cannot be imported: the same summary."""
    blocked = ("rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs")
    code = (
        "import sys\n"
        f"for name in {blocked!r}:\n"
        "    sys.modules[name] = None\n"
        "from adaptive_force_control_ros.analysis.bag_rerun import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(recorded), "--out", str(tmp_path / "free")],
        cwd=ROOT,
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    free = json.loads((tmp_path / "free" / "rerun.json").read_text())
    assert "rclpy" not in result.stderr
    usual = rerun(recorded, tmp_path / "usual")
    ignored = ("rerun_seconds", "samples_per_second")
    assert {k: v for k, v in free.items() if k not in ignored} == {k: v for k, v in usual.items() if k not in ignored}
    assert free["samples_compared"] == SAMPLES


def commands(bag: Path) -> list[bytes]:
    with bag.open("rb") as stream:
        return [
            message.data
            for _, _, message in make_reader(stream).iter_messages(
                topics=["/effort_controller/commands"], log_time_order=True
            )
        ]


def test_live_replay_into_a_fresh_controller_node_gives_the_recorded_commands(recorded: Path, tmp_path: Path) -> None:
    """./run.sh --replay-controller: the bag's inputs played in lockstep into a new controller node started
    with the recorded parameters; its new bag holds the recorded commands, byte for byte."""
    result = run_sh(["--replay-controller", str(recorded), "--out", str(tmp_path / "same"), "--no-figures"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert "controller parameters from the bag" in result.stdout
    assert f"lockstep: {SAMPLES} triggers, {SAMPLES} answered, 0 unanswered" in result.stdout
    summary = json.loads((tmp_path / "same" / "replay.json").read_text())
    assert summary["samples_compared"] == SAMPLES and summary["recorded_only"] == summary["new_only"] == 0
    assert summary["max_abs_torque_difference"] <= 1e-9
    assert commands(tmp_path / "same" / "run.mcap") == commands(recorded)
    own = json.loads((tmp_path / "same" / "metrics.json").read_text())
    assert own["samples"] == SAMPLES
    changed = run_sh(
        [
            "--replay-controller",
            str(recorded),
            "--out",
            str(tmp_path / "changed"),
            "--no-figures",
            "--set",
            "force_gain=[0.04]",
        ]
    )
    assert changed.returncode == 0, changed.stdout + changed.stderr
    assert "changed: {'force_gain': [0.04]}" in changed.stdout
    different = json.loads((tmp_path / "changed" / "replay.json").read_text())
    assert different["samples_compared"] == SAMPLES
    assert different["max_abs_torque_difference"] > 0.1
    offline = rerun(recorded, tmp_path / "offline", "--set", "force_gain=[0.04]")
    assert different["max_abs_torque_difference"] == pytest.approx(offline["max_abs_torque_difference"], abs=1e-9)
    refused = run_sh(
        ["--replay-controller", str(recorded), "--out", str(tmp_path / "bad"), "--set", "force_gain=[-1.0]"]
    )
    assert refused.returncode == 2 and "force_gain" in refused.stderr


def test_a_run_played_at_ten_times_real_time_into_a_second_recorder_gives_the_same_bag_and_metrics(
    recorded: Path, tmp_path: Path
) -> None:
    """Record -> play at 10x real time -> record on a real run: every played topic holds the same messages
    (as many, the same bytes in the same order, so the same stamps inside them), and the analysis of both
    bags gives the same metrics."""
    env = isolated_env()
    with recorded.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    counts = summary.statistics.channel_message_counts
    played = sorted(
        channel.topic
        for channel in summary.channels.values()
        if channel.topic not in ("/clock", "/rosout", "/parameter_events") and counts.get(channel.id, 0) > 0
    )
    second = tmp_path / "second.mcap"
    recorder = start_module(
        "adaptive_force_control_ros.bags.recorder_node",
        ["--ros-args", "-p", f"output:={second}", "-p", "use_sim_time:=true"],
        env,
        tmp_path / "recorder.log",
    )
    try:
        player = start_module(
            "adaptive_force_control_ros.replay.player_node",
            [str(recorded), "--rate", "10", "--wait-for-subscribers", "1", "--topics", *played],
            env,
            tmp_path / "player.log",
        )
        assert player.wait(timeout=120) == 0, (tmp_path / "player.log").read_text()
        time.sleep(1.0)  # the recorder's last chunk
    finally:
        assert stop(recorder) == [0]

    def messages(bag: Path) -> dict[str, list[bytes]]:
        by_topic: dict[str, list[bytes]] = {topic: [] for topic in played}
        with bag.open("rb") as stream:
            for _, channel, message in make_reader(stream).iter_messages(topics=played, log_time_order=True):
                by_topic[channel.topic].append(message.data)
        return by_topic

    first_messages, second_messages = messages(recorded), messages(second)
    counts = {topic: len(first_messages[topic]) for topic in played}
    assert {topic: len(second_messages[topic]) for topic in played} == counts
    for topic in played:
        assert second_messages[topic] == first_messages[topic], topic
    assert len(first_messages["/joint_states"]) == SAMPLES
    metrics = []
    # the true values from one place: the second bag holds the player's parameters, not the run's
    scenario = str(ROOT / "config" / "scenarios" / "baseline.yaml")
    for bag, out in ((recorded, tmp_path / "first"), (second, tmp_path / "second")):
        result = analyze_bag(str(bag), "--out", str(out), "--no-figures", "--scenario", scenario)
        assert result.returncode == 0, result.stdout + result.stderr
        values = json.loads((out / "metrics.json").read_text())
        metrics.append({key: value for key, value in values.items() if key not in ("bag", "topic_message_counts")})
    assert metrics[0] == metrics[1]
    assert metrics[0]["samples"] == SAMPLES
