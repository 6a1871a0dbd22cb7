"""The nodes of a scenario by name, and the validation of one node's parameters.

Each node's parameters are its schema (``*_schema``) plus the shared ones; ``validate_node``
checks their types and defaults, then the consistency checks the node can make on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from adaptive_force_control.configuration.controller_schema import check_controller
from adaptive_force_control.configuration.parameters import Spec, validate_section
from adaptive_force_control.configuration.plant_schema import check_plant
from adaptive_force_control.configuration.shared_schema import check_shared
from adaptive_force_control.configuration.trajectory_schema import check_trajectory
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface

PLANT_NODE = "plant_sim"
TRAJECTORY_NODE = "trajectory"
CONTROLLER_NODE = "adaptive_controller"

#: each node's own consistency checks, after the shared ones
NODE_CHECKS: dict[str, Callable[[str, dict[str, Any], RobotModel, ConstraintSurface], None]] = {
    PLANT_NODE: check_plant,
    TRAJECTORY_NODE: check_trajectory,
    CONTROLLER_NODE: check_controller,
}


def validate_node(node: str, values: dict[str, Any], schema: dict[str, Spec]) -> dict[str, Any]:
    """Validate one node's parameters (shared ones included) and check their consistency."""
    params = validate_section(node, values, schema)
    model, surface = check_shared(node, params)
    NODE_CHECKS[node](node, params, model, surface)
    return params
