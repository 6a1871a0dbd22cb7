"""Start-up, spin loop and shutdown shared by every node of this package.

What held up under CI-like load (ROS_NOTES): rclpy's own signal handlers off, SIGINT and
SIGTERM only set a flag, and the executor is spun with a timeout until the flag is set.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from adaptive_force_control.parameters import ConfigError


class StoppableNode(Node):
    """A node that can end its process from a callback: request_exit(code, reason), then return.

    (Raising out of a callback would do too, but rclpy's executors log that as FATAL.)
    """

    def __init__(self, name: str):
        super().__init__(name)
        self.exit_request: tuple[int, str] | None = None

    def request_exit(self, code: int, reason: str) -> None:
        if self.exit_request is None:
            self.exit_request = (code, reason)


def make_executor() -> Executor:
    """rclpy's EventsExecutor (a third less latency per message here), or with AFC_EXECUTOR=single
    the SingleThreadedExecutor."""
    return SingleThreadedExecutor() if os.environ.get("AFC_EXECUTOR") == "single" else EventsExecutor()


def run_node(factory: Callable[[], Node], argv: list[str] | None = None) -> int:
    """Create the node, spin until SIGINT/SIGTERM or its exit request, shut down cleanly; return the exit code."""
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"requested": False}

    def request_stop(signum, frame) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    node = None
    code = 0
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        while not stop["requested"] and rclpy.ok() and getattr(node, "exit_request", None) is None:
            executor.spin_once(timeout_sec=0.1)
        if getattr(node, "exit_request", None) is not None:
            code, reason = node.exit_request
            (node.get_logger().info if code == 0 else node.get_logger().error)(reason)
    except ConfigError as error:
        print(f"configuration error: {error}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
