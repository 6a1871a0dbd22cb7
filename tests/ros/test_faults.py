"""Faults injected into real processes: hostile messages, dead inputs, a killed controller, run-time
parameters, and nodes started all at once.

Every graph runs in real time (the simulator on the wall clock), on its own ROS domain, on
this machine only. The probe in the test process relays the topics it needs to interrupt or
to tell apart (the controller's commands go to /controller_out, and the probe forwards
them to the simulator, with hostile ones mixed in).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from support.ros_probe import ProbeNode
from support.ros_processes import ROOT, isolated_env, start_module, stop

#: every test here runs the loop with a real-time plant: its bounds need a machine with real-time margin
pytestmark = pytest.mark.realtime

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
PARAMS = ["--ros-args", "--params-file", str(BASELINE)]
#: hostile messages per fuzz run, and their rate (1/s): in CI 5 000 at 500/s (at 1 000/s the loop on
#: this shared 2-core VM lost contact in about 1 run in 6, at the motion's fastest phase); AFC_SOAK=1
#: sends 100 000 at 1 000/s, the rate the loop was measured to hold
SOAK = os.environ.get("AFC_SOAK") == "1"
FUZZ_MESSAGES = 100_000 if SOAK else 5_000
FUZZ_RATE = float(os.environ.get("AFC_FUZZ_RATE", "1000" if SOAK else "500"))
#: a configuration near the motion's (the values of hostile states that only fail on another count)
PLAUSIBLE_Q = np.array([0.75, -0.93])
#: for the tests that are not about the watchdogs: this shared 2-core VM stalls the graph for tens of
#: milliseconds now and then, which the default ages (0.05 s, 0.04 s) rightly treat as lost inputs
TOLERANT_CONTROLLER = ["-p", "watchdog.state_age:=0.5", "-p", "watchdog.wrench_age:=0.5"]
TOLERANT_PLANT = {"driver.command_timeout": 0.5}
TORQUE_LIMIT = 50.0  # limits.torque of the defaults
PERIOD = 0.005


def stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def start_stack(
    tmp_path: Path,
    env: dict,
    controller_args: list[str],
    plant: dict,
    readers: int,
    before_plant: Callable[[], None] | None = None,
) -> dict:
    """Trajectory, controller and a real-time plant_sim (brakes on until the first command) with the
    ``plant`` parameters over the baseline's (in a parameter file of their own: a node's entries in a
    file outrank -p); ``before_plant`` runs between the start of the others and the plant's."""
    sim = ["-p", "use_sim_time:=true"]
    overrides = tmp_path / "plant_overrides.yaml"
    overrides.write_text(json.dumps({"plant_sim": {"ros__parameters": plant}}))
    processes = {
        "trajectory": start_module(
            "adaptive_force_control_ros.nodes.trajectory_node", [*PARAMS, *sim], env, tmp_path / "trajectory.log"
        ),
        "controller": start_module(
            "adaptive_force_control_ros.nodes.controller_node",
            [*PARAMS, *sim, *controller_args],
            env,
            tmp_path / "controller.log",
        ),
    }
    if before_plant is not None:
        before_plant()
    processes["plant"] = start_module(
        "adaptive_force_control_ros.nodes.plant_sim_node",
        [
            *PARAMS,
            "--params-file",
            str(overrides),
            "-p",
            "mode:=realtime",
            "-p",
            f"required_state_subscribers:={readers}",
            "-p",
            f"stats_output:={tmp_path / 'plant_stats.json'}",
        ],
        env,
        tmp_path / "plant.log",
    )
    return processes


class ReportingProbe(ProbeNode):
    """A probe that keeps the controller's /diagnostics reports (subclasses add their topics, then start)."""

    def __init__(self, name: str, domain: int):
        super().__init__(name, domain)
        self.diagnostics: list[tuple[float, object]] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 100)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith("adaptive_controller"):
                self.diagnostics.append((time.monotonic(), status))

    def last_values(self) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.diagnostics[-1][1].values}


