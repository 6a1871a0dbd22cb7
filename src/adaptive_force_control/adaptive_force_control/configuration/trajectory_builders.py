"""The desired trajectory a trajectory section describes."""

from __future__ import annotations

from typing import Any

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
