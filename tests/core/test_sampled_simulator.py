"""The plant simulator's lockstep and real-time stepping (simulation/sampled_simulator), without ROS.

Against independent facts: the sensor chain's delay is an exact shift of honest stamps, the
plant's clock is the number of samples stepped times T, a torque held over a sample is what
the plant reports as applied, the rigid plant refuses a pull off the surface.
"""

from __future__ import annotations

import numpy as np
import pytest

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.simulator_builders import build_sampled_simulator
from adaptive_force_control.control.task_space import task_kinematics
from adaptive_force_control.plants.plant_interface import ContactLostError
from support.paths import BASELINE

T_NS = 5_000_000


def simulator(mode: str = "lockstep", **plant: object):
    params = {**load_scenario(BASELINE).plant, **plant}
    return build_sampled_simulator(params, mode)[0]


def task_torque(normal_force: float) -> np.ndarray:
    """J_q^T [lambda; 0] at the baseline's initial state: presses (lambda < 0) or pulls (lambda > 0)."""
    robot = build_sampled_simulator(load_scenario(BASELINE).plant, "lockstep")[1]
    kinematics = task_kinematics(robot.model, robot.surface, robot.plant.q, robot.plant.qd)
    return kinematics.joint_task_jacobian.T @ np.array([normal_force, 0.0])


#: a torque pressing the tool on the surface at about 10 N (the horizontal SCARA has no gravity)
PRESS = task_torque(-10.0)


def test_lockstep_holds_the_torque_over_the_samples_no_command_can_answer():
    """With a delay of 2 samples, samples 0 and 1 bring no reading: the initial torque is held over
    them without waiting, and sample 2 carries the readings sampled at t = 0."""
    sim = simulator(**{"sensing.delay": 2})
    initial = sim.plant.torque.copy()
    step = sim.start()
    assert [sample.stamp_ns for sample in step.published] == [0, T_NS, 2 * T_NS]
    assert [sample.complete for sample in step.published] == [False, False, True]
    last = step.published[-1]
    assert last.state.stamp_ns == last.wrench.stamp_ns == 0  # sampled at t = 0, arriving at t = 2 T
    assert sim.plant.samples == 2 and sim.awaiting_command
    np.testing.assert_array_equal(last.measured.applied_torque, initial)
    step = sim.command(PRESS, wall_ns=0)
    assert [sample.stamp_ns for sample in step.published] == [3 * T_NS]
    assert step.published[0].state.stamp_ns == T_NS
    np.testing.assert_array_equal(step.published[0].measured.applied_torque, PRESS)
    assert sim.plant.time == pytest.approx(3 * 0.005, abs=0.0)


def test_lockstep_goes_on_past_dropped_readings_and_answers_one_command_per_complete_sample():
    sim = simulator(**{"sensing.joint_state_drop": 0.4, "sensing.seed": 3})
    published = list(sim.start().published)
    for _ in range(60):
        step = sim.command(PRESS, wall_ns=0)
        assert step.published[-1].complete  # it stops at the first sample a command can answer
        assert all(not sample.complete for sample in step.published[:-1])
        published += step.published
    stamps = [sample.stamp_ns for sample in published]
    assert stamps == [k * T_NS for k in range(len(published))]  # every sample published, in order
    dropped = sum(sample.state is None for sample in published)
    assert 0 < dropped < len(published)
    assert sim.command(PRESS, wall_ns=0).published  # still in step


def test_lockstep_stops_at_the_stop_sample_without_stepping_past_it():
    sim = simulator(stop_time=0.01)
    sim.start()
    assert not sim.command(PRESS, 0).finished
    assert not sim.command(PRESS, 0).finished
    step = sim.command(PRESS, 0)
    assert step.finished and not step.published and sim.plant.samples == 2


def test_a_plant_fault_ends_the_stepping_and_is_handed_back():
    """A torque that pulls the tool off the surface: the rigid plant refuses it, and the simulator hands
    the fault back without publishing a sample."""
    sim = simulator()
    sim.start()
    step = sim.command(task_torque(50.0), 0)
    assert isinstance(step.fault, ContactLostError) and not step.published
    assert "pull the end effector off the surface" in str(step.fault)


def test_real_time_brakes_hold_until_the_first_command_then_ticks_hold_it_until_it_is_lost():
    for action, lost_torque in (("zero", [0.0, 0.0]), ("hold", PRESS.tolist())):
        sim = simulator("realtime", **{"driver.command_timeout": 0.02, "driver.on_command_loss": action})
        step = sim.start()
        assert sim.braked and not step.released and len(step.published) == 1
        assert sim.repeat().stamp_ns == 0  # sample 0 offered again while the brakes are on
        step = sim.command(PRESS, wall_ns=0)
        assert step.released and not sim.braked and [s.stamp_ns for s in step.published] == [T_NS]
        step = sim.tick(wall_ns=10_000_000)
        assert not step.command_lost
        np.testing.assert_array_equal(step.published[0].measured.applied_torque, PRESS)
        step = sim.tick(wall_ns=30_000_000)
        assert step.command_lost and sim.plant.torque.tolist() == lost_torque
        assert not sim.tick(wall_ns=35_000_000).command_lost  # the loss is reported once
        assert sim.command(PRESS, wall_ns=40_000_000).resumed_after_ns == 40_000_000


def test_real_time_releases_the_brakes_when_the_first_reading_is_late():
    sim = simulator("realtime", **{"sensing.delay": 1})
    step = sim.start()
    assert step.released and not sim.braked and [sample.complete for sample in step.published] == [False]
