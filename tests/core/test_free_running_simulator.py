"""The plant simulator as a free-running driver (simulation/free_running_simulator), without ROS.

The wall clock is given by the test: each sensor samples at its own rate on the physics grid,
stamped with its tick's time; a command acts from the first plant sample at or after its
arrival and never before; a stall is skipped, not caught up; a lost command is replaced by
zero torque from its timeout on.
"""

from __future__ import annotations

import numpy as np
import pytest

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.simulator_builders import build_free_running_simulator
from adaptive_force_control.control.task_space import task_kinematics
from support.paths import BASELINE

MS = 1_000_000
EPOCH = 1_700_000_000 * 1_000_000_000  # a system-time epoch: stamps are epoch + physics time


def driver(**plant: object):
    """The baseline's free-running driver: physics 500 Hz (2 ms ticks), joint states 200 Hz, wrench 500 Hz."""
    simulator, robot, _ = build_free_running_simulator({**load_scenario(BASELINE).plant, **plant})
    return simulator, robot


def pressing(robot, normal_force: float = -10.0) -> np.ndarray:
    kinematics = task_kinematics(robot.model, robot.surface, robot.plant.q, robot.plant.qd)
    return kinematics.joint_task_jacobian.T @ np.array([normal_force, 0.0])


def run_wall_clock(simulator, until_ms: int, every_ms: int = 2, commands=()) -> list:
    """Ticks every ``every_ms`` of wall time from 0 to ``until_ms``; ``commands``: (arrival ms, torque)."""
    published = [simulator.start(0, EPOCH)]
    pending = sorted(commands, key=lambda item: item[0])
    for now in range(every_ms, until_ms + 1, every_ms):
        while pending and pending[0][0] <= now:
            arrival, torque = pending.pop(0)
            simulator.command(torque, round(arrival * MS))
        step = simulator.tick(now * MS)
        assert step.fault is None
        published += step.published
    return published


def test_the_due_samples_first_then_the_next_one_ahead_gives_the_same_samples():
    """tick(now, ahead=False) then tick(now), as the driver calls it: the same samples, in the same order,
    as one call, with commands coming between ticks (also when the wall clock jumps several ticks)."""
    commands = [(7.3, np.array([1.0, -2.0])), (31.0, np.array([-0.5, 0.25])), (64.9, np.array([2.0, 1.0]))]
    one, _ = driver()
    split, _ = driver()
    walls = [2, 4, 6, 8, 14, 16, 17, 18, 30, 32, 34, 40, 41, 64, 66, 68, 70, 100]
    samples = {"one": [one.start(0, EPOCH)], "split": [split.start(0, EPOCH)]}
    early = 0
    for now in walls:
        for simulator in (one, split):
            for arrival, torque in commands:
                if now - 2 < arrival <= now or (now == walls[0] and arrival <= now):
                    simulator.command(torque, round(arrival * MS))
        samples["one"] += one.tick(now * MS).published
        due = split.tick(now * MS, ahead=False)
        ahead = split.tick(now * MS)
        early += len(due.published)
        samples["split"] += due.published + ahead.published
    assert early > 0
    assert [sample.tick for sample in samples["split"]] == [sample.tick for sample in samples["one"]]
    for a, b in zip(samples["one"], samples["split"], strict=True):
        assert a.sample.stamp_ns == b.sample.stamp_ns
        assert (a.sample.state is None) == (b.sample.state is None)
        assert (a.sample.wrench is None) == (b.sample.wrench is None)
        assert np.array_equal(a.sample.measured.position, b.sample.measured.position)
        assert np.array_equal(a.sample.measured.velocity, b.sample.measured.velocity)
        assert np.array_equal(a.sample.measured.contact_force, b.sample.measured.contact_force)


