"""A stand-in "real robot driver" for the tests: not the project's simulator node.

It publishes /joint_states with its own joint order and an extra joint, and the wrench in
its own sensor frame ("ft_link", mounted at +90 degrees on the last link), computed here
independently of the project's sensor_frames module. Underneath it is the same rigid
plant, in lockstep, so the unchanged controller must reach the same result as with the
simulator. On exit it saves what it measured and applied to an .npz file.

    python standin_driver.py SCENARIO.yaml STOP_TIME OUTPUT.npz
"""

import math
import signal
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario

QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
MOUNTING = math.pi / 2


class StandInDriver(Node):
    def __init__(self, scenario_path: str, stop_time: float):
        super().__init__("standin_driver")
        params = load_scenario(scenario_path).plant
        self.model = build_model(params)
        self.plant = build_plant(params, self.model, build_surface(params))
        self.period_ns = round(params["sample_time"] * 1e9)
        self.stop_sample = round(stop_time / params["sample_time"])
        self.clock = self.create_publisher(Clock, "/clock", QOS)
        self.states = self.create_publisher(JointState, "/joint_states", QOS)
        self.wrench = self.create_publisher(WrenchStamped, "/ft_sensor/wrench", QOS)
        self.create_subscription(Float64MultiArray, "/effort_controller/commands", self.on_command, QOS)
        self.sample = 0
        self.started = False
        self.done = False
        self.log = {"time": [], "q": [], "qd": [], "torque": [], "contact_force": []}
        self.create_timer(0.02, self.start)
        self.create_timer(0.1, self.repeat_clock)
        self.last_publish = time.monotonic()

    def start(self):
        # joint states: the controller and the trajectory node (whose motion starts at the first one)
        ready = self.states.get_subscription_count() >= 2
        ready = ready and all(p.get_subscription_count() >= 1 for p in (self.clock, self.wrench))
        if self.started or not ready or self.count_publishers("/effort_controller/commands") < 1:
            return
        self.started = True
        self.publish()

    def repeat_clock(self):
        """Lockstep without a command for 0.1 s: repeat /clock for late-matching subscribers."""
        if self.started and not self.done and time.monotonic() - self.last_publish > 0.1:
            self.clock.publish(Clock(clock=rclpy.time.Time(nanoseconds=self.sample * self.period_ns).to_msg()))

    def publish(self):
        self.last_publish = time.monotonic()
        ns = self.sample * self.period_ns
        m = self.plant.measure()
        stamp = rclpy.time.Time(nanoseconds=ns).to_msg()
        self.clock.publish(Clock(clock=stamp))
        state = JointState()
        state.header.stamp = stamp
        state.name = ["joint2", "gripper", "joint1"]
        state.position = [m.position[1], 0.01, m.position[0]]
        state.velocity = [m.velocity[1], 0.0, m.velocity[0]]
        state.effort = [m.applied_torque[1], 0.0, m.applied_torque[0]]
        self.states.publish(state)
        angle = m.position[0] + m.position[1] + MOUNTING
        c, s = math.cos(angle), math.sin(angle)
        # the sensor feels -F (the surface pushing on the tool), in its own rotated frame
        reading = -np.array(
            [c * m.contact_force[0] + s * m.contact_force[1], -s * m.contact_force[0] + c * m.contact_force[1]]
        )
        wrench = WrenchStamped()
        wrench.header.stamp = stamp
        wrench.header.frame_id = "ft_link"
        wrench.wrench.force.x, wrench.wrench.force.y = float(reading[0]), float(reading[1])
        self.wrench.publish(wrench)
        for key, value in (
            ("time", ns * 1e-9),
            ("q", m.position),
            ("qd", m.velocity),
            ("contact_force", m.contact_force),
        ):
            self.log[key].append(value)

    def on_command(self, msg):
        torque = np.array(msg.data)
        self.log["torque"].append(torque)
        if self.sample >= self.stop_sample:
            self.done = True
            return
        self.plant.step(torque)
        self.sample += 1
        self.publish()


def main():
    scenario, stop_time, output = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    node = StandInDriver(scenario, stop_time)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop["flag"] and not node.done:
            executor.spin_once(timeout_sec=0.1)
    finally:
        np.savez(output, **{key: np.array(values) for key, values in node.log.items()})
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
