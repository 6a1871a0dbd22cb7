"""The ROS package's ROS-free helpers: the log throttle and the topic names of a node's relative topics."""

from __future__ import annotations

from adaptive_force_control_ros.interface.topic_names import GROUND_TRUTH_TOPIC, SIGNALS_TOPIC, node_topic
from adaptive_force_control_ros.nodes import log_throttle
from adaptive_force_control_ros.nodes.log_throttle import LogThrottle


def test_the_throttle_lets_one_line_through_per_period_and_a_reset_lets_the_next_one(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(log_throttle.time, "monotonic", lambda: now[0])
    throttle = LogThrottle(2.0)
    assert throttle.allow()
    now[0] = 101.9
    assert not throttle.allow()
    now[0] = 102.0
    assert throttle.allow()  # 2 s after the last one let through
    now[0] = 102.5
    assert not throttle.allow()
    throttle.reset()
    assert throttle.allow()


def test_a_nodes_relative_topic_gets_the_nodes_name_with_or_without_its_slash():
    assert node_topic("adaptive_controller", SIGNALS_TOPIC) == "/adaptive_controller/signals"
    assert node_topic("/adaptive_controller", SIGNALS_TOPIC) == "/adaptive_controller/signals"
    assert node_topic("/plant_sim/", GROUND_TRUTH_TOPIC) == "/plant_sim/ground_truth"
