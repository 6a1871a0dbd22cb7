"""Every runner drives the one ControlLoop: the in-process run and a sweep cell (the lockstep ROS
graph: tests/ros/test_one_loop_graph.py).

``ControlLoop.compute`` is wrapped in this process to count its calls and keep what it answered;
a runner that computed its samples any other way (its own copy of the timing rule, the law
called directly) would leave the count at zero and fail.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sweeps.cells import run_cell
from adaptive_force_control.sweeps.definition import CellSpec
from support.paths import BASELINE
from support.scenarios import short_scenario

DURATION = 0.5


def test_the_in_process_run_computes_every_sample_in_the_control_loop(control_loop_answers):
    result = run(short_scenario(BASELINE, DURATION))
    samples = round(DURATION / 0.005) + 1
    assert len(result.time) == samples == len(control_loop_answers)
    np.testing.assert_array_equal(np.array(control_loop_answers), result.series["torque"])
    # the loop's own counts: every state validated, paired and computed, none refused
    assert result.inputs["states"] == result.inputs["computed"] == samples
    assert result.inputs["wrenches"] == samples and result.rejected == {}


def test_a_sweep_cell_computes_in_the_control_loop(control_loop_answers):
    row = run_cell(CellSpec(0, "baseline", {}), short_scenario(BASELINE, DURATION))
    assert row.termination == "completed"
    assert len(control_loop_answers) == round(DURATION / 0.005) + 1
