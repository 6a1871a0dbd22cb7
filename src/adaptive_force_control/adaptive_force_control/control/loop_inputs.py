"""The control loop's inputs as values: what a joint-state and a wrench message carry.

The controller node reads them off the messages rclpy delivers, the offline re-run off the
messages a bag reader decodes, and the in-process runner makes them from the simulated
sensors' readings: the loop validates them all alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class JointStateInput:
    """A sensor_msgs/JointState: its stamp, and per named joint a position and a velocity."""

    stamp_ns: int
    names: Sequence[str]
    position: Sequence[float]
    velocity: Sequence[float]


@dataclass(frozen=True, slots=True)
class WrenchInput:
    """A geometry_msgs/WrenchStamped: its stamp, frame, force (x, y, z) and torque (x, y, z)."""

    stamp_ns: int
    frame_id: str
    force: Sequence[float]
    torque: Sequence[float]
