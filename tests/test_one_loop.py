"""Every runner drives the one ControlLoop: the in-process run, a sweep cell and the lockstep ROS graph.

``ControlLoop.compute`` is wrapped in this process to count its calls and keep what it answered;
a runner that computed its samples any other way (its own copy of the timing rule, the law
called directly) would leave the count at zero and fail. The lockstep graph's nodes run
composed in this process (composed_stack's node classes on one executor, own ROS domain), so
the same wrapper sees the controller node's loop, and its commands equal the in-process run's.
"""

from __future__ import annotations

import random
import signal

import numpy as np
import pytest
from ros_processes import ROOT

from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.control.control_loop import ControlLoop
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sweeps.cells import run_cell
from adaptive_force_control.sweeps.definition import CellSpec

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
DURATION = 0.5


@pytest.fixture
def computed(monkeypatch):
    """The torque of every sample ControlLoop.compute answered with a computed step, in call order."""
    torques: list[np.ndarray] = []
    original = ControlLoop.compute

    def counted(self, clock):
        answer = original(self, clock)
        if answer is not None and answer.step is not None:
            torques.append(np.array(answer.torque))
        return answer

    monkeypatch.setattr(ControlLoop, "compute", counted)
    return torques


def short_baseline():
    return override_scenario(load_scenario(BASELINE), {"experiment": {"duration": DURATION}})


def test_the_in_process_run_computes_every_sample_in_the_control_loop(computed):
    result = run(short_baseline())
    samples = round(DURATION / 0.005) + 1
    assert len(result.time) == samples == len(computed)
    np.testing.assert_array_equal(np.array(computed), result.series["torque"])
    # the loop's own counts: every state validated, paired and computed, none refused
    assert result.inputs["states"] == result.inputs["computed"] == samples
    assert result.inputs["wrenches"] == samples and result.rejected == {}


def test_a_sweep_cell_computes_in_the_control_loop(computed):
    row = run_cell(CellSpec(0, "baseline", {}), short_baseline())
    assert row.termination == "completed"
    assert len(computed) == round(DURATION / 0.005) + 1


def test_the_lockstep_graph_computes_in_the_same_loop_as_the_in_process_run(computed, monkeypatch):
    """The composed lockstep graph (plant, trajectory, controller nodes in this process) gives the
    in-process run's commands, computed by ControlLoop."""
    from adaptive_force_control_ros.nodes.composed import NODES
    from adaptive_force_control_ros.nodes.node_runtime import run_nodes

    expected = run(short_baseline()).series["torque"]
    computed.clear()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.randint(1, 101)))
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
    assert len(computed) == len(expected)
    np.testing.assert_allclose(np.array(computed), expected, rtol=0.0, atol=1e-9)