class LoopProbe(ReportingProbe):
    """Sees the plant's states (effort = the torque it applied), the controller's commands and diagnostics;
    relays the topics named in ``relays`` (source -> destination) unless paused."""

    def __init__(self, domain: int, commands_topic: str, relays: dict[str, tuple[type, str]]):
        super().__init__("fault_probe", domain)
        self.states: list[tuple[float, int, np.ndarray]] = []  # wall, stamp, applied torque
        self.commands: list[tuple[float, np.ndarray]] = []
        self.paused: set[str] = set()
        self.relayed: dict[str, object] = {}
        self.node.create_subscription(JointState, "/joint_states", self.on_state, 100)
        self.node.create_subscription(Float64MultiArray, commands_topic, self.on_command, 100)
        self.estimates: list[tuple[int, np.ndarray]] = []
        self.node.create_subscription(JointState, "/adaptive_controller/estimates", self.on_estimates, 100)
        for source, (kind, destination) in relays.items():
            publisher = self.node.create_publisher(kind, destination, 100)
            self.relayed[source] = publisher
            self.node.create_subscription(kind, source, self.relay(source, publisher), 100)
        self.start()

    def relay(self, source: str, publisher):
        def forward(msg) -> None:
            if source not in self.paused:
                publisher.publish(msg)

        return forward

    def on_estimates(self, msg: JointState) -> None:
        self.estimates.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, np.array(msg.position)))

    def on_state(self, msg: JointState) -> None:
        if list(msg.name) == ["joint1", "joint2"] and len(msg.effort) == 2:
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            self.states.append((time.monotonic(), ns, np.array(msg.effort)))

    def on_command(self, msg: Float64MultiArray) -> None:
        self.commands.append((time.monotonic(), np.array(msg.data)))

    def sim_time(self) -> float:
        return self.states[-1][1] * 1e-9 if self.states else 0.0

    def wait(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() > end, f"{seconds} s", timeout=seconds + 5)


# ----------------------------------------------------------------------------- hostile messages
def hostile_states(newest_ns: int, q: np.ndarray) -> list[tuple[str, JointState]]:
    """One joint state of every bad kind, each with the kind the controller must count it under."""
    names = ["joint1", "joint2"]

    def state(ns, name, position, velocity):
        msg = JointState(name=name, position=position, velocity=velocity)
        msg.header.stamp = stamp(ns)
        return msg

    good_q, good_v = [float(v) for v in q], [0.0, 0.0]
    ahead = newest_ns + 1_000_000  # 1 ms after the newest real state: it would be computed if accepted
    return [
        ("non_finite", state(ahead, names, good_q, [math.nan, 0.0])),
        ("non_finite", state(ahead, names, [math.inf, good_q[1]], good_v)),
        ("out_of_range", state(ahead, names, [1e300, good_q[1]], good_v)),
        ("out_of_range", state(ahead, names, good_q, [1e6, 0.0])),
        ("names", state(ahead, ["joint1"], good_q[:1], good_v[:1])),
        ("names", state(ahead, [], [], [])),
        ("names", state(ahead, ["joint1", "joint1", "joint2"], [*good_q, 0.0], [0.0, 0.0, 0.0])),
        ("size", state(ahead, names, good_q, [0.0])),
        ("stamp_ahead", state(newest_ns + 1_000_000 * 1_000_000_000, names, good_q, good_v)),
        ("stamp_behind", state(max(newest_ns - 5_000_000_000, 0), names, good_q, good_v)),
        ("jump", state(ahead, names, [good_q[0] + 3.0, good_q[1]], good_v)),
    ]


def hostile_wrenches(newest_ns: int) -> list[tuple[str, WrenchStamped]]:
    def wrench(ns, frame, fx=0.0, tz=0.0):
        msg = WrenchStamped()
        msg.header.stamp = stamp(ns)
        msg.header.frame_id = frame
        msg.wrench.force.x, msg.wrench.torque.z = fx, tz
        return msg

    return [
        ("non_finite", wrench(newest_ns, "tool0", fx=math.nan)),
        ("non_finite", wrench(newest_ns, "tool0", tz=-math.inf)),
        ("out_of_range", wrench(newest_ns, "tool0", fx=1e300)),
        ("frame", wrench(newest_ns, "elsewhere", fx=-15.0)),
        ("frame", WrenchStamped()),
        ("stamp_ahead", wrench(newest_ns + 1_000_000 * 1_000_000_000, "tool0", fx=-15.0)),
        ("stamp_behind", wrench(max(newest_ns - 5_000_000_000, 0), "tool0", fx=-15.0)),
    ]


