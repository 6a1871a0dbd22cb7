"""The estimate bounds' "no bound" default survives rclpy: declared as DOUBLE_ARRAY and read from a params file.

One rclpy node in this process, in a context of its own, never spun (no other node starts).
"""

import math

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control_ros.nodes.ros_parameters import declare_and_validate
from support.ros_processes import random_domain

BOUNDS = ("parameter_lower_bound", "parameter_upper_bound", "friction_lower_bound", "friction_upper_bound")


def declared(params_file=None) -> tuple[dict, dict]:
    """The controller's validated parameters, and each bound's declared rclpy type."""
    context = Context()
    args = ["--ros-args", "--params-file", str(params_file)] if params_file else []
    rclpy.init(args=args, context=context, domain_id=random_domain(), signal_handler_options=SignalHandlerOptions.NO)
    node = Node(CONTROLLER_NODE, context=context)
    try:
        params = declare_and_validate(node, CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA)
        return params, {name: node.get_parameter(name).type_ for name in BOUNDS}
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_infinite_defaults_declare_as_double_arrays():
    params, types = declared()
    assert set(types.values()) == {Parameter.Type.DOUBLE_ARRAY}
    for name in BOUNDS:
        assert params[name] == CONTROLLER_NODE_SCHEMA[name].default
    assert params["parameter_lower_bound"] == [-math.inf] * 3 and params["friction_upper_bound"] == [math.inf]


def test_yaml_infinity_reads_from_a_ros_params_file(tmp_path):
    path = tmp_path / "bounds.yaml"
    path.write_text(
        f"{CONTROLLER_NODE}:\n  ros__parameters:\n"
        "    parameter_lower_bound: [0.0, -.inf, 1.0]\n"
        "    parameter_upper_bound: [.inf, 0.5, .inf]\n"
        "    friction_upper_bound: [0.5]\n"
    )
    params, types = declared(path)
    assert set(types.values()) == {Parameter.Type.DOUBLE_ARRAY}
    assert params["parameter_lower_bound"] == [0.0, -math.inf, 1.0]
    assert params["parameter_upper_bound"] == [math.inf, 0.5, math.inf]
    assert params["friction_lower_bound"] == [-math.inf]
    assert params["friction_upper_bound"] == [0.5]


def test_a_string_parameter_given_as_a_number_says_how_to_quote_it(tmp_path):
    """realtime.cpus is a string: a bare 1 reaches rclpy as an integer, and the error says to quote it."""
    path = tmp_path / "cpus.yaml"
    path.write_text(f"{CONTROLLER_NODE}:\n  ros__parameters:\n    realtime.cpus: 1\n")
    with pytest.raises(ConfigError, match=r"realtime\.cpus: expected str .*quote a string that looks like a number"):
        declared(path)
    quoted = tmp_path / "quoted.yaml"
    quoted.write_text(f"{CONTROLLER_NODE}:\n  ros__parameters:\n    realtime.cpus: '1'\n")
    params, _ = declared(quoted)
    assert params["realtime.cpus"] == "1"
