"""Parameters every node reads (the ``/**`` section): robot, surface, task coordinates, sensor frame.

The defaults are the paper's Section 4: the SCARA of (40) on the semicircle of (41).
"""

from __future__ import annotations

import math
from typing import Any

from adaptive_force_control.configuration.checks import check_lengths
from adaptive_force_control.configuration.parameters import ConfigError, Spec
from adaptive_force_control.configuration.robot_builders import ROBOT_MODELS, SURFACE_TYPES, build_model, build_surface
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface

#: R of (41) (m)
PAPER_RADIUS = 0.2
#: the paper's r_pd = -(R pi/6)(1 + cos(0.5 pi t)): its offset and amplitude (m)
PAPER_MOTION = -PAPER_RADIUS * math.pi / 6.0

SHARED_SCHEMA: dict[str, Spec] = {
    "use_sim_time": Spec("bool", False, doc="ROS 2: follow /clock (set by the run script for simulated runs)"),
    "sample_time": Spec("float", 0.005, minimum=1e-9, doc="controller and sensor sample time T (s)"),
    "joints": Spec("str[]", ["joint1", "joint2"], doc="joint names, in the order of the command array"),
    "robot.model": Spec(
        "str", "scara", choices=ROBOT_MODELS, doc="scara: the analytic SCARA of (40); urdf: a URDF through pinocchio"
    ),
    "robot.link_lengths": Spec("float[]", [0.36, 0.24], minimum=1e-6, doc="scara: l1, l2 (m)"),
    "robot.base_position": Spec("float[]", [-0.5, 0.0], doc="scara: base in the task frame (m); (-d, 0) in (40)"),
    "robot_description": Spec(
        "str", "", doc="urdf: the URDF text (as ros2_control's robot_description); empty: robot.description_file"
    ),
    "robot.description_file": Spec(
        "str", "", doc="urdf: URDF file path or package://<package>/<path>, read when robot_description is empty"
    ),
    "robot.tool_frame": Spec("str", "tool0", doc="urdf: the frame whose origin is the tool (contact) point"),
    "robot.coordinates": Spec(
        "str",
        "pose",
        choices=("pose", "planar"),
        doc="urdf: x = [tool position; roll-pitch-yaw from robot.orientation_reference] (6 joints), or the "
        "tool's (x, y) (2 joints); other joint counts are refused (lock joints to get there)",
    ),
    "robot.parameters": Spec(
        "str[]",
        ["*"],
        doc="urdf: beta: link names (their 10 inertial parameters), '*' (all) or combinations such as "
        "'0.36*link2.mx'; whatever they leave out is one known parameter, known_rest = 1 (docs/robots.md)",
    ),
    "robot.locked_joints": Spec("str", "", doc="urdf: joints held fixed, 'name=value, name=value' (rad or m)"),
    "robot.orientation_reference": Spec(
        "float[]", [0.0, 0.0, 0.0], doc="urdf pose: roll, pitch, yaw (rad) of the tool orientation where theta = 0"
    ),
    "robot.gravity": Spec("float[]", [0.0, 0.0, -9.81], doc="urdf: gravity in the URDF's world frame (m/s^2)"),
    "surface.type": Spec("str", "semicircle", choices=SURFACE_TYPES),
    "surface.radius": Spec("float", PAPER_RADIUS, minimum=1e-6, doc="R of (41), or of the sphere or cylinder (m)"),
    "surface.point": Spec("float[]", [0.0, 0.0, 0.0], doc="plane: a point o on it (m)"),
    "surface.normal": Spec("float[]", [0.0, 0.0, 1.0], doc="plane: normal n, towards the free side"),
    "surface.tangent": Spec(
        "float[]", [1.0, 0.0, 0.0], doc="plane: first tangent t1; sphere, cylinder: the reference direction"
    ),
    "surface.center": Spec("float[]", [0.0, 0.0, 0.0], doc="sphere: centre; cylinder: a point on the axis (m)"),
    "surface.axis": Spec("float[]", [0.0, 0.0, 1.0], doc="sphere: pole; cylinder: axis direction"),
    "task.constraint_coordinates": Spec("str[]", ["r_f"], doc="names of r_f entries"),
    "task.motion_coordinates": Spec("str[]", ["r_p"], doc="names of r_p entries"),
    "task.frame_id": Spec("str", "task", doc="name of the task frame (a wrench in it is F on the surface)"),
    "sensor.frame_id": Spec("str", "tool0", doc="wrist force sensor frame; turns with the tool"),
    "sensor.mounting_angle": Spec("float", 0.0, doc="sensor frame's rotation about z from the tool frame (rad)"),
}


def check_shared(node: str, params: dict[str, Any]) -> tuple[RobotModel, ConstraintSurface]:
    """The checks every node makes on the shared parameters; the robot model and surface they describe."""
    model, surface = build_model(params), build_surface(params)
    n, m = model.dof, surface.constraint_count
    if n != surface.dimension or model.position_dimension != surface.position_dimension:
        raise ConfigError(
            f"{node}.surface.type: the robot has {n} end-effector coordinates ({model.position_dimension} of position) "
            f"and a {params['surface.type']} here has {surface.dimension} ({surface.position_dimension} of position)"
        )
    check_lengths(node, params, {"joints": n})
    check_lengths(node, params, {"task.constraint_coordinates": m, "task.motion_coordinates": n - m})
    for source in ("parameters_source", "initial_parameters_source"):
        if params.get(source) == "description" and params["robot.model"] != "urdf":
            raise ConfigError(f"{node}.{source}: 'description' needs robot.model urdf (the SCARA has no URDF)")
    if len(set(params["joints"])) != n:
        raise ConfigError(f"{node}.joints: joint names must be distinct, got {params['joints']}")
    return model, surface
