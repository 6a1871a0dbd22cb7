"""The plant simulator as a free-running robot driver (mode free_running).

The simulator runs as its own process (isolated domain, localhost discovery); this test
process is the other side of the robot interface: an rclpy node that reads /joint_states,
/ft_sensor/wrench, /clock and the ground truth, and sends /effort_controller/commands.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.control.task_space import task_kinematics
from support.realtime_rights import without_realtime_rights
from support.ros_probe import ProbeNode
from support.ros_processes import ROOT, isolated_env, start_module, stop

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
MS = 1_000_000
STATE_PERIOD = 0.005  # driver.joint_state_rate 200 Hz
MATCH_TIMEOUT = 20.0
QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


class Probe(ProbeNode):
    """The robot interface's client side in this test process: records what arrives, sends commands."""

    def __init__(self, domain: int):
        super().__init__("free_running_probe", domain)
        self.states: list[tuple[int, int, list[float]]] = []  # (arrival time.time_ns(), stamp ns, effort)
        self.wrenches: list[tuple[int, int]] = []
        self.clock: list[int] = []
        self.truth: list[tuple[int, list[str], list[float]]] = []
        self.sent: list[int] = []  # time.time_ns() of each command published
        node = self.node
        node.create_subscription(JointState, "/joint_states", self.on_state, QOS)
        node.create_subscription(WrenchStamped, "/ft_sensor/wrench", self.on_wrench, QOS)
        node.create_subscription(Clock, "/clock", lambda m: self.clock.append(stamp_ns(m.clock)), QOS)
        node.create_subscription(JointState, "/plant_sim/ground_truth", self.on_truth, QOS)
        self.commands = node.create_publisher(Float64MultiArray, "/effort_controller/commands", QOS)
        self.start()

    def on_state(self, msg: JointState) -> None:
        self.states.append((time.time_ns(), stamp_ns(msg.header.stamp), list(msg.effort)))

    def on_wrench(self, msg: WrenchStamped) -> None:
        self.wrenches.append((time.time_ns(), stamp_ns(msg.header.stamp)))

    def on_truth(self, msg: JointState) -> None:
        self.truth.append((stamp_ns(msg.header.stamp), list(msg.name), list(msg.position)))

    def spin(self, seconds: float, command: np.ndarray | None = None, rate: float = 200.0) -> None:
        """Spin for ``seconds``, sending ``command`` at ``rate`` if one is given."""
        start = time.monotonic()
        sent = 0
        while (elapsed := time.monotonic() - start) < seconds:
            if command is not None and elapsed >= sent / rate:
                self.sent.append(time.time_ns())
                self.commands.publish(Float64MultiArray(data=command.tolist()))
                sent += 1
            self.executor.spin_once(timeout_sec=0.0005)


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@contextmanager
def free_running_plant(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, *overrides: str, preexec: Callable[[], None] | None = None
) -> Iterator[tuple[subprocess.Popen, Probe, Path]]:
    """The simulator in free_running mode and a probe on its domain; both shut down on the way out
    (``preexec``: run in the simulator's process before exec)."""
    env = isolated_env()
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    log = tmp_path / "plant_sim.log"
    arguments = ["--ros-args", "--params-file", str(BASELINE), "-p", "mode:=free_running"]
    # 1 ms ticks (the default is 500 Hz): the sensors' own schedules and the jitter show at this resolution
    arguments += ["-p", f"stats_output:={tmp_path / 'stats.json'}", "-p", "driver.physics_rate:=1000.0"]
    for override in overrides:
        arguments += ["-p", override]
    plant = start_module("adaptive_force_control_ros.nodes.plant_sim_node", arguments, env, log, preexec)
    probe = None
    try:
        probe = Probe(int(env["ROS_DOMAIN_ID"]))
        probe.spin_until(
            lambda: len(probe.states) > 0 or plant.poll() is not None, "the first joint state", MATCH_TIMEOUT
        )
        assert plant.poll() is None, log.read_text()
        yield plant, probe, log
    finally:
        stop(plant)
        if probe is not None:
            probe.close()


def arrivals_in(samples: list, start: int, end: int) -> int:
    return sum(start <= sample[0] < end for sample in samples)


