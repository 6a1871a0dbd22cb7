"""Several of this package's nodes in one process on one executor: the rclpy counterpart of a
ROS 2 component container.

    composed_stack [--nodes NAME ...] --ros-args --params-file scenario.yaml -p node_name:param:=value ...

``--nodes`` picks the nodes (default: plant_sim, trajectory, adaptive_controller), created in
the order recorder, adaptive_controller, trajectory, plant_sim (the order the run script
starts separate processes in) and spun on one executor (node_runtime.make_executor). Each
node keeps its own name, parameters, topics, QoS, services and /diagnostics, exactly as in a
process of its own, so a bag from either layout holds the same messages. A scenario file is
keyed by node name and reaches every node; ``-p name:=value`` reaches every node of the
process, ``-p node_name:name:=value`` only that node (rcl's node-name-qualified parameter
override). The first exit request of any node ends the process with that node's status and
reason (the others go on for node_runtime.DRAIN_SECONDS first); SIGINT/SIGTERM end it with 0; a
node's configuration error ends it with 2, naming the node; every node is closed on the way out.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, PLANT_NODE, TRAJECTORY_NODE
from adaptive_force_control_ros.bags.recorder_node import NODE_NAME as RECORDER_NODE
from adaptive_force_control_ros.bags.recorder_node import RecorderNode
from adaptive_force_control_ros.nodes.controller_node import ControllerNode
from adaptive_force_control_ros.nodes.node_runtime import run_nodes
from adaptive_force_control_ros.nodes.plant_sim_node import PlantSimNode
from adaptive_force_control_ros.nodes.trajectory_node import TrajectoryNode

#: every node that can be composed, in the order of creation
NODES: dict[str, Callable[[], Node]] = {
    RECORDER_NODE: RecorderNode,
    CONTROLLER_NODE: ControllerNode,
    TRAJECTORY_NODE: TrajectoryNode,
    PLANT_NODE: PlantSimNode,
}
#: the simulation's loop: what runs in one process unless --nodes says otherwise
DEFAULT_NODES = (PLANT_NODE, TRAJECTORY_NODE, CONTROLLER_NODE)


def parse_nodes(args: list[str]) -> list[str]:
    """The node names of ``--nodes`` (argparse exits 2 on an unknown one)."""
    parser = argparse.ArgumentParser(
        prog="composed_stack", description="Several adaptive_force_control_ros nodes in one process."
    )
    parser.add_argument("--nodes", nargs="+", choices=list(NODES), default=list(DEFAULT_NODES), help="the nodes to run")
    return parser.parse_args(args).nodes


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    chosen = set(parse_nodes(remove_ros_args(argv)[1:]))
    return run_nodes({name: factory for name, factory in NODES.items() if name in chosen}, argv)


if __name__ == "__main__":
    raise SystemExit(main())
