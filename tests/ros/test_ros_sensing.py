"""The sensor chain through real ROS processes: lockstep with sensing on equals in-process; the tare service."""

from __future__ import annotations

import subprocess

import numpy as np
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from adaptive_force_control.analysis.results_io import read_series_csv
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.control.task_space import task_kinematics
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sensing.sensor_frames import sensor_reading
from support.ros_probe import ProbeNode
from support.ros_processes import ROOT, isolated_env, start_module, stop

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
#: every sensing effect at once: noise on all three, biases, a one-sample delay, drops on both streams
SENSING = {
    "seed": 7,
    "position_noise": 1e-5,
    "velocity_noise": 1e-4,
    "force_noise": 0.5,
    "position_bias": [1e-4, -2e-4],
    "force_bias": [0.3, -0.2],
    "delay": 1,
    "joint_state_drop": 0.05,
    "wrench_drop": 0.05,
}
TOLERANCES = {  # as in test_ros_stack: the wrench's frame rotations cost ~1e-16 each
    "q": 1e-12,
    "qd": 1e-11,
    "torque": 1e-9,
    "normal_force": 1e-9,
    "contact_force": 1e-9,
    "parameter_estimate": 1e-11,
    "friction_estimate": 1e-11,
    "motion_error": 1e-12,
}
QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def test_lockstep_with_sensing_on_reproduces_the_in_process_run(tmp_path):
    scenario_file = tmp_path / "sensing_on.yaml"
    scenario_file.write_text(yaml.safe_dump({"plant_sim": {"ros__parameters": {"sensing": SENSING}}}))
    out = tmp_path / "out"
    result = subprocess.run(
        ["./run.sh", "--scenario", str(scenario_file), "--duration", "1.0", "--out", str(out), "--no-figures"],
        cwd=ROOT,
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    reference = run(override_scenario(load_scenario(scenario_file), {"experiment": {"duration": 1.0}}))
    assert reference.termination == "completed"
    from_bag = read_series_csv(out / "timeseries.csv")
    rows = len(reference.time)
    assert rows < 201  # drops and the delay left samples uncomputed ...
    assert len(from_bag["time"]) == rows  # ... the same ones in both runners
    np.testing.assert_array_equal(np.round(from_bag["time"] / 0.005), np.round(reference.time / 0.005))
    for name, tolerance in TOLERANCES.items():
        difference = np.max(np.abs(from_bag[name].reshape(rows, -1) - reference.series[name].reshape(rows, -1)))
        assert difference < tolerance, f"{name}: max difference {difference:.3g} >= {tolerance}"
    # the measurements really were corrupted: the controller's lambda is not the plant's
    assert np.max(np.abs(reference.truth["normal_force"] - reference.series["normal_force"])) > 0.1


class TareProbe(ProbeNode):
    """The controller's side in lockstep: answers each joint state with the torque it is told to send."""

    def __init__(self, domain: int, torque: np.ndarray):
        super().__init__("tare_probe", domain)
        self.torque = torque
        self.answering = True
        self.states: list[int] = []
        self.wrenches: dict[int, np.ndarray] = {}
        node = self.node
        node.create_subscription(JointState, "/joint_states", self.on_state, QOS)
        node.create_subscription(WrenchStamped, "/ft_sensor/wrench", self.on_wrench, QOS)
        self.commands = node.create_publisher(Float64MultiArray, "/effort_controller/commands", QOS)
        self.tare = node.create_client(Trigger, "/plant_sim/tare_wrench")
        self.start()

    def on_state(self, msg: JointState) -> None:
        self.states.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        if self.answering:
            self.commands.publish(Float64MultiArray(data=self.torque.tolist()))

    def on_wrench(self, msg: WrenchStamped) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.wrenches[stamp] = np.array([msg.wrench.force.x, msg.wrench.force.y])


def test_tare_service_zeroes_the_reading_at_that_moment_and_names_the_load(tmp_path):
    """At rest under a 10 N preload with a sensor bias: the tare makes that reading zero, says 10 N was
    on the sensor, and a later load change to 15 N reads as the 5 N difference."""
    bias = np.array([0.4, -0.3])
    plant_params = {"initial_normal_force": [-10.0], "sensing.force_bias": bias.tolist()}
    scenario = override_scenario(load_scenario(BASELINE), {"plant": plant_params})
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)  # stuck by friction: it stays where it is
    kin = task_kinematics(model, surface, plant.q, plant.qd)
    pressing_harder = kin.joint_task_jacobian.T @ np.array([-15.0, 0.0])
    loaded = plant.measure()
    before = sensor_reading(model, loaded.position, loaded.contact_force, 0.0)
    plant.step(pressing_harder)
    after = sensor_reading(model, plant.measure().position, plant.measure().contact_force, 0.0)
    assert abs(np.linalg.norm(before) - 10.0) < 1e-9

    env = isolated_env()
    params_file = tmp_path / "tare.yaml"  # (a node's own section outranks a -p override: a file of its own)
    params_file.write_text(yaml.safe_dump({"plant_sim": {"ros__parameters": {**plant_params, "stop_time": 0.2}}}))
    args = ["--ros-args", "--params-file", str(params_file)]
    simulator = start_module("adaptive_force_control_ros.nodes.plant_sim_node", args, env, tmp_path / "plant.log")
    probe = TareProbe(int(env["ROS_DOMAIN_ID"]), loaded.applied_torque)
    try:
        probe.spin_until(lambda: len(probe.states) >= 10, "ten joint states")
        probe.answering = False  # the simulator now waits for the command of sample 10 (after this one)
        probe.spin_until(lambda: len(probe.states) >= 11, "the eleventh joint state")
        probe.spin_until(probe.tare.service_is_ready, "the tare service")
        future = probe.tare.call_async(Trigger.Request())
        probe.spin_until(future.done, "the tare reply")
        reply = future.result()
        probe.torque = pressing_harder
        probe.answering = True
        probe.commands.publish(Float64MultiArray(data=pressing_harder.tolist()))  # answers sample 10
        probe.spin_until(lambda: len(probe.states) >= 30, "joint states after the tare")
    finally:
        probe.close()
        stop(simulator)
    assert reply.success and "true load of 10 N" in reply.message, reply.message
    tare_stamp = 10 * 5_000_000  # the sample current when the tare came
    for stamp, reading in sorted(probe.wrenches.items()):
        if stamp <= tare_stamp:  # sampled before the tare: load + bias
            np.testing.assert_allclose(reading, before + bias, rtol=0, atol=1e-9)
        else:  # after: the load change, 15 N - 10 N, with neither the preload nor the bias
            np.testing.assert_allclose(reading, after - before, rtol=0, atol=1e-9)
    assert max(probe.wrenches) > tare_stamp + 10 * 5_000_000