@pytest.mark.realtime
def test_publishes_each_sensor_at_its_own_rate_in_system_time_without_clock(tmp_path, monkeypatch):
    with free_running_plant(tmp_path, monkeypatch, "stop_time:=4.0") as (plant, probe, log):
        assert probe.node.count_publishers("/clock") == 0
        probe.spin(0.3)
        start = time.time_ns()
        probe.spin(2.0)
        end = time.time_ns()
        interval = (end - start) * 1e-9
        state_rate = arrivals_in(probe.states, start, end) / interval
        wrench_rate = arrivals_in(probe.wrenches, start, end) / interval
        assert probe.node.count_publishers("/clock") == 0
        probe.spin_until(lambda: plant.poll() is not None, "the end of the run")
        assert plant.returncode == 0, log.read_text()
        probe.spin(0.2)  # the last messages
    print(f"free running: {state_rate:.1f} joint states/s, {wrench_rate:.1f} wrenches/s")
    assert 200.0 * 0.85 < state_rate < 200.0 * 1.15
    assert 500.0 * 0.85 < wrench_rate < 500.0 * 1.15
    assert probe.clock == []
    state_stamps = np.array([stamp for _, stamp, _ in probe.states])
    wrench_stamps = np.array([stamp for _, stamp in probe.wrenches])
    assert np.all(np.diff(state_stamps) > 0) and np.all(np.diff(wrench_stamps) > 0)
    # 5 ms and 2 ms schedules on a 1 ms physics grid: every other joint state shares a wrench's tick
    assert len(set(state_stamps) & set(wrench_stamps)) < 0.6 * len(state_stamps)
    # system-time stamps: start time plus physics time, close to the wall clock
    offsets = np.array([stamp - arrival for arrival, stamp, _ in probe.states]) * 1e-9
    assert np.max(np.abs(offsets)) < 0.5, offsets
    # no jitter: the nominal period exactly
    assert np.all(np.diff(state_stamps) == 5 * MS)
    assert state_stamps[-1] - state_stamps[0] == 5 * MS * (len(state_stamps) - 1)  # none lost on the way
    # the ground truth at every joint state (once its subscription matched), same stamps, torque = effort
    truth = {stamp: (names, values) for stamp, names, values in probe.truth}
    assert len(truth) > 600 and set(truth) == {stamp for stamp in state_stamps.tolist() if stamp >= min(truth)}
    names, values = truth[int(state_stamps[-1])]
    assert names == ["motion.r_p", "normal_force.r_f", "torque.joint1", "torque.joint2"]
    assert values[0] == pytest.approx(-0.20943951023931953, abs=1e-9)  # at rest at r_p(0): no command sent
    assert values[2:] == probe.states[-1][2] == [0.0, 0.0]
    stats = json.loads((tmp_path / "stats.json").read_text())
    text = log.read_text()
    print(f"plant stats: {json.dumps(stats)}")
    assert "sim time 4.00 / 4.00 s" in text and "simulated 4.000 s: done" in text
    assert stats["mode"] == "free_running"
    assert (stats["states"], stats["wrenches"], stats["commands"]) == (801, 2001, 0)
    assert stats["state_stamp_interval_median_s"] == stats["state_stamp_interval_max_s"] == 0.005
    assert stats["physics_steps_skipped"] == 0 or "simulated time slips" in text


def test_publish_clock_gives_sim_time_from_zero(tmp_path, monkeypatch):
    with free_running_plant(tmp_path, monkeypatch, "stop_time:=2.0", "driver.publish_clock:=true") as (
        plant,
        probe,
        log,
    ):
        assert probe.node.count_publishers("/clock") == 1
        probe.spin_until(lambda: plant.poll() is not None, "the end of the run")
        assert plant.returncode == 0, log.read_text()
        probe.spin(0.2)
    clock = np.array(probe.clock)
    state_stamps = np.array([stamp for _, stamp, _ in probe.states])
    assert clock.size > 0 and np.all(np.diff(clock) > 0)
    assert clock[0] < 0.5e9 and state_stamps[0] < 0.5e9
    assert clock[-1] == state_stamps[-1] == 2_000 * MS
    # /clock at every joint-state sample (once its subscription matched): the clock is the state's stamp
    assert {stamp for stamp in state_stamps.tolist() if stamp >= clock[0]} == set(clock.tolist())


