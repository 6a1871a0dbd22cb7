"""The robot model, the surface and the plant's engine a scenario's parameters describe.

``robot.model`` scara is the analytic SCARA of (40); urdf is any URDF through pinocchio
(models/urdf_robot.py), read from ``robot_description`` (the URDF text, the ROS way) or
``robot.description_file``. The plant adds its ``payload.*`` to its own copy of the model,
so the controller's model is the URDF as given: the payload is what it does not know.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.models.payload import Payload
from adaptive_force_control.models.robot_description import read_robot_description
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.surfaces.cylinder import Cylinder
from adaptive_force_control.surfaces.plane import Plane
from adaptive_force_control.surfaces.sphere import Sphere
from adaptive_force_control.surfaces.surface import ConstraintSurface, Semicircle

ROBOT_MODELS = ("scara", "urdf")
SURFACE_TYPES = ("semicircle", "plane", "sphere", "cylinder")
PLANT_ENGINES = ("rigid", "mujoco")
#: where the estimates start / the plant's true parameters come from
PARAMETER_SOURCES = ("list", "description")


def robot_description(params: dict[str, Any]) -> str:
    """The URDF text: ``robot_description`` if given, else the file ``robot.description_file``."""
    if params["robot_description"].strip():
        return params["robot_description"]
    location = params["robot.description_file"]
    if not location:
        raise ConfigError(
            "robot_description: robot.model is urdf but neither robot_description nor robot.description_file is given"
        )
    try:
        return read_robot_description(location)
    except (FileNotFoundError, OSError) as error:
        raise ConfigError(f"robot.description_file: {error}") from None


def locked_joints(text: str) -> dict[str, float]:
    """'name=value, name=value' as a mapping (empty text: none)."""
    joints: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, separator, value = item.partition("=")
        try:
            if not separator or not name.strip():
                raise ValueError
            joints[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"robot.locked_joints: {item!r} is not name=value") from None
    return joints


def payload(params: dict[str, Any]) -> Payload | None:
    """The plant's payload (``payload.link`` empty: none)."""
    if not params.get("payload.link"):
        return None
    try:
        return Payload(
            params["payload.link"],
            params["payload.mass"],
            tuple(params["payload.center_of_mass"]),
            tuple(params["payload.inertia"]),
        )
    except ValueError as error:
        raise ConfigError(f"payload: {error}") from None


def rpy_rotation(angles: list[float]) -> np.ndarray:
    """R = R_z(yaw) R_y(pitch) R_x(roll)."""
    roll, pitch, yaw = angles
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def build_model(params: dict[str, Any]) -> RobotModel:
    """The robot model of ``robot.*`` (with the plant's payload when ``params`` are the plant's)."""
    if params["robot.model"] == "scara":
        if len(params["robot.link_lengths"]) != 2 or len(params["robot.base_position"]) != 2:
            raise ConfigError("robot.link_lengths and robot.base_position: the SCARA needs 2 values each")
        return ScaraRobot(tuple(params["robot.link_lengths"]), tuple(params["robot.base_position"]))
    from adaptive_force_control.models.urdf_robot import UrdfRobot

    if len(params["robot.orientation_reference"]) != 3 or len(params["robot.gravity"]) != 3:
        raise ConfigError("robot.orientation_reference and robot.gravity: need 3 values each")
    try:
        model = UrdfRobot(
            robot_description(params),
            params["robot.tool_frame"],
            coordinates=params["robot.coordinates"],
            parameters=params["robot.parameters"],
            payload=payload(params),
            locked_joints=locked_joints(params["robot.locked_joints"]),
            orientation_reference=rpy_rotation(params["robot.orientation_reference"]),
            gravity=params["robot.gravity"],
        )
    except ValueError as error:
        raise ConfigError(f"robot: {error}") from None
    if params.get("elbow") == "seed":
        if len(params["initial_joint_guess"]) != model.dof:
            raise ConfigError(
                f"initial_joint_guess: expected {model.dof} values (one per joint), got {params['initial_joint_guess']}"
            )
        model.ik_seed = np.array(params["initial_joint_guess"], dtype=float)
    return model


def build_surface(params: dict[str, Any]) -> ConstraintSurface:
    """The surface of ``surface.*``; spatial ones carry the pose robot's 3 orientation coordinates."""
    kind = params["surface.type"]
    if kind == "semicircle":
        return Semicircle(params["surface.radius"])
    orientation_count = 3 if params["robot.model"] == "urdf" and params["robot.coordinates"] == "pose" else 0
    for name in ("surface.point", "surface.normal", "surface.tangent", "surface.center", "surface.axis"):
        if len(params[name]) != 3:
            raise ConfigError(f"{name}: a {kind} needs 3 values, got {params[name]}")
    vector = {name: np.array(params[f"surface.{name}"]) for name in ("point", "normal", "tangent", "center", "axis")}
    try:
        if kind == "plane":
            return Plane(vector["point"], vector["normal"], vector["tangent"], orientation_count)
        if kind == "sphere":
            return Sphere(
                vector["center"], params["surface.radius"], orientation_count, vector["axis"], vector["tangent"]
            )
        return Cylinder(
            vector["center"], vector["axis"], params["surface.radius"], orientation_count, vector["tangent"]
        )
    except ValueError as error:
        raise ConfigError(f"surface: {error}") from None


def true_parameters(params: dict[str, Any], model: RobotModel) -> np.ndarray:
    """The plant's true beta: ``parameters``, or the plant model's own (URDF inertias + payload)."""
    if params["parameters_source"] == "description":
        return np.array(model.nominal_parameters, dtype=float)
    return np.array(params["parameters"], dtype=float)


def initial_estimates(params: dict[str, Any], model: RobotModel) -> np.ndarray:
    """beta_hat(0): ``initial_parameters``, or the controller model's own (the URDF as given)."""
    if params["initial_parameters_source"] == "description":
        return np.array(model.nominal_parameters, dtype=float)
    return np.array(params["initial_parameters"], dtype=float)
