"""The desired trajectory a trajectory section describes, and the horizons the trajectory node publishes of it."""

from __future__ import annotations

from typing import Any

from adaptive_force_control.trajectories.reference_publisher import ReferencePublisher
from adaptive_force_control.trajectories.trajectory import Harmonics, TaskTrajectory


def build_trajectory(params: dict[str, Any]) -> TaskTrajectory:
    def harmonics(group: str, names: list[str]) -> tuple[Harmonics, ...]:
        return tuple(
            Harmonics(
                params[f"{group}.{name}.offset"],
                tuple(params[f"{group}.{name}.amplitudes"]),
                tuple(params[f"{group}.{name}.frequencies"]),
                tuple(params[f"{group}.{name}.phases"]),
            )
            for name in names
        )

    return TaskTrajectory(
        harmonics("motion", params["task.motion_coordinates"]),
        harmonics("force", params["task.constraint_coordinates"]),
    )


def build_reference_publisher(params: dict[str, Any]) -> ReferencePublisher:
    """The horizons of /reference: knots every ``point_stride`` samples over ``horizon``, the motion
    starting ``start_delay`` after the first joint state."""
    point_period_ns = round(params["sample_time"] * 1e9) * params["point_stride"]
    points = max(2, round(params["horizon"] * 1e9 / point_period_ns) + 1)
    return ReferencePublisher(build_trajectory(params), point_period_ns, points, round(params["start_delay"] * 1e9))
