"""A late reference in lockstep: with ``watchdog.wait_for_reference`` a joint state waits for the
horizon that covers it, and the run is the run with every horizon on time; without it, the
reference watchdog puts the controller in its safe state.

The in-process graph (``LockstepGraph``) stands for the ROS graph; each horizon the trajectory's
core hands out is held back until the loop cannot answer without it, the latest a horizon can come
in lockstep (there the simulator waits for the command meanwhile).
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.configuration.scenario import override_scenario
from adaptive_force_control.runners.experiment import build_graph
from adaptive_force_control.runners.lockstep_graph import NoCommandError
from support.paths import BASELINE
from support.scenarios import short_scenario

DURATION = 2.2  # the first horizon and three more are needed


def lockstep_torques(wait_for_reference: bool, late: bool) -> tuple[np.ndarray, list[int], list[str], Exception | None]:
    """A lockstep run: the commanded torques, how many samples late each horizon came, the safe-state
    entries and the plant's fault (None: the run completed)."""
    scenario = override_scenario(
        short_scenario(BASELINE, DURATION), {"controller": {"watchdog.wait_for_reference": wait_for_reference}}
    )
    graph, _ = build_graph(scenario)
    loop = graph.loop
    held, lateness = [], []
    on_time = loop.accept_reference
    if late:
        loop.accept_reference = lambda make, now_ns: held.append((make, now_ns)) or None
    entries: list[str] = []
    torques = []
    step = graph.start()
    while step.fault is None and not step.finished:
        try:
            answer = graph.answer()
        except NoCommandError:
            assert held, "the loop waits for nothing but a reference"
            make, sent_ns = held.pop(0)
            now_ns = graph.simulator.sample * graph.simulator.period_ns
            lateness.append((now_ns - sent_ns) // graph.simulator.period_ns)
            assert on_time(make, now_ns) is None
            answer = loop.compute(lambda now_ns=now_ns: now_ns)
            assert answer is not None
        if not loop.supervisor.controlling and loop.supervisor.fault and loop.supervisor.fault not in entries:
            entries.append(loop.supervisor.fault)
        torques.append(answer.torque)
        step = graph.command(answer.torque)
    return np.array(torques), lateness, entries, step.fault


def test_states_wait_for_a_late_reference_and_the_run_is_unchanged():
    on_time, none_late, no_entries, no_fault = lockstep_torques(wait_for_reference=True, late=False)
    late, lateness, entries, fault = lockstep_torques(wait_for_reference=True, late=True)
    assert none_late == [] and no_entries == [] and no_fault is None
    # each horizon after the first came as the one before ended, 0.505 s after it was sent
    assert lateness == [0, 101, 101, 101]
    assert entries == [] and fault is None
    assert len(late) == len(on_time) == round(DURATION / 0.005) + 1
    np.testing.assert_array_equal(late, on_time)


def test_without_waiting_a_late_reference_trips_the_reference_watchdog():
    _, _, entries, fault = lockstep_torques(wait_for_reference=False, late=True)
    assert entries == ["no valid reference for 0.755 s (watchdog watchdog.reference_age = 0.75 s)"]
    assert "would pull the end effector off the surface" in str(fault)  # the rigid plant ends the run there
