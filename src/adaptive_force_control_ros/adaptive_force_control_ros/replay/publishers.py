"""The player's publishers: one per played topic, of its recorded type, with the QoS of its plan."""

from __future__ import annotations

import time
from dataclasses import dataclass

from rclpy.duration import Duration
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import (
    InvalidQoSProfileException,
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSLivelinessPolicy,
    QoSProfile,
    QoSReliabilityPolicy,
)

from adaptive_force_control_ros.bags.recorded_qos import RecordedQos
from adaptive_force_control_ros.bags.recorder_node import message_class
from adaptive_force_control_ros.replay.plan import TopicPlan

#: wall seconds the player waits at its end for its reliable subscribers to acknowledge what it sent
ACKNOWLEDGE_TIMEOUT = 10.0


@dataclass
class PlayedTopic:
    plan: TopicPlan
    publisher: Publisher
    published: int = 0


def rclpy_qos(qos: RecordedQos) -> QoSProfile:
    return QoSProfile(
        history=QoSHistoryPolicy.get_from_short_key(qos.history),
        depth=qos.depth,
        reliability=QoSReliabilityPolicy.get_from_short_key(qos.reliability),
        durability=QoSDurabilityPolicy.get_from_short_key(qos.durability),
        deadline=Duration(nanoseconds=qos.deadline_ns),
        lifespan=Duration(nanoseconds=qos.lifespan_ns),
        liveliness=QoSLivelinessPolicy.get_from_short_key(qos.liveliness),
        liveliness_lease_duration=Duration(nanoseconds=qos.liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


def create_publishers(node: Node, plans: list[TopicPlan]) -> dict[str, PlayedTopic]:
    """A publisher per plan whose type is installed and whose QoS and name rclpy takes (the others are
    named in a warning), by bag topic name."""
    played = {}
    log = node.get_logger()
    for plan in plans:
        try:
            publisher = node.create_publisher(message_class(plan.type_name), plan.output, rclpy_qos(plan.qos))
        except (ImportError, AttributeError, ValueError) as error:
            log.warning(f"not playing {plan.name}: type {plan.type_name} is not available ({error})")
            continue
        except (InvalidQoSProfileException, InvalidTopicNameException) as error:
            log.warning(f"not playing {plan.name}: no publisher for it ({error})")
            continue
        played[plan.name] = PlayedTopic(plan, publisher)
        renamed = f" as {plan.output}" if plan.output != plan.name else ""
        note = f"; {plan.qos_note}" if plan.qos_note else ""
        log.info(f"publishing {plan.name}{renamed} [{plan.type_name}] ({plan.qos.describe()}{note})")
    return played


def wait_for_acknowledgements(node: Node, publishers: list[Publisher | None]) -> list[str]:
    """Wait until every reliable subscriber has acknowledged what ``publishers`` sent (what a process that
    exits sooner has not yet delivered is lost), at most ACKNOWLEDGE_TIMEOUT s in all; warn of (and return)
    the topics still waiting then."""
    deadline = time.monotonic() + ACKNOWLEDGE_TIMEOUT
    waiting = []
    for publisher in publishers:
        left = Duration(seconds=max(0.0, deadline - time.monotonic()))
        if publisher is not None and not publisher.wait_for_all_acked(left):
            waiting.append(publisher.topic_name)
    if waiting:
        node.get_logger().warning(
            f"{', '.join(waiting)}: not all acknowledged by their subscribers within {ACKNOWLEDGE_TIMEOUT:g} s; "
            "a subscriber that is too slow may lack the last messages"
        )
    return waiting
