"""The ROS 2 stack as separate processes (./run.sh --separate): colcon build, the bag, a stand-in driver.

Every run is isolated: its own random ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.runners.experiment import run
from support.polling import poll_until
from support.ros_processes import ROOT, descendant_running, isolated_env, run_sh, start_module, stop
from support.stack_comparison import BASELINE, LOOP_TOPICS, SAMPLES, assert_run_matches_in_process


@pytest.fixture(scope="module")
def in_process_baseline():
    return run(load_scenario(BASELINE))


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lockstep")
    result = run_sh(["--separate", "--out", str(out)])
    assert result.returncode == 0, result.stdout + result.stderr
    return out, result


def test_colcon_build_puts_the_executables_where_ros2_run_looks(tmp_path):
    env = isolated_env()
    build = subprocess.run(
        ["colcon", "build", "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
        cwd=ROOT / "ros2_ws",
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    assert "2 packages finished" in build.stdout
    install = tmp_path / "install"
    for package in ("adaptive_force_control", "adaptive_force_control_ros"):
        assert (install / package / "share" / "ament_index" / "resource_index" / "packages" / package).is_file()
    # ros2 run: the package prefix from the ament index, then <prefix>/lib/<package>/<executable>
    lookup = (
        "from ament_index_python.packages import get_package_prefix; "
        "print(get_package_prefix('adaptive_force_control_ros'))"
    )
    prefix_path = (
        f"{install / 'adaptive_force_control_ros'}:{install / 'adaptive_force_control'}:{env['AMENT_PREFIX_PATH']}"
    )
    prefix = subprocess.run(
        [sys.executable, "-c", lookup],
        env={**env, "AMENT_PREFIX_PATH": prefix_path},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert Path(prefix) == install / "adaptive_force_control_ros"
    executables = sorted(p.name for p in (Path(prefix) / "lib" / "adaptive_force_control_ros").iterdir())
    assert executables == [
        "adaptive_controller",
        "analyze_bag",
        "composed_stack",
        "plant_sim",
        "player",
        "recorder",
        "trajectory",
    ]
    assert all(os.access(Path(prefix) / "lib" / "adaptive_force_control_ros" / e, os.X_OK) for e in executables)
    site = install / "adaptive_force_control" / "lib" / "python3.11" / "site-packages"
    assert (site / "adaptive_force_control" / "control" / "controller.py").is_file()


def test_lockstep_stack_reproduces_the_in_process_run_sample_for_sample(lockstep_run, in_process_baseline):
    out, result = lockstep_run
    assert "sim time 10.00 / 10.00 s" in result.stdout
    assert "run complete" in result.stdout
    assert "layout: separate, one process per node" in result.stdout
    assert sorted(p.name for p in (out / "logs").glob("*.log")) == [
        "adaptive_controller.log",
        "colcon.log",
        "plant_sim.log",
        "recorder.log",
        "trajectory.log",
    ]
    assert_run_matches_in_process(out, in_process_baseline.series)
    assert sorted(p.name for p in out.glob("fig0*.png"))[:2] == ["fig02_motion.png", "fig03_motion_error.png"]


def test_a_trajectory_node_stopped_mid_run_changes_nothing_in_lockstep(tmp_path, in_process_baseline):
    """The trajectory process is stopped (SIGSTOP) for 1 s of wall time from sim time 1 s on: the
    simulator waits for the controller, which waits for the reference covering each state (no
    reference watchdog in lockstep), so the run is still the in-process run, sample for sample."""
    out = tmp_path / "run"
    log = (tmp_path / "run.log").open("w")
    run = subprocess.Popen(
        ["./run.sh", "--separate", "--no-figures", "--out", str(out)],
        cwd=ROOT,
        env=isolated_env(),
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    plant_log = out / "logs" / "plant_sim.log"
    try:
        poll_until(
            lambda: plant_log.is_file() and "sim time 1.00 / 10.00 s" in plant_log.read_text(),
            "sim time 1 s",
            timeout=180,
            process=run,
        )
        trajectory = descendant_running(run.pid, "adaptive_force_control_ros/trajectory")
        os.kill(trajectory, signal.SIGSTOP)
        time.sleep(1.0)
        progress = plant_log.read_text()
        os.kill(trajectory, signal.SIGCONT)
        assert run.wait(timeout=120) == 0, (tmp_path / "run.log").read_text()
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGINT)
            run.wait(timeout=30)
    # meanwhile the run went at most to the end of the last horizon (1 s after the state that asked for it)
    assert "sim time 3.00" not in progress
    assert "safe state" not in (out / "logs" / "adaptive_controller.log").read_text()
    assert_run_matches_in_process(out, in_process_baseline.series)


def test_bag_holds_every_message_and_independent_readers_decode_it(lockstep_run):
    out, _ = lockstep_run
    bag = out / "run.mcap"
    counts: dict[str, int] = {}
    clock_stamps = []
    knots: set[int] = set()
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "/ft_sensor/wrench":
                assert message.header.frame_id == "tool0"
            if connection.topic == "/clock":
                clock_stamps.append((message.clock.sec, message.clock.nanosec))
            if connection.topic == "/reference":  # the motion starts at the first state's stamp, 0
                assert (message.header.stamp.sec, message.header.stamp.nanosec) == (0, 0)
                knots.update(p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in message.points)
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/ft_sensor/wrench"] == "geometry_msgs/msg/WrenchStamped"
    assert types["/reference"] == "trajectory_msgs/msg/JointTrajectory"
    for topic, expected in LOOP_TOPICS.items():
        assert counts.get(topic) == expected, f"{topic}: {counts.get(topic)} messages, expected {expected}"
    # the horizons cover every sample, a point per sample; one message every half horizon (0.5 s)
    assert set(range(0, SAMPLES * 5_000_000, 5_000_000)) <= knots
    assert 20 <= counts["/reference"] <= 22
    assert counts["/diagnostics"] >= 1
    # lockstep repeats the current /clock while it waits for a command (at most every 0.1 s)
    assert len(set(clock_stamps)) == SAMPLES <= counts["/clock"]
    with bag.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == sum(counts.values())
        decoded = {}
        for _, channel, _, message in reader.iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == "/joint_states" and decoded[channel.topic] == 1:
                assert list(message.name) == ["joint1", "joint2"]
        assert all(channel.metadata.get("offered_qos_profiles") for channel in summary.channels.values())
    assert decoded == counts


def test_stand_in_driver_drives_the_unchanged_controller_to_the_same_result(tmp_path, in_process_baseline):
    """Another joint order (and an extra joint), the wrench in the driver's own rotated sensor frame."""
    env = isolated_env()
    scenario = str(BASELINE)
    params = ["--ros-args", "--params-file", scenario, "-p", "use_sim_time:=true"]
    controller = start_module(
        "adaptive_force_control_ros.nodes.controller_node",
        [*params, "-p", "sensor.frame_id:=ft_link", "-p", "sensor.mounting_angle:=1.5707963267948966"],
        env,
        tmp_path / "controller.log",
    )
    trajectory = start_module(
        "adaptive_force_control_ros.nodes.trajectory_node", params, env, tmp_path / "trajectory.log"
    )
    driver_output = tmp_path / "driver.npz"
    driver = subprocess.Popen(
        [sys.executable, str(ROOT / "tests" / "support" / "standin_driver.py"), scenario, "3.0", str(driver_output)],
        env=env,
        stdout=(tmp_path / "driver.log").open("w"),
        stderr=subprocess.STDOUT,
    )
    try:
        assert driver.wait(timeout=120) == 0, (tmp_path / "driver.log").read_text()
    finally:
        codes = stop(controller, trajectory, driver)
    assert codes[:2] == [0, 0], (tmp_path / "controller.log").read_text()
    driven = np.load(driver_output)
    reference = in_process_baseline.series
    samples = len(driven["time"])
    assert samples == 601
    np.testing.assert_allclose(driven["q"], reference["q"][:samples], rtol=0, atol=1e-12)
    np.testing.assert_allclose(driven["torque"], reference["torque"][:samples], rtol=0, atol=1e-9)
    np.testing.assert_allclose(driven["contact_force"], reference["contact_force"][:samples], rtol=0, atol=1e-9)