def test_jitter_spreads_the_sampling_instants_within_bounds(tmp_path, monkeypatch):
    jitters = {"joint_state": (0.002, STATE_PERIOD), "wrench": (0.0009, 0.002)}  # realised at 1 ms ticks
    overrides = (
        "stop_time:=3.0",
        f"driver.joint_state_jitter:={jitters['joint_state'][0]}",
        f"driver.wrench_jitter:={jitters['wrench'][0]}",
        "driver.seed:=7",
    )
    with free_running_plant(tmp_path, monkeypatch, *overrides) as (plant, probe, log):
        probe.spin_until(lambda: plant.poll() is not None, "the end of the run")
        assert plant.returncode == 0, log.read_text()
        probe.spin(0.2)
    sensors = {"joint_state": [stamp for _, stamp, _ in probe.states], "wrench": [stamp for _, stamp in probe.wrenches]}
    for name, stamps in sensors.items():
        jitter, period = jitters[name]
        intervals = np.diff(np.array(stamps)) * 1e-9
        spread = f"std {intervals.std() * 1e3:.3f} ms, {intervals.min():.4f} .. {intervals.max():.4f} s"
        print(f"{name}: jittered intervals {spread}")
        assert intervals.size > 500
        assert intervals.std() > 0.3 * jitter
        assert np.all(intervals >= period - 2 * jitter - 0.001 - 1e-12)
        assert np.all(intervals <= period + 2 * jitter + 0.001 + 1e-12)
        assert np.median(intervals) == pytest.approx(period, abs=0.0011)
        # realised at physics ticks
        assert np.all(np.array(stamps) % MS == np.array(stamps)[0] % MS)


def press_torque(normal_force: float = -10.0) -> np.ndarray:
    """J_q^T [lambda; 0] at the initial state: presses on the surface and leaves the robot at rest."""
    params = load_scenario(BASELINE).plant
    model, surface = build_model(params), build_surface(params)
    plant = build_plant(params, model, surface)
    kinematics = task_kinematics(model, surface, plant.q, plant.qd)
    return kinematics.joint_task_jacobian.T @ np.array([normal_force, 0.0])


@pytest.mark.realtime
@pytest.mark.parametrize("action", ["hold", "zero"])
def test_command_loss_holds_or_zeroes_the_torque(tmp_path, monkeypatch, action):
    command = press_torque()
    timeout = 0.1
    overrides = ("stop_time:=30.0", f"driver.on_command_loss:={action}", f"driver.command_timeout:={timeout}")
    with free_running_plant(tmp_path, monkeypatch, *overrides) as (plant, probe, log):
        assert probe.node.count_publishers("/effort_controller/commands") == 1  # this probe; the driver never waited
        probe.spin(0.2)
        probe.spin_until(lambda: probe.commands.get_subscription_count() >= 1, "the driver's command subscription")
        probe.spin(0.5, command)
        last_sent = probe.sent[-1]
        first_after = len(probe.states)
        probe.spin(0.6)
        lost_until = len(probe.states)
        resumed_sent = time.time_ns()
        probe.spin(0.3, command)  # commands resume
        resumed_until = time.time_ns()
        assert plant.poll() is None, log.read_text()
        assert stop(plant) == [0]  # before the resumed commands could time out again
    text = log.read_text()
    during_loss = probe.states[first_after:lost_until]
    assert len(during_loss) > 100
    if action == "hold":
        assert all(effort == command.tolist() for _, _, effort in during_loss)
        assert "holding the last torque" in text
    else:
        first_zero = next(i for i, (_, _, effort) in enumerate(during_loss) if effort == [0.0, 0.0])
        arrival, stamp, _ = during_loss[first_zero]
        assert all(effort == command.tolist() for _, _, effort in during_loss[:first_zero])
        assert all(effort == [0.0, 0.0] for _, _, effort in during_loss[first_zero:])
        print(f"zero torque stamped {(stamp - last_sent) * 1e-9:.4f} s after the last command")
        assert (stamp - last_sent) * 1e-9 < timeout + 2 * STATE_PERIOD
        assert (arrival - last_sent) * 1e-9 >= timeout  # not before the timeout has passed
        assert "applying zero torque" in text
    assert text.count(f"no command for {timeout} s") == 1
    assert text.count("commands resumed after") == 1
    # before the first command: the initial torque (zero preload); after the resumption: the command again
    assert probe.states[0][2] == [0.0, 0.0]
    after = [effort for arrival, _, effort in probe.states if resumed_sent + 0.05e9 < arrival < resumed_until]
    assert after and all(effort == command.tolist() for effort in after)
    stats = json.loads((tmp_path / "stats.json").read_text())
    print(f"plant stats: {json.dumps(stats)}")
    assert stats["command_loss_events"] == 1
    assert stats["commands"] == len(probe.sent)
    assert stats["state_to_command_latency_median_s"] is not None