def hostile_references(newest_ns: int) -> list[tuple[str, JointTrajectory]]:
    def reference(names, rows, effort=-15.0, steps=(0, 5_000_000)):
        msg = JointTrajectory(joint_names=names)
        msg.header.stamp = stamp(newest_ns)
        for offset, row in zip(steps, rows, strict=False):
            point = JointTrajectoryPoint(positions=row, velocities=[0.0] * len(row), accelerations=[0.0] * len(row))
            point.effort = [effort] + [0.0] * (len(row) - 1)
            point.time_from_start.nanosec = offset
            msg.points.append(point)
        return msg

    names = ["r_f", "r_p"]
    no_positions = reference(names, [[0.0, -0.1], [0.0, -0.1]])
    for point in no_positions.points:
        point.positions = []
    return [
        ("malformed", no_positions),
        ("malformed", reference(names, [[0.0, math.nan], [0.0, -0.1]])),
        ("malformed", reference(["r_p"], [[-0.1], [-0.1]])),
        ("malformed", JointTrajectory(joint_names=names)),
        ("malformed", reference(names, [[0.0, -0.1], [0.0, -0.1]], steps=(5_000_000, 0))),
        ("out_of_range", reference(names, [[0.0, -0.1], [0.0, -0.1]], effort=-1e4)),
        ("out_of_range", reference(names, [[0.0, 5.0], [0.0, 5.0]])),
    ]


def hostile_commands() -> list[tuple[str, Float64MultiArray]]:
    return [
        ("size", Float64MultiArray(data=[1.0, 2.0, 3.0])),
        ("size", Float64MultiArray(data=[])),
        ("non_finite", Float64MultiArray(data=[math.nan, 0.0])),
        ("non_finite", Float64MultiArray(data=[0.0, -math.inf])),
        ("out_of_range", Float64MultiArray(data=[1e300, 0.0])),
    ]


