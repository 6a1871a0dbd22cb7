"""Run-time changes of the controller's parameters: validated as at start-up, applied between samples.

The RUNTIME_PARAMETERS take effect at the next sample; a change of any other parameter is
refused with the reason (it needs a restart), and so is a value the start-up validation refuses.
"""

from __future__ import annotations

from typing import Any

from adaptive_force_control.configuration.controller_builders import apply_supervised_settings, build_loop_settings
from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA, RUNTIME_PARAMETERS
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, validate_node
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.control.control_loop import ControlLoop


def apply_parameter_changes(
    loop: ControlLoop, params: dict[str, Any], changes: dict[str, Any]
) -> tuple[dict[str, Any], str | None]:
    """(the parameters in force afterwards, the refusal's reason or None); ``changes`` outside the
    controller's schema are ignored."""
    changes = {name: value for name, value in changes.items() if name in CONTROLLER_NODE_SCHEMA}
    fixed = sorted(name for name, value in changes.items() if name not in RUNTIME_PARAMETERS and value != params[name])
    if fixed:
        return params, f"{fixed} cannot change while the node runs (restart it with the new value)"
    try:
        validated = validate_node(CONTROLLER_NODE, {**params, **changes}, CONTROLLER_NODE_SCHEMA)
    except ConfigError as error:
        return params, str(error)
    apply_supervised_settings(loop.supervised, validated)
    loop.apply_settings(build_loop_settings(validated))
    return validated, None