def test_malformed_commands_are_refused_and_the_robot_goes_on(tmp_path, monkeypatch):
    """A command of the wrong size or with a NaN is never applied and never ends the driver."""
    command = press_torque()
    with free_running_plant(tmp_path, monkeypatch, "stop_time:=30.0", "driver.command_timeout:=5.0") as (
        plant,
        probe,
        log,
    ):
        probe.spin_until(lambda: probe.commands.get_subscription_count() >= 1, "the driver's command subscription")
        probe.spin(0.3, command)
        first_bad = len(probe.states)
        for bad in ([1.0, 2.0, 3.0], [], [float("nan"), 1.0], [float("inf"), 0.0]):
            probe.commands.publish(Float64MultiArray(data=bad))
            probe.spin(0.1)
        probe.spin(0.2)
        assert plant.poll() is None, log.read_text()
        assert stop(plant) == [0]
    after_bad = probe.states[first_bad + 2 :]
    assert len(after_bad) > 50
    assert all(effort == command.tolist() for _, _, effort in after_bad)
    text = log.read_text()
    assert "refused a command (size): command has 3 torques, expected 2" in text
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["commands_rejected"] == 4 and stats["commands"] == len(probe.sent)
    assert stats["commands_refused.size"] == 2 and stats["commands_refused.non_finite"] == 2


def thread_policies(pid: int) -> set[tuple[int, int]]:
    """(policy, priority) of every thread of process ``pid``, as the OS reports them from outside it."""
    tids = [int(tid) for tid in os.listdir(f"/proc/{pid}/task")]
    return {(os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority) for tid in tids}


@pytest.mark.parametrize("rights", ["granted", "refused"])
def test_driver_priority_runs_every_thread_at_sched_fifo_or_warns_naming_the_limit(tmp_path, monkeypatch, rights):
    """driver.priority: from t = 0 every thread of the simulator at SCHED_FIFO 20; without the right to,
    one warning naming RLIMIT_RTPRIO, and the robot streams on at normal priority."""
    preexec = without_realtime_rights if rights == "refused" else None
    overrides = ("stop_time:=1.0", "driver.priority:=20")
    with free_running_plant(tmp_path, monkeypatch, *overrides, preexec=preexec) as (plant, probe, log):
        policies = thread_policies(plant.pid)
        probe.spin_until(lambda: plant.poll() is not None, "the end of the run")
        assert plant.returncode == 0, log.read_text()
    lines = [line for line in log.read_text().splitlines() if "driver.priority: " in line]
    assert len(lines) == 1, log.read_text()
    if rights == "granted":
        assert policies == {(os.SCHED_FIFO, 20)}
        assert lines[0].startswith("[INFO]") and "SCHED_FIFO priority 20, every thread" in lines[0]
    else:
        assert policies == {(os.SCHED_OTHER, 0)}
        assert lines[0].startswith("[WARN]") and "SCHED_FIFO priority 20 refused" in lines[0]
        assert "RLIMIT_RTPRIO is 0" in lines[0] and "the simulator runs at normal priority" in lines[0]
    assert len(probe.states) > 150  # about 1 s of 200 Hz states, either way


def test_bad_driver_parameter_ends_the_node_naming_the_key(tmp_path):
    log = tmp_path / "plant_sim.log"
    arguments = ["--ros-args", "--params-file", str(BASELINE), "-p", "mode:=free_running"]
    plant = start_module(
        "adaptive_force_control_ros.nodes.plant_sim_node",
        [*arguments, "-p", "driver.joint_state_jitter:=0.003"],
        isolated_env(),
        log,
    )
    try:
        code = plant.wait(timeout=30)
    finally:
        stop(plant)
    assert code == 2
    assert "configuration error: plant_sim.driver.joint_state_jitter: 0.003 s must be below half" in log.read_text()


@pytest.mark.realtime
def test_a_stall_is_skipped_not_caught_up(tmp_path, monkeypatch):
    """A stopped driver process (SIGSTOP) resumes at the wall clock: simulated time slips, stamps stay gap-free."""
    stall = 0.4
    with free_running_plant(tmp_path, monkeypatch, "stop_time:=30.0") as (plant, probe, log):
        probe.spin(0.5)
        plant.send_signal(signal.SIGSTOP)
        time.sleep(stall)
        plant.send_signal(signal.SIGCONT)
        probe.spin(0.5)
        assert stop(plant) == [0], log.read_text()
    text = log.read_text()
    stats = json.loads((tmp_path / "stats.json").read_text())
    print(f"stall of {stall} s: {stats['physics_steps_skipped']} physics steps skipped")
    assert "fell behind the wall clock: skipped" in text and "simulated time slips" in text
    assert 0.75 * stall * 1000 < stats["physics_steps_skipped"] < 1.1 * stall * 1000
    stamps = np.array([stamp for _, stamp, _ in probe.states])
    assert np.all(np.diff(stamps) == 5 * MS)  # the physics did not jump: no gap in the stamps
    lag = (probe.states[-1][0] - probe.states[-1][1]) * 1e-9
    assert 0.75 * stall < lag < stall + 0.1  # behind the system clock by the skipped time
    assert stats["simulated_time_s"] < stats["wall_time_s"] - 0.75 * stall
