"""An rclpy node inside the test process, on the test's own domain: spin until a condition holds, then shut down."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from support.polling import poll_until


class ProbeNode:
    """Subclasses create their subscriptions and publishers on ``self.node``, then call ``start()``.

    It spins an EventsExecutor: at several hundred messages a second the SingleThreadedExecutor
    falls behind here.
    """

    def __init__(self, name: str, domain: int):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.executor = EventsExecutor(context=self.context)

    def start(self) -> None:
        self.executor.add_node(self.node)

    def spin_until(self, condition: Callable[[], bool], what: str, timeout: float = 30.0) -> None:
        poll_until(condition, what, timeout, between=lambda: self.executor.spin_once(timeout_sec=0.01))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
