"""The URDF arms of the tests, from example-robot-data: one way to build each (options per test)."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import pinocchio as pin

from adaptive_force_control.models.robot_description import read_robot_description
from adaptive_force_control.models.urdf_robot import UrdfRobot

UR5_DESCRIPTION = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
PANDA_DESCRIPTION = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
#: the robots folder of example-robot-data in the venv (for readers that take a file path)
ROBOTS_FOLDER = Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots"
UR5_FILE = ROBOTS_FOLDER / "ur_description" / "urdf" / "ur5_robot.urdf"
PANDA_FILE = ROBOTS_FOLDER / "panda_description" / "urdf" / "panda.urdf"


@functools.cache
def description(location: str) -> str:
    """The URDF text at ``location`` (read once)."""
    return read_robot_description(location)


def ur5(**options: Any) -> UrdfRobot:
    """The UR5 with its tool0 as the tool point, in pose coordinates unless ``options`` say otherwise."""
    return UrdfRobot(description(UR5_DESCRIPTION), "tool0", **{"coordinates": "pose", **options})


def panda(fingers: float, joint7: float = 0.6, **options: Any) -> UrdfRobot:
    """The Panda with its hand's tool centre point as the tool, the fingers (and joint 7) locked."""
    locked = {"panda_finger_joint1": fingers, "panda_finger_joint2": fingers, "panda_joint7": joint7}
    return UrdfRobot(
        description(PANDA_DESCRIPTION), "panda_hand_tcp", **{"coordinates": "pose", "locked_joints": locked, **options}
    )


def ur5_pinocchio() -> tuple[str, pin.Model]:
    """The UR5's URDF text and pinocchio's own model of it, built without UrdfRobot."""
    text = UR5_FILE.read_text()
    return text, pin.buildModelFromUrdf(str(UR5_FILE))
