"""The trajectory node's parameters (``trajectory``): r_pd and lambda_d of each task coordinate as
harmonics, and how the node publishes them on /reference."""

from __future__ import annotations

import math
from typing import Any

from adaptive_force_control.configuration.parameters import ConfigError, Spec
from adaptive_force_control.configuration.shared_schema import PAPER_MOTION
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


def trajectory_schema(shared: dict[str, Any]) -> dict[str, Spec]:
    """Harmonic coefficients per task coordinate; defaults are the paper's r_pd and f_nd."""
    schema: dict[str, Spec] = {
        "start_delay": Spec(
            "float",
            0.0,
            minimum=0.0,
            doc="ROS: the motion starts this long (s) after the first joint state; until then its start is held",
        ),
        "horizon": Spec("float", 1.0, minimum=1e-9, doc="ROS: each /reference message spans this long (s)"),
        "point_stride": Spec("int", 1, minimum=1, doc="ROS: sample times between two points of /reference"),
        "required_subscribers": Spec("int", 1, minimum=0, doc="ROS: /reference subscribers needed before publishing"),
        "max_stamp_lead": Spec(
            "float", 0.05, minimum=0.0, doc="ROS: ignore joint states stamped this far ahead of the node's clock (s)"
        ),
    }
    paper = {
        "motion": (PAPER_MOTION, [PAPER_MOTION], [0.5 * math.pi]),
        "force": (-15.0, [5.0], [math.pi]),
    }
    for group, key in (("motion", "task.motion_coordinates"), ("force", "task.constraint_coordinates")):
        offset, amplitudes, frequencies = paper[group]
        for name in shared[key]:
            prefix = f"{group}.{name}."
            schema[prefix + "offset"] = Spec("float", offset)
            schema[prefix + "amplitudes"] = Spec("float[]", amplitudes)
            schema[prefix + "frequencies"] = Spec("float[]", frequencies, doc="rad/s")
            schema[prefix + "phases"] = Spec("float[]", [0.0] * len(amplitudes))
    return schema


def check_trajectory(node: str, params: dict[str, Any], model: RobotModel, surface: ConstraintSurface) -> None:
    """Each coordinate's harmonics have as many amplitudes, frequencies and phases."""
    for group in ("motion", "force"):
        names = params["task.motion_coordinates" if group == "motion" else "task.constraint_coordinates"]
        for name in names:
            prefix = f"{group}.{name}."
            lengths = {len(params[prefix + key]) for key in ("amplitudes", "frequencies", "phases")}
            if len(lengths) != 1:
                raise ConfigError(
                    f"{node}.{prefix}amplitudes/frequencies/phases: need equal lengths, got "
                    f"{[len(params[prefix + key]) for key in ('amplitudes', 'frequencies', 'phases')]}"
                )
