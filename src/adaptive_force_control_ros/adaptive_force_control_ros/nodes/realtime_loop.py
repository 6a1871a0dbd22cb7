"""The controller's real-time process (docs/realtime.md): the ``realtime.*`` options applied, the garbage
collector's bookkeeping, the loop's own node, executor and thread, and what /diagnostics says of them."""

from __future__ import annotations

import sys
import threading

from rclpy.node import Node
from rclpy.parameter import Parameter

from adaptive_force_control_ros.nodes.node_runtime import LoopThread
from adaptive_force_control_ros.nodes.realtime_process import (
    GarbageCollection,
    RealtimeOptions,
    apply_process_options,
    locked_kb,
    thread_state,
)

#: with the loop on its own thread: the longest the loop waits for the GIL held by the main thread
#: (CPython's default, 5 ms, is a whole period at 200 Hz)
LOOP_SWITCH_INTERVAL = 1e-4


def loop_node(node: Node, options: RealtimeOptions) -> Node:
    """The node that holds the loop's subscriptions and timers: ``node`` itself, or with
    realtime.loop_thread a hidden node ``_<name>_loop`` (with no /clock subscription of its own:
    the loop reads ``node``'s clock)."""
    if not options.loop_thread:
        return node
    sim_time_off = Parameter("use_sim_time", Parameter.Type.BOOL, False)
    return Node(f"_{node.get_name()}_loop", start_parameter_services=False, parameter_overrides=[sim_time_off])


class RealtimeProcess:
    """Made once the node is built: the collector frozen (all of start-up is made) and the OS options
    applied (each refusal a warning); then ``start()`` starts the loop's own thread, which inherits the
    scheduling and affinity."""

    def __init__(self, node: Node, options: RealtimeOptions, loop: Node):
        self.node = node
        self.loop = loop
        self.collector = GarbageCollection(idle=options.idle_gc)
        self.outcomes = apply_process_options(options)
        logger = node.get_logger()
        for outcome in self.outcomes:
            if outcome.state == "refused":
                logger.warning(f"realtime.{outcome.option}: {outcome.detail}")
            elif outcome.state == "on":
                logger.info(f"realtime.{outcome.option}: {outcome.detail}")
        self.loop_native_id = threading.get_native_id()
        self.thread: LoopThread | None = None

    def start(self) -> None:
        """The loop's own thread, with realtime.loop_thread (the node's last step of start-up)."""
        if self.loop is not self.node:
            sys.setswitchinterval(LOOP_SWITCH_INTERVAL)
            self.thread = LoopThread(self.loop, self.on_loop_start)
            self.thread.start()

    def on_loop_start(self) -> None:
        self.loop_native_id = threading.get_native_id()
        self.node.get_logger().info(f"loop thread: {thread_state()}")

    def refused(self) -> str | None:
        """The refused options' names, or None."""
        names = [f"realtime.{outcome.option}" for outcome in self.outcomes if outcome.state == "refused"]
        return ", ".join(names) or None

    def values(self) -> dict[str, object]:
        """Each option's state and detail, the loop's and this (the services') thread as the OS has them,
        the locked memory and the collector's counts."""
        values: dict[str, object] = {}
        for outcome in self.outcomes:
            values[f"realtime.{outcome.option}"] = outcome.state
            values[f"realtime.{outcome.option}.detail"] = outcome.detail
        values["realtime.loop_thread"] = "on" if self.thread is not None else "off"
        for name, state in (("loop", thread_state(self.loop_native_id)), ("services", thread_state())):
            values.update({f"threads.{name}.{key}": value for key, value in state.items()})
        values["realtime.locked_kb"] = locked_kb()
        values.update(self.collector.values())
        return values

    def close(self) -> None:
        """The loop's thread stopped and its node destroyed; the collector as it was."""
        if self.thread is not None:
            self.thread.stop()
            self.loop.destroy_node()
        self.collector.close()