class Fuzzer(ReportingProbe):
    """Hostile messages of every kind at the controller and the simulator, at a steady rate.

    It reads only what it needs, so that it keeps up however many messages it sends: the
    simulated time from /clock (to stamp its messages near the loop's time), the controller's
    ~/signals (the torque it commanded, whether it controls), its estimates and /diagnostics.
    """

    def __init__(self, domain: int):
        super().__init__("fuzzer", domain)
        self.publishers = {
            "state": self.node.create_publisher(JointState, "/joint_states", 100),
            "wrench": self.node.create_publisher(WrenchStamped, "/ft_sensor/wrench", 100),
            "reference": self.node.create_publisher(JointTrajectory, "/reference", 100),
            "command": self.node.create_publisher(Float64MultiArray, "/effort_controller/commands", 100),
        }
        self.sent: dict[str, dict[str, int]] = {topic: {} for topic in self.publishers}
        self.total = 0
        self.round = 0
        self.clock_ns = 0
        self.torques: list[np.ndarray] = []  # the controller's commanded torque, from ~/signals
        self.controlling: list[float] = []
        self.estimates_finite = True
        self.node.create_subscription(Clock, "/clock", self.on_clock, 100)
        self.node.create_subscription(JointState, "/adaptive_controller/signals", self.on_signals, 100)
        self.node.create_subscription(JointState, "/adaptive_controller/estimates", self.on_estimates, 100)
        self.start()

    def on_clock(self, msg: Clock) -> None:
        self.clock_ns = max(self.clock_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def on_signals(self, msg: JointState) -> None:
        values = dict(zip(msg.name, msg.position, strict=True))
        self.torques.append(np.array([values["torque.joint1"], values["torque.joint2"]]))
        self.controlling.append(values["controlling"])

    def on_estimates(self, msg: JointState) -> None:
        self.estimates_finite &= bool(np.all(np.isfinite(msg.position)))

    def send_some(self, count: int) -> None:
        """``count`` hostile messages, cycling through every kind of every input."""
        batches = [
            ("state", hostile_states(self.clock_ns, PLAUSIBLE_Q)),
            ("wrench", hostile_wrenches(self.clock_ns)),
            ("reference", hostile_references(self.clock_ns)),
            ("command", hostile_commands()),
        ]
        flat = [(topic, kind, msg) for topic, batch in batches for kind, msg in batch]
        for _ in range(count):
            topic, kind, msg = flat[self.round % len(flat)]
            self.round += 1
            self.publishers[topic].publish(msg)
            self.sent[topic][kind] = self.sent[topic].get(kind, 0) + 1
            self.total += 1


@pytest.mark.soak
def test_hostile_messages_are_all_refused_and_cost_no_sample(tmp_path):
    """Bad messages of every kind (5 000 at 500/s; AFC_SOAK=1: 100 000 at 1 000/s) at the controller and
    the simulator while the loop runs: no crash, only finite commands within the torque limit, every bad
    message counted, and the samples answered as without them."""
    env = isolated_env()
    duration = 4.0 + FUZZ_MESSAGES / FUZZ_RATE
    processes = start_stack(tmp_path, env, TOLERANT_CONTROLLER, {"stop_time": duration, **TOLERANT_PLANT}, readers=2)
    fuzzer = Fuzzer(int(env["ROS_DOMAIN_ID"]))
    try:
        fuzzer.spin_until(
            lambda: fuzzer.clock_ns > 2_000_000_000 and fuzzer.diagnostics, "2 s of simulated time, a report", 60
        )
        before = fuzzer.last_values()
        started = time.monotonic()
        while fuzzer.total < FUZZ_MESSAGES:
            fuzzer.executor.spin_once(timeout_sec=0.001)
            due = int((time.monotonic() - started) * FUZZ_RATE)
            if due > fuzzer.total:
                fuzzer.send_some(min(due - fuzzer.total, FUZZ_MESSAGES - fuzzer.total))
            assert all(p.poll() is None for p in processes.values()), "a node exited under fuzzing"
        fuzz_wall = time.monotonic() - started
        deadline = time.monotonic() + 1.0
        fuzzer.spin_until(lambda: time.monotonic() > deadline, "the last reports")
        after = fuzzer.last_values()
        fuzzer.spin_until(lambda: processes["plant"].poll() is not None, "the plant's stop_time", timeout=60)
    finally:
        codes = stop(*processes.values())
        fuzzer.close()
    logs = {name: (tmp_path / f"{name}.log").read_text()[-3000:] for name in processes}
    assert codes == [0, 0, 0], logs
    torques = np.array(fuzzer.torques)
    assert np.all(np.isfinite(torques)), "a non-finite command"
    assert np.max(np.abs(torques)) <= TORQUE_LIMIT
    assert fuzzer.estimates_finite
    assert all(fuzzer.controlling), "the controller left control"
    assert not any(k.startswith("safety.entries") for k in after), after
    # every bad message counted under its kind
    counted = {}
    for topic, name in {"state": "/joint_states", "wrench": "/ft_sensor/wrench", "reference": "/reference"}.items():
        for kind, sent in fuzzer.sent[topic].items():
            counted[(name, kind)] = (int(after.get(f"rejected.{name}.{kind}", 0)), sent)
    stats = json.loads((tmp_path / "plant_stats.json").read_text())
    for kind, sent in fuzzer.sent["command"].items():
        counted[("command", kind)] = (stats.get(f"commands_refused.{kind}", 0), sent)
    print("rejected (counted, sent):", counted)
    assert all(got == sent for got, sent in counted.values()), counted
    # the samples were answered as well as before the fuzzing
    states = int(after["total.states"]) - int(before["total.states"])
    computed = int(after["total.computed"]) - int(before["total.computed"])
    missed_before = 1.0 - int(before["total.computed"]) / int(before["total.states"])
    print(
        f"fuzz: {fuzzer.total} hostile messages in {fuzz_wall:.2f} s ({fuzzer.total / fuzz_wall:.0f}/s); "
        f"the controller computed {computed} of {states} states meanwhile ({missed_before:.2%} missed before); "
        f"max |torque| {np.max(np.abs(torques)):.2f} N m"
    )
    assert states - computed <= 0.1 * states  # (fewer than the bad messages by far: one is never a sample)


def test_killing_the_controller_makes_the_simulator_stop_applying_its_command(tmp_path):
    """Real time: after SIGKILL of the controller the simulator applies zero torque once its command
    timeout (0.04 s = 8 samples) has run out: the state that reports it is the 9th to 11th sample."""
    env = isolated_env()
    processes = start_stack(tmp_path, env, [], {"stop_time": 30.0, "unilateral_contact": False}, readers=3)
    probe = LoopProbe(int(env["ROS_DOMAIN_ID"]), "/effort_controller/commands", {})
    try:
        probe.spin_until(
            lambda: probe.sim_time() > 1.5 and len(probe.commands) > 50, "1.5 s of simulated time, commands seen", 60
        )
        processes["controller"].kill()
        processes["controller"].wait()
        probe.wait(0.5)
    finally:
        codes = stop(*processes.values())
        probe.close()
    last_command = probe.commands[-1][0]
    after = [(wall, ns, effort) for wall, ns, effort in probe.states if wall > last_command]
    first_zero = next(i for i, (_, _, effort) in enumerate(after) if not np.any(effort))
    assert np.any(after[0][2]), "the last command was still applied right after it"
    print(f"controller killed: the simulator applied zero torque {first_zero + 1} samples after the last command")
    # timeout 8 samples, the tick's phase, the sample that reports it (9 here), and the wall timer's jitter
    assert first_zero + 1 <= 12
    assert all(not np.any(effort) for _, _, effort in after[first_zero:])
    assert "no command for 0.04 s: applying zero torque" in (tmp_path / "plant.log").read_text()
    assert codes[2] == 0


@pytest.mark.parametrize("lost", ["wrench", "reference"])
def test_a_lost_input_puts_the_controller_in_its_safe_state_and_it_recovers(tmp_path, lost):
    """The wrench (or /reference) stops: within its watchdog age the controller commands the safe
    (zero) torque and says so; when it comes back, control resumes after 10 fault-free samples."""
    env = isolated_env()
    topic, kind = {"wrench": ("/ft_sensor/wrench", WrenchStamped), "reference": ("/reference", JointTrajectory)}[lost]
    relayed = f"/relayed{topic.replace('/', '_')}"
    age = {"wrench": 0.05, "reference": 0.75}[lost]
    #: the reference is stale by its age, or as soon as the newest state is past its last point
    said = {"wrench": (f"no valid {topic}",), "reference": (f"no valid {topic}", f"the {topic} trajectory ends")}[lost]
    probe = LoopProbe(int(env["ROS_DOMAIN_ID"]), "/effort_controller/commands", {topic: (kind, relayed)})
    processes = {}
    try:
        processes = start_stack(
            tmp_path,
            env,
            ["-r", f"{topic}:={relayed}"],
            {"stop_time": 30.0, "unilateral_contact": False},
            readers=3,
            before_plant=lambda: probe.spin_until(
                lambda: probe.relayed[topic].get_subscription_count() >= 1, "the relay to the controller"
            ),
        )
        probe.spin_until(lambda: probe.sim_time() > 2.0, "2 s of simulated time", timeout=60)
        probe.paused.add(topic)
        cut = probe.sim_time()
        probe.spin_until(lambda: probe.sim_time() > cut + age + 1.0, "the outage", timeout=30)
        probe.paused.discard(topic)
        back = probe.sim_time()
        probe.spin_until(lambda: probe.sim_time() > back + 2.0, "2 s after it", timeout=30)
    finally:
        codes = stop(*processes.values())
        probe.close()
    log = (tmp_path / "controller.log").read_text()
    assert any(f"safe state (zero torque): {reason}" in log for reason in said)
    applied = [(ns * 1e-9, effort) for _, ns, effort in probe.states]
    zero_from = next(t for t, effort in applied if t > cut and not np.any(effort))
    print(f"{lost} lost at t = {cut:.3f} s: zero torque applied from {zero_from:.3f} s ({zero_from - cut:.3f} s)")
    assert zero_from - cut <= age + 0.05
    resumed = next((t for t, effort in applied if t > back and np.any(effort)), None)
    last = probe.diagnostics[-1][1]
    assert resumed is not None, (last.message, {kv.key: kv.value for kv in last.values})
    print(f"{lost} back at t = {back:.3f} s: control resumed at {resumed:.3f} s")
    assert resumed - back <= 0.75 + 0.2 if lost == "reference" else resumed - back <= 0.2
    assert "control resumed after" in log
    safe_reports = [s for _, s in probe.diagnostics if s.message.startswith("SAFE STATE")]
    assert safe_reports and any(reason in safe_reports[0].message for reason in said)
    assert "control resumed after" in log
    assert codes == [0, 0, 0]


def set_parameters(probe: LoopProbe, values: dict[str, object]) -> list:
    client = probe.node.create_client(SetParameters, "/adaptive_controller/set_parameters")
    probe.spin_until(lambda: client.service_is_ready(), "the parameter service")
    parameters = []
    for name, value in values.items():
        if isinstance(value, bool):
            v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        elif isinstance(value, list) and all(isinstance(x, str) for x in value):
            v = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
        parameters.append(Parameter(name=name, value=v))
    future = client.call_async(SetParameters.Request(parameters=parameters))
    probe.spin_until(future.done, "the parameter service's answer")
    return future.result().results


def call(probe: LoopProbe, kind: type, name: str, request) -> object:
    client = probe.node.create_client(kind, name)
    probe.spin_until(lambda: client.service_is_ready(), name)
    future = client.call_async(request)
    probe.spin_until(future.done, f"the answer of {name}")
    return future.result()


def estimates_between(probe: LoopProbe, start: float, end: float) -> list[np.ndarray]:
    return [e for ns, e in probe.estimates if start < ns * 1e-9 < end]


def test_run_time_parameters_and_the_estimator_services(tmp_path):
    """A bad value and a start-up-only parameter are refused with the reason; `adaptation: false` is
    applied (the estimates stop moving); ~/freeze_adaptation holds them and releases them;
    ~/reset_estimates puts them back at their initial values at the next sample."""
    env = isolated_env()
    processes = start_stack(tmp_path, env, TOLERANT_CONTROLLER, {"stop_time": 30.0, **TOLERANT_PLANT}, readers=3)
    probe = LoopProbe(int(env["ROS_DOMAIN_ID"]), "/effort_controller/commands", {})
    marks = {}
    try:
        probe.spin_until(
            lambda: probe.sim_time() > 1.0 and len(probe.estimates) > 100, "1 s of simulated time, estimates", 60
        )
        refused = set_parameters(probe, {"tracking_gain": [-1.0, -1.0]})
        assert not refused[0].successful and "tracking_gain" in refused[0].reason
        restart = set_parameters(probe, {"joints": ["a", "b"]})
        assert not restart[0].successful and "restart" in restart[0].reason
        marks["frozen"] = probe.sim_time()
        assert call(probe, SetBool, "/adaptive_controller/freeze_adaptation", SetBool.Request(data=True)).success
        probe.wait(0.5)
        marks["released"] = probe.sim_time()
        assert call(probe, SetBool, "/adaptive_controller/freeze_adaptation", SetBool.Request(data=False)).success
        probe.wait(0.5)
        marks["reset"] = probe.sim_time()
        answer = call(probe, Trigger, "/adaptive_controller/reset_estimates", Trigger.Request())
        assert answer.success and "0.18" in answer.message
        probe.wait(0.3)
        applied = set_parameters(probe, {"adaptation": False})
        assert applied[0].successful, applied[0].reason
        marks["off"] = probe.sim_time()
        probe.wait(1.0)
    finally:
        codes = stop(*processes.values())
        probe.close()
    moving = estimates_between(probe, marks["frozen"] - 0.3, marks["frozen"] - 0.05)
    assert np.linalg.norm(moving[-1] - moving[0]) > 0.0, "the estimates were moving"
    frozen = estimates_between(probe, marks["frozen"] + 0.1, marks["released"] - 0.05)
    assert len(frozen) > 20 and all(np.array_equal(e, frozen[0]) for e in frozen), "frozen holds them"
    released = estimates_between(probe, marks["released"] + 0.1, marks["reset"] - 0.05)
    assert np.linalg.norm(released[-1] - released[0]) > 0.0, "released, they move again"
    after_reset = estimates_between(probe, marks["reset"], marks["reset"] + 0.3)
    initial = np.array([0.18, 0.18, 1.8, 0.0])
    assert any(np.array_equal(e, initial) for e in after_reset), "reset gives the initial values"
    off = estimates_between(probe, marks["off"] + 0.1, marks["off"] + 1.0)
    assert len(off) > 50 and all(np.array_equal(e, off[0]) for e in off), "adaptation off holds them"
    log = (tmp_path / "controller.log").read_text()
    assert "parameter change refused" in log and "parameters applied" in log
    assert "adaptation frozen" in log and "estimates reset" in log
    assert codes == [0, 0, 0]


def test_start_up_order_does_not_matter_in_real_time(tmp_path):
    """10 real-time runs with every node started at the same moment: each completes in contact."""
    outcomes = []
    for run in range(10):
        env = isolated_env()
        out = tmp_path / f"run{run}"
        out.mkdir()
        processes = start_stack(out, env, TOLERANT_CONTROLLER, {"stop_time": 1.0, **TOLERANT_PLANT}, readers=2)
        try:
            code = processes["plant"].wait(timeout=60)
        finally:
            stop(*processes.values())
        outcomes.append(code)
        assert code == 0, (out / "plant.log").read_text()
    print(f"start-up order: {outcomes.count(0)} of {len(outcomes)} runs completed")
    assert outcomes == [0] * 10