@pytest.mark.realtime
def test_realtime_mode_runs_on_the_wall_clock(tmp_path):
    out = tmp_path / "realtime"
    started = time.monotonic()
    result = run_sh(["--separate", "--realtime", "--duration", "2.0", "--out", str(out), "--no-figures"])
    wall = time.monotonic() - started
    assert result.returncode == 0, result.stdout + result.stderr
    stats = json.loads((out / "plant_stats.json").read_text())
    assert stats["mode"] == "realtime" and stats["samples"] == 401
    assert 1.9 < stats["wall_time_s"] < 2.5 < wall
    assert 0.004 < stats["period_median_s"] < 0.006
    assert stats["latency_median_s"] < stats["period_median_s"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["rms_e_p"] < 1e-4 and metrics["rms_e_f"] < 2.0


def test_run_sh_refuses_a_bad_scenario_before_starting_anything(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("adaptive_controller:\n  ros__parameters:\n    force_gain: [2]\n")
    result = run_sh(["--scenario", str(bad), "--out", str(tmp_path / "out")], timeout=60)
    assert result.returncode == 2
    assert "configuration error: adaptive_controller.force_gain: expected a float, got 2" in result.stderr
    assert not list((tmp_path / "out" / "logs").glob("*.log"))  # no process started, no build


def test_a_dying_node_fails_the_run_loudly_and_the_killed_recorder_leaves_a_readable_bag(tmp_path):
    """SIGKILL the recorder mid-run: run.sh names it, shows its log, stops the rest; the bag still opens."""
    out = tmp_path / "killed"
    env = isolated_env()
    script = subprocess.Popen(
        ["./run.sh", "--separate", "--realtime", "--duration", "6.0", "--out", str(out), "--no-figures"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        plant_log = out / "logs" / "plant_sim.log"
        poll_until(
            lambda: plant_log.exists() and "sim time 3.00" in plant_log.read_text(), "t = 3 s", 120, process=script
        )
        seen_at = time.monotonic()
        recorder_pid = int(
            subprocess.run(
                ["pgrep", "-f", f"recorder --ros-args -p output:={out}/run.mcap"], capture_output=True, text=True
            ).stdout.split()[0]
        )
        os.kill(recorder_pid, signal.SIGKILL)
        killed_at = 3.0 + (time.monotonic() - seen_at)  # sim time follows the wall clock here
        _, stderr = script.communicate(timeout=60)
    finally:
        if script.poll() is None:
            script.kill()
    assert script.returncode == 1
    assert "error: node recorder exited with status" in stderr
    with AnyReader([out / "run.mcap"]) as reader:
        stamps = [
            stamp.sec * 1_000_000_000 + stamp.nanosec
            for c, _, raw in reader.messages()
            if c.topic == "/joint_states"
            for stamp in [reader.deserialize(raw, c.msgtype).header.stamp]
        ]
    last = max(stamps)
    assert killed_at - 1.2 < last * 1e-9 <= killed_at + 0.2
    # nothing missing before the loss: every sample once, but sample 0, which the brakes-on wait offers
    # again every 0.1 s until the first command comes (on a loaded machine that can take a few tenths)
    assert sorted(set(stamps)) == [k * 5_000_000 for k in range(round(last / 5_000_000) + 1)]
    assert len(stamps) - len(set(stamps)) == stamps.count(0) - 1


def test_duration_option_reaches_every_node(tmp_path):
    out = tmp_path / "short"
    result = run_sh(["--duration", "0.5", "--out", str(out), "--no-figures"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert json.loads((out / "metrics.json").read_text())["samples"] == 101
    assert not (out / "fig02_motion.png").exists()


NO_ROS_READER = """
import importlib.abc, sys

class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        top = name.split(".")[0]
        if top.startswith(("rclpy", "rosidl", "rpyutils", "ament_index")) or top.endswith(("_msgs", "_interfaces")):
            raise ImportError(f"ROS module {name} is blocked in this test")
        return None

sys.meta_path.insert(0, NoRos())
from pathlib import Path
from rosbags.highlevel import AnyReader
from adaptive_force_control_ros.analysis.bag_analysis import series_from_bag

bag = Path(sys.argv[1])
with AnyReader([bag]) as reader:
    decoded = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)
series, _ = series_from_bag(bag)
assert not any(name.startswith(("rclpy", "sensor_msgs", "rosidl")) for name in sys.modules)
print(decoded, len(series["time"]))
"""


def test_the_bag_decodes_and_analyses_with_no_ros_module_importable(lockstep_run):
    out, _ = lockstep_run
    env = {key: value for key, value in isolated_env().items() if key != "AMENT_PREFIX_PATH"}
    result = subprocess.run(
        [sys.executable, "-c", NO_ROS_READER, str(out / "run.mcap")], env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    decoded, samples = map(int, result.stdout.split())
    assert samples == SAMPLES
    assert decoded >= sum(LOOP_TOPICS.values()) + SAMPLES  # the loop topics and /clock, /rosout, ...
