"""Declare a node's parameters from the core's schema and validate them as the runner does."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node

from adaptive_force_control.configuration.nodes import validate_node
from adaptive_force_control.configuration.parameters import ConfigError, Spec

_TYPES = {
    "float": ParameterType.PARAMETER_DOUBLE,
    "int": ParameterType.PARAMETER_INTEGER,
    "bool": ParameterType.PARAMETER_BOOL,
    "str": ParameterType.PARAMETER_STRING,
    "float[]": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "bool[]": ParameterType.PARAMETER_BOOL_ARRAY,
    "str[]": ParameterType.PARAMETER_STRING_ARRAY,
}

#: how to write a value of each kind that ROS would otherwise read as another type
_HINTS = {
    "float": "write 1.0, not 1, for a float",
    "str": "quote a string that looks like a number or a boolean: NAME:=\"'1'\" on a command line, '1' in a file",
}


def declare(node: Node, section: str, schema: dict[str, Spec]) -> dict[str, Any]:
    """Declare every parameter of ``schema`` (typed, with its default) and return the values."""
    values: dict[str, Any] = {}
    for name, spec in schema.items():
        if not node.has_parameter(name):
            descriptor = ParameterDescriptor(type=_TYPES[spec.kind], description=spec.doc)
            try:
                node.declare_parameter(name, spec.default, descriptor)
            except InvalidParameterTypeException as error:
                hint = _HINTS.get(spec.kind, "")
                raise ConfigError(f"{section}.{name}: expected {spec.kind} ({error}); {hint}") from None
        value = node.get_parameter(name).value
        values[name] = list(value) if spec.kind.endswith("[]") else value
    return values


def declare_and_validate(node: Node, section: str, schema: dict[str, Spec]) -> dict[str, Any]:
    """Declared values checked with the core's validation (raises ConfigError naming the key)."""
    return validate_node(section, declare(node, section, schema), schema)
