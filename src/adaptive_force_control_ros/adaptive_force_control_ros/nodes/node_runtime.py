"""Start-up, spin loop and shutdown shared by every node of this package.

What held up under CI-like load (ROS_NOTES): rclpy's own signal handlers off, SIGINT and
SIGTERM only set a flag, and the executor is spun with a timeout until the flag is set.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from contextlib import ExitStack

import rclpy
from rclpy.clock import Clock
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from adaptive_force_control.configuration.parameters import ConfigError

#: wall seconds the other nodes of a process go on after one of them asked to exit
DRAIN_SECONDS = 0.3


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


def clock_ns(clock: Clock) -> int:
    """``clock.now().nanoseconds`` without the Time object (a third of the cost, per message)."""
    handle = clock.handle
    with handle:
        return handle.get_now().nanoseconds


def make_executor() -> Executor:
    """rclpy's EventsExecutor (a third less latency per message here), or with AFC_EXECUTOR=single
    the SingleThreadedExecutor."""
    return SingleThreadedExecutor() if os.environ.get("AFC_EXECUTOR") == "single" else EventsExecutor()


class LoopThread:
    """A node spun on an executor of its own in a thread of its own (the controller's loop: its inputs'
    subscriptions and timers), apart from the executor of the process's main thread (parameters,
    services, diagnostics). ``on_start`` runs first in the new thread."""

    def __init__(self, node: Node, on_start: Callable[[], None]):
        self.executor = make_executor()
        self.executor.add_node(node)
        self.on_start = on_start
        self.stopping = False
        self.thread = threading.Thread(target=self.spin, name=f"{node.get_name()} loop", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def spin(self) -> None:
        self.on_start()
        while not self.stopping and rclpy.ok():
            self.executor.spin_once(timeout_sec=0.1)

    def stop(self) -> None:
        """Ends the thread (within one spin timeout) and its executor."""
        self.stopping = True
        if self.thread.is_alive():
            self.thread.join()
        self.executor.shutdown()


def run_node(factory: Callable[[], Node], argv: list[str] | None = None) -> int:
    """Create the node, spin until SIGINT/SIGTERM or its exit request, shut down cleanly; return the exit code."""
    return run_nodes({"": factory}, argv)


def run_nodes(factories: dict[str, Callable[[], Node]], argv: list[str] | None = None) -> int:
    """Create the nodes (in the given order) on one executor in this process, spin until SIGINT/SIGTERM or
    the first exit request, shut down cleanly; return the exit code (that node's, 2 on a configuration
    error, 0 when stopped by a signal).

    ``factories`` maps each node's name (used in messages when there are several) to what creates it.
    When one of several nodes asks to exit, it leaves the executor and the others go on for DRAIN_SECONDS,
    so that what it published last still reaches them (a recorder among them records it), as its peers
    in other processes go on until they are stopped. On SIGINT/SIGTERM the nodes with
    ``drained_on_stop`` (the recorder) go on alone for DRAIN_SECONDS, taking what was sent before.
    Every node is closed (``close()`` where it has one, then ``destroy_node()``) in the reverse
    order of creation.
    """
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"requested": False}

    def request_stop(signum, frame) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    composed = len(factories) > 1
    code = 0
    with ExitStack() as closing:
        closing.callback(rclpy.try_shutdown)
        try:
            nodes = []
            for name, factory in factories.items():
                try:
                    node = factory()
                except ConfigError as error:
                    raise ConfigError(f"{error} (node {name})" if composed else str(error)) from None
                closing.callback(node.destroy_node)
                if callable(getattr(node, "close", None)):
                    closing.callback(node.close)
                nodes.append(node)
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            exiting = None
            while not stop["requested"] and rclpy.ok() and (exiting := first_exit_request(nodes)) is None:
                executor.spin_once(timeout_sec=0.1)
            if exiting is not None:
                code, reason = exiting.exit_request
                logger = exiting.get_logger()
                (logger.info if code == 0 else logger.error)(
                    reason + (f" (exit status {code}; stopping the other nodes of this process)" if composed else "")
                )
                if composed:
                    executor.remove_node(exiting)
                    drain(executor)
            elif any(getattr(node, "drained_on_stop", False) for node in nodes):
                # stopped by a signal: the others stop first, and what they sent before it still
                # reaches the nodes that record it
                for node in nodes:
                    if not getattr(node, "drained_on_stop", False):
                        executor.remove_node(node)
                drain(executor)
        except ConfigError as error:
            print(f"configuration error: {error}", file=sys.stderr)
            code = 2
    return code


def first_exit_request(nodes: list[Node]) -> Node | None:
    """The first node that asked to end the process, if any."""
    for node in nodes:
        if getattr(node, "exit_request", None) is not None:
            return node
    return None


def drain(executor: Executor) -> None:
    """Spin the executor's nodes for DRAIN_SECONDS more (messages already sent are taken and handled)."""
    deadline = time.monotonic() + DRAIN_SECONDS
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