def test_each_sensor_samples_at_its_own_rate_stamped_with_its_tick():
    simulator, _ = driver()
    published = run_wall_clock(simulator, 1000)
    ticks = [sample.tick for sample in published]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    states = [sample for sample in published if sample.state_due]
    wrenches = [sample for sample in published if sample.wrench_due]
    assert len(wrenches) == 501  # every 2 ms tick from 0 to 1 s
    assert len(states) == 201  # every 5 ms (2.5 ticks: the nearest ticks)
    state_stamps = np.array([sample.sample.state.stamp_ns for sample in states])
    assert np.all(np.abs(state_stamps - EPOCH - 5 * MS * np.arange(201)) <= 1 * MS)
    for sample in published:
        assert sample.sample.stamp_ns == EPOCH + sample.tick * 2 * MS


def test_a_command_acts_from_the_first_plant_sample_at_or_after_its_arrival():
    """A command that came at 1 ms acts from the plant sample at 1 ms (the 0.2 ms grid): the plant at
    2 ms is the one stepped 5 samples under the initial torque and 5 under the command."""
    simulator, robot = driver()
    initial = robot.plant.torque.copy()
    press = pressing(robot)
    _, reference = driver()
    published = run_wall_clock(simulator, 2, commands=[(1.0, press)])
    at_2ms = next(sample.sample.measured for sample in published if sample.tick == 1)
    reference.plant.step(initial, 5)
    reference.plant.step(press, 5)
    np.testing.assert_array_equal(at_2ms.applied_torque, press)
    np.testing.assert_array_equal(at_2ms.position, reference.plant.measure().position)
    np.testing.assert_array_equal(at_2ms.velocity, reference.plant.measure().velocity)


def test_a_command_never_acts_on_a_sample_computed_before_it_came():
    """Each tick computes the next tick's sample ahead (the torque up to it is known then); a command
    that comes after that (3.3 ms, after the 2 ms tick computed the 4 ms sample) acts from there on."""
    simulator, robot = driver()
    initial = robot.plant.torque.copy()
    press = pressing(robot)
    published = run_wall_clock(simulator, 10, commands=[(3.3, press)])
    applied = {sample.tick: sample.sample.measured.applied_torque for sample in published}
    np.testing.assert_array_equal(applied[2], initial)  # t = 4 ms: computed at 2 ms, before the command
    np.testing.assert_array_equal(applied[3], press)
    assert robot.plant.samples == 6 * 10  # up to the 12 ms sample, computed ahead at 10 ms


def test_a_stall_is_skipped_not_caught_up_and_simulated_time_slips():
    simulator, _ = driver()
    simulator.start(0, EPOCH)
    assert simulator.tick(2 * MS).skipped == 0
    step = simulator.tick(102 * MS)  # 50 ticks behind: more than the 25 (50 ms) caught up
    assert (step.advanced, step.skipped) == (1, 49)
    assert [sample.tick for sample in step.published] == [2]
    # 100 ms of wall time became one 2 ms tick: the plant is at tick 3 (computed ahead), 6 ms
    assert simulator.simulated_time == pytest.approx(0.006, abs=1e-15)
    assert simulator.pacer.skipped == 49


def test_a_lost_command_is_replaced_by_zero_torque_from_its_timeout_on():
    simulator, robot = driver(**{"driver.command_timeout": 0.01, "driver.on_command_loss": "zero"})
    press = pressing(robot)
    published = run_wall_clock(simulator, 40, commands=[(0.0, press)])
    applied = {sample.tick: sample.sample.measured.applied_torque for sample in published}
    np.testing.assert_array_equal(applied[5], press)  # t = 10 ms: just within the timeout
    np.testing.assert_array_equal(applied[7], np.zeros(2))  # t = 14 ms: lost since 10 ms
    assert simulator.watchdog.loss_events == 1


def test_the_run_finishes_at_the_stop_tick_with_every_sample_handed_out():
    simulator, _ = driver(stop_time=0.02)
    simulator.start(0, EPOCH)
    steps = [simulator.tick(now * MS) for now in range(2, 24, 2)]
    finished = [i for i, step in enumerate(steps) if step.finished]
    assert finished and finished[0] == 9  # the tick at 20 ms
    handed_out = [sample.tick for step in steps[: finished[0] + 1] for sample in step.published]
    assert handed_out == list(range(1, 11))
