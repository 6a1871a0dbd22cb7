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


def declare(node: Node, section: str, schema: dict[str, Spec]) -> dict[str, Any]:
    """Declare every parameter of ``schema`` (typed, with its default) and return the values."""
    values: dict[str, Any] = {}
    for name, spec in schema.items():
        if not node.has_parameter(name):
            descriptor = ParameterDescriptor(type=_TYPES[spec.kind], description=spec.doc)
            try:
                node.declare_parameter(name, spec.default, descriptor)
            except InvalidParameterTypeException as error:
                raise ConfigError(
                    f"{section}.{name}: expected {spec.kind} ({error}); write 1.0, not 1, for a float"
                ) from None
        value = node.get_parameter(name).value
        values[name] = list(value) if spec.kind.endswith("[]") else value
    return values


def declare_and_validate(node: Node, section: str, schema: dict[str, Spec]) -> dict[str, Any]:
    """Declared values checked with the core's validation (raises ConfigError naming the key)."""
    return validate_node(section, declare(node, section, schema), schema)
