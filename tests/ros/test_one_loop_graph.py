"""The lockstep ROS graph drives the same ControlLoop as the in-process run (tests/core/test_one_loop.py).

The graph's nodes run composed in this process (composed_stack's node classes on one executor,
a ROS domain of its own), so ``ControlLoop.compute``, wrapped here, sees the controller node's
loop: a controller node that computed its samples any other way would leave the count at zero.
Its commands equal the in-process run's.
"""

from __future__ import annotations

import signal

import numpy as np

from adaptive_force_control.runners.experiment import run
from adaptive_force_control_ros.nodes.composed import NODES
from adaptive_force_control_ros.nodes.node_runtime import run_nodes
from support.paths import BASELINE
from support.ros_processes import random_domain
from support.scenarios import short_scenario

DURATION = 0.5


def test_the_lockstep_graph_computes_in_the_same_loop_as_the_in_process_run(control_loop_answers, monkeypatch):
    """The composed lockstep graph (plant, trajectory, controller nodes in this process) gives the
    in-process run's commands, computed by ControlLoop."""
    expected = run(short_scenario(BASELINE, DURATION)).series["torque"]
    control_loop_answers.clear()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random_domain()))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    arguments = [
        "composed_stack",
        "--ros-args",
        "--params-file",
        str(BASELINE),
        "-p",
        "adaptive_controller:use_sim_time:=true",
        "-p",
        "trajectory:use_sim_time:=true",
        "-p",
        f"plant_sim:stop_time:={DURATION}",
    ]
    try:
        code = run_nodes({name: NODES[name] for name in ("adaptive_controller", "trajectory", "plant_sim")}, arguments)
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)
    assert code == 0
    assert len(control_loop_answers) == len(expected)
    np.testing.assert_allclose(np.array(control_loop_answers), expected, rtol=0.0, atol=1e-9)
