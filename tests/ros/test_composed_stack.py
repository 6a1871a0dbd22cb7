"""The nodes composed in one process (composed_stack; ./run.sh --composed [--recorder-in-process]).

Every run is isolated: its own random ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import signal
import subprocess
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.runners.experiment import run
from adaptive_force_control_ros.analysis.bag_analysis import series_from_bag
from adaptive_force_control_ros.bags.bag_parameters import recorded_parameters
from support.polling import poll_until
from support.ros_processes import ROOT, isolated_env, run_sh, start_module, stop
from support.stack_comparison import BASELINE, LOOP_TOPICS, assert_run_matches_in_process, assert_series_match

COMPOSED = "adaptive_force_control_ros.nodes.composed"


@pytest.fixture(scope="module")
def in_process_baseline():
    return run(load_scenario(BASELINE))


def topic_counts(bag: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for connection, _, _ in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


@pytest.mark.parametrize(
    ("options", "layout", "logs"),
    [
        (
            ["--composed"],
            "layout: composed, plant_sim trajectory adaptive_controller in one process, the recorder in its own",
            ["colcon.log", "composed_stack.log", "recorder.log"],
        ),
        (
            ["--composed", "--recorder-in-process"],
            "layout: all-in-one, plant_sim trajectory adaptive_controller recorder in one process",
            ["colcon.log", "composed_stack.log"],
        ),
    ],
    ids=["recorder-own-process", "all-in-one"],
)
def test_composed_lockstep_run_equals_the_in_process_run(tmp_path, in_process_baseline, options, layout, logs):
    result = run_sh([*options, "--out", str(tmp_path), "--no-figures"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert layout in result.stdout and "run complete" in result.stdout
    assert sorted(p.name for p in (tmp_path / "logs").glob("*.log")) == logs
    assert_run_matches_in_process(tmp_path, in_process_baseline.series)
    counts = topic_counts(tmp_path / "run.mcap")
    assert {topic: counts.get(topic) for topic in LOOP_TOPICS} == LOOP_TOPICS


def composed_args(out: Path, *overrides: str) -> list[str]:
    """All four nodes in lockstep with no stop time (until SIGINT), as run.sh sets them up, plus ``overrides``."""
    params = [
        "recorder:output:=" + str(out / "run.mcap"),
        "recorder:use_sim_time:=true",
        "adaptive_controller:use_sim_time:=true",
        "adaptive_controller:required_command_subscribers:=2",
        "adaptive_controller:required_monitor_subscribers:=1",
        "trajectory:required_subscribers:=2",
        "plant_sim:required_state_subscribers:=3",
        "plant_sim:required_wrench_subscribers:=2",
        "plant_sim:required_clock_subscribers:=1",
        *overrides,
    ]
    args = ["--nodes", "plant_sim", "trajectory", "adaptive_controller", "recorder"]
    args += ["--ros-args", "--params-file", str(BASELINE)]
    for param in params:
        args += ["-p", param]
    return args


def test_node_qualified_overrides_reach_their_node_only_and_sigint_leaves_a_readable_bag(tmp_path, in_process_baseline):
    """sensor.frame_id (declared by plant_sim, trajectory and adaptive_controller) set for two of them."""
    overrides = ["plant_sim:sensor.frame_id:=ft_link", "adaptive_controller:sensor.frame_id:=ft_link"]
    log = tmp_path / "composed.log"
    process = start_module(COMPOSED, composed_args(tmp_path, *overrides), isolated_env(), log)
    try:
        poll_until(lambda: "sim time 1.00 s" in log.read_text(), "t = 1 s", 60, process=process)
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0, log.read_text()
    finally:
        stop(process)
    bag = tmp_path / "run.mcap"
    parameters = recorded_parameters(bag)
    frames = {node: parameters[f"/{node}"]["sensor.frame_id"] for node in ("plant_sim", "adaptive_controller")}
    assert frames == {"plant_sim": "ft_link", "adaptive_controller": "ft_link"}
    assert parameters["/trajectory"]["sensor.frame_id"] == "tool0"
    assert parameters["/adaptive_controller"]["use_sim_time"] is True
    assert parameters["/trajectory"]["use_sim_time"] is False
    assert parameters["/plant_sim"]["use_sim_time"] is False
    with AnyReader([bag]) as reader:
        frame_ids = {
            reader.deserialize(raw, c.msgtype).header.frame_id
            for c, _, raw in reader.messages()
            if c.topic == "/ft_sensor/wrench"
        }
    assert frame_ids == {"ft_link"}
    # the controller took every wrench in the overridden frame: its run is the baseline's up to the stop
    series, _ = series_from_bag(bag)
    samples = len(series["time"])
    assert samples >= 200  # t = 1 s was published before the SIGINT
    assert_series_match(series, in_process_baseline.series, samples)
    assert f"/joint_states: {topic_counts(bag)['/joint_states']}" in log.read_text()  # the recorder's last word


def test_a_nodes_configuration_error_ends_the_composed_process_naming_the_node(tmp_path):
    log = tmp_path / "composed.log"
    args = composed_args(tmp_path, "adaptive_controller:force_gain:=[2]")
    process = start_module(COMPOSED, args, isolated_env(), log)
    try:
        code = process.wait(timeout=60)
    finally:
        stop(process)
    text = log.read_text()
    assert code == 2, text
    assert "configuration error: adaptive_controller.force_gain: expected float" in text
    assert "(node adaptive_controller)" in text
    assert "graph ready" not in text  # plant_sim, created after the controller, never started


def test_ctrl_c_stops_the_all_in_one_run_cleanly_with_the_bag_readable(tmp_path):
    script = subprocess.Popen(
        ["./run.sh", "--composed", "--recorder-in-process", "--duration", "600.0", "--out", str(tmp_path)],
        cwd=ROOT,
        env=isolated_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        log = tmp_path / "logs" / "composed_stack.log"
        poll_until(
            lambda: log.exists() and "sim time 1.00 / 600.00 s" in log.read_text(), "t = 1 s", 120, process=script
        )
        script.send_signal(signal.SIGINT)
        _, stderr = script.communicate(timeout=60)
    finally:
        if script.poll() is None:
            script.kill()
    assert script.returncode == 130, stderr
    assert "interrupted: stopping the nodes" in stderr and "did not stop" not in stderr
    assert "wrote" in log.read_text()  # the recorder finished its file
    counts = topic_counts(tmp_path / "run.mcap")
    assert counts["/joint_states"] > 200
    # every state the controller answered is in the bag with its command
    assert 0 <= counts["/joint_states"] - counts["/effort_controller/commands"] <= 1
