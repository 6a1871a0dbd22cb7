"""The controller's real-time options at the OS level, without ROS: the parameters' validation, the CPU
list, the collector kept out of the steps, and the OS's own view of what is granted."""

from __future__ import annotations

import gc
import os

import pytest

from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA, RUNTIME_PARAMETERS
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, validate_node
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.realtime_schema import REALTIME_SCHEMA, parse_cpu_list
from adaptive_force_control_ros.nodes.realtime_process import (
    GarbageCollection,
    RealtimeOptions,
    apply_process_options,
    thread_state,
)

OFF = {
    "realtime.priority": 0,
    "realtime.cpus": "",
    "realtime.lock_memory": False,
    "realtime.idle_gc": False,
    "realtime.loop_thread": False,
}


@pytest.mark.parametrize(("text", "cpus"), [("", ()), ("1", (1,)), ("0,2-3", (0, 2, 3)), (" 3, 1 ,1", (1, 3))])
def test_cpu_lists(text, cpus):
    assert parse_cpu_list(text) == cpus


@pytest.mark.parametrize(
    ("change", "error"),
    [
        ({"realtime.cpus": "one"}, "adaptive_controller.realtime.cpus: expected CPU numbers"),
        ({"realtime.cpus": "3-1"}, "increasing range"),
        ({"realtime.priority": 100}, "SCHED_FIFO priorities are 1-99"),
        ({"realtime.priority": -1}, "realtime.priority: must be >= 0"),
        ({"realtime.lock_memory": 1}, "realtime.lock_memory"),
    ],
)
def test_bad_values_are_refused_naming_the_key(change, error):
    """Through the controller's own validation (start-up and run time alike)."""
    defaults = {name: spec.default for name, spec in CONTROLLER_NODE_SCHEMA.items()}
    assert validate_node(CONTROLLER_NODE, defaults, CONTROLLER_NODE_SCHEMA)["realtime.priority"] == 0
    with pytest.raises(ConfigError, match=error):
        validate_node(CONTROLLER_NODE, {**defaults, **change}, CONTROLLER_NODE_SCHEMA)


def test_the_options_are_fixed_while_the_node_runs():
    assert set(REALTIME_SCHEMA) <= set(CONTROLLER_NODE_SCHEMA) and not set(REALTIME_SCHEMA) & RUNTIME_PARAMETERS


def test_all_off_changes_nothing():
    before = (os.sched_getscheduler(0), os.sched_getaffinity(0))
    outcomes = apply_process_options(RealtimeOptions.from_parameters(OFF))
    assert [o.state for o in outcomes] == ["off", "off", "off"]
    assert (os.sched_getscheduler(0), os.sched_getaffinity(0)) == before
    state = thread_state()
    assert state["scheduler"] == "SCHED_OTHER" and state["cpus"] == ",".join(map(str, sorted(before[1])))


def test_idle_collection_runs_between_steps_only():
    garbage = GarbageCollection(idle=True)
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        garbage.stepping = True
        cycles = []
        for _ in range(3 * gc.get_threshold()[0]):
            cycle: list = []
            cycle.append(cycle)
            cycles.append(cycle)
        del cycles
        assert garbage.in_step == 0, "disabled: nothing runs inside the step"
        garbage.stepping = False
        garbage.collect_if_due()
        assert garbage.idle_collections == 1 and garbage.outside == 1 and gc.get_count()[0] < gc.get_threshold()[0]
        garbage.collect_if_due()
        assert garbage.idle_collections == 1, "nothing due: nothing collected"
    finally:
        garbage.close()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_a_pass_inside_a_step_is_counted():
    garbage = GarbageCollection(idle=False)
    try:
        garbage.stepping = True
        gc.collect(0)
        garbage.stepping = False
        gc.collect(0)
        garbage.collect_if_due()
        assert garbage.idle_collections == 0, "not idle: the loop collects nothing itself"
        assert garbage.values()["gc.collections_in_step"] >= 1 and garbage.outside >= 1
    finally:
        garbage.close()
