"""A free-running driver's timing pieces (simulation/driver_timing), and the driver's parameters' checks."""

from __future__ import annotations

import numpy as np
import pytest

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.simulation.driver_timing import CommandWatchdog, PhysicsPacer, SensorSchedule
from support.paths import BASELINE

MS = 1_000_000


def test_schedule_without_jitter_is_the_nominal_grid():
    schedule = SensorSchedule(5 * MS, 1 * MS)
    assert [tick for tick in range(31) if schedule.due(tick)] == [0, 5, 10, 15, 20, 25, 30]
    odd = SensorSchedule(round(1e9 / 300.0), 1 * MS)  # 3.33 ms on a 1 ms grid: the nearest ticks
    assert [tick for tick in range(11) if odd.due(tick)] == [0, 3, 7, 10]


def test_jittered_schedule_stays_within_the_jitter_and_in_order():
    schedule = SensorSchedule(5 * MS, 1 * MS, 2 * MS, np.random.default_rng(3))
    ticks = np.array([tick for tick in range(20_000) if schedule.due(tick)])
    nominal = 5 * np.arange(ticks.size)
    assert np.all(np.diff(ticks) >= 1)
    assert np.all(np.abs(ticks - nominal) <= 2) and ticks[0] >= 0
    assert set(ticks - nominal) == {-2, -1, 0, 1, 2}
    again = SensorSchedule(5 * MS, 1 * MS, 2 * MS, np.random.default_rng(3))
    assert [tick for tick in range(20_000) if again.due(tick)] == ticks.tolist()


def test_pacer_catches_up_a_short_backlog_and_skips_a_long_one():
    pacer = PhysicsPacer(1 * MS, max_backlog=50)
    pacer.start(1_000 * MS)
    assert pacer.due(1_000 * MS + MS // 2) == (0, 0)
    assert pacer.due(1_003 * MS) == (3, 0)
    assert pacer.due(1_040 * MS) == (37, 0)  # 37 behind: caught up
    assert pacer.due(1_140 * MS + 1) == (1, 99)  # 100 behind: all but one skipped
    assert (pacer.tick, pacer.skipped) == (41, 99)
    assert pacer.due(1_142 * MS) == (2, 0)


def test_watchdog_holds_or_zeroes_after_the_timeout():
    initial = np.array([0.5, -0.5])
    for action, lost_torque in (("hold", [1.0, 2.0]), ("zero", [0.0, 0.0])):
        watchdog = CommandWatchdog(initial, 100 * MS, action)
        assert watchdog.torque(0)[0].tolist() == initial.tolist()
        assert watchdog.receive(np.array([1.0, 2.0]), 10 * MS) is None
        torque, lost = watchdog.torque(110 * MS)
        assert not lost and torque.tolist() == [1.0, 2.0]
        torque, lost = watchdog.torque(111 * MS)
        assert lost and torque.tolist() == lost_torque
        assert watchdog.torque(200 * MS)[1] is False  # reported once
        assert watchdog.receive(np.array([3.0, 4.0]), 300 * MS) == 290 * MS
        assert watchdog.torque(301 * MS)[0].tolist() == [3.0, 4.0]
        assert watchdog.loss_events == 1


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"driver.physics_rate": 0.0}, r"plant_sim\.driver\.physics_rate: must be positive"),
        ({"driver.wrench_rate": 2000.0}, r"plant_sim\.driver\.wrench_rate: 2000\.0 Hz is above driver\.physics_rate"),
        ({"driver.wrench_jitter": 0.001}, r"plant_sim\.driver\.wrench_jitter: 0\.001 s must be below half of the"),
        ({"driver.joint_state_jitter": 0.0026}, r"plant_sim\.driver\.joint_state_jitter: .*joint_state_rate"),
        ({"driver.on_command_loss": "brake"}, r"plant_sim\.driver\.on_command_loss: must be one of"),
        ({"driver.physics_rate": 1000}, r"plant_sim\.driver\.physics_rate: expected a float"),
        ({"driver.priority": 100}, r"plant_sim\.driver\.priority: SCHED_FIFO priorities are 1-99 \(0: off\), got 100"),
        ({"driver.priority": -1}, r"plant_sim\.driver\.priority: "),
        ({"mode": "free_runing"}, r"plant_sim\.mode: must be one of \['lockstep', 'realtime', 'free_running'\]"),
    ],
)
def test_driver_parameters_are_validated(changes, fragment):
    with pytest.raises(ConfigError, match=fragment):
        override_scenario(load_scenario(BASELINE), {"plant": changes})
