"""The controller's three inputs, from messages into the core's ControlLoop, without any ROS import.

Fields are read by name, so a message as rclpy delivers it and as an MCAP reader decodes it
from a bag take the same path: the controller node and the offline re-run both feed the
loop through ``accept_input``.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from adaptive_force_control.control_loop import ControlLoop
from adaptive_force_control.input_validation import RejectedInputError

from .reference_conversion import reference_from_message, stamp_ns
from .topic_names import JOINT_STATES_TOPIC, REFERENCE_TOPIC, WRENCH_TOPIC

INPUT_TOPICS = (JOINT_STATES_TOPIC, WRENCH_TOPIC, REFERENCE_TOPIC)


def accept_input(
    loop: ControlLoop, topic: str, msg: Any, now_ns: int, received: Any = None
) -> RejectedInputError | None:
    """One joint state, wrench or /reference message into the loop; the error if it was refused.

    ``received`` is attached to a joint state (the node passes its arrival time)."""
    if topic == JOINT_STATES_TOPIC:
        return loop.accept_state(stamp_ns(msg.header.stamp), msg.name, msg.position, msg.velocity, now_ns, received)
    if topic == WRENCH_TOPIC:
        w = msg.wrench
        return loop.accept_wrench(
            stamp_ns(msg.header.stamp),
            msg.header.frame_id,
            (w.force.x, w.force.y, w.force.z),
            (w.torque.x, w.torque.y, w.torque.z),
            now_ns,
        )
    if topic == REFERENCE_TOPIC:
        return loop.accept_reference(partial(reference_from_message, msg, loop.constraints, loop.motions), now_ns)
    raise ValueError(f"{topic} is not an input of the controller (its inputs: {', '.join(INPUT_TOPICS)})")
