"""The timing rule on synthetic stamps: lockstep, free-running sensors, backlogs, missing inputs."""

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.control.input_pairing import InputPairing, Level
from adaptive_force_control.trajectories.reference_trajectory import sample_on_grid
from adaptive_force_control.trajectories.trajectory import Harmonics, TaskTrajectory
from support.paths import ROOT

MS = 1_000_000
T_NS = 5 * MS
BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
TRAJECTORY = TaskTrajectory((Harmonics(-0.1, (-0.1,), (1.5,), (0.0,)),), (Harmonics(-15.0, (5.0,), (3.0,), (0.0,)),))


def reference_over(start_ns=0, first=0, count=2000):
    return sample_on_grid(TRAJECTORY.at, start_ns, T_NS, first, count)


def test_lockstep_pairs_equal_stamps_whatever_the_arrival_order():
    for skew in (0.0, 0.004):  # any skew below T pairs exactly on a T grid
        pairing = InputPairing(wrench_skew=skew, max_interval=0.02)
        pairing.add_reference(reference_over())
        computed = []
        for k in range(50):
            stamp = k * T_NS
            if k % 2:
                pairing.add_state(stamp, f"q{k}")
                assert k == 0 or pairing.next_sample() is None  # its wrench is not there yet
                pairing.add_wrench(stamp, f"F{k}")
            else:
                pairing.add_wrench(stamp, f"F{k}")
                pairing.add_state(stamp, f"q{k}")
            sample = pairing.next_sample()
            computed.append((sample.state, sample.wrench, sample.wrench_stamp_ns, sample.interval))
        assert computed[0] == ("q0", "F0", 0, None)
        assert all(c == (f"q{k}", f"F{k}", k * T_NS, 0.005) for k, c in enumerate(computed) if k)
        assert pairing.counts.computed == 50 and pairing.counts.no_wrench == pairing.counts.superseded == 0


def test_free_running_sensors_pair_each_state_with_the_newest_wrench_within_the_skew():
    rng = np.random.default_rng(2)
    pairing = InputPairing(wrench_skew=0.003, max_interval=0.02)
    start = 1_765_000_000 * 1_000_000_000
    pairing.add_reference(reference_over(start))
    wrench_stamps = start + 700_000 + np.arange(2500) * 2 * MS + rng.integers(-200_000, 200_000, 2500)
    state_stamps = start + np.arange(1000) * T_NS + rng.integers(0, 1 * MS, 1000)
    events = sorted([(int(s), "wrench") for s in wrench_stamps] + [(int(s), "state") for s in state_stamps])
    samples, arrived = [], []
    for stamp, kind in events:
        if kind == "wrench":
            pairing.add_wrench(stamp, stamp)
            arrived.append(stamp)
        else:
            pairing.add_state(stamp, stamp)
        sample = pairing.next_sample()
        if sample is not None:
            samples.append(sample)
            usable = [w for w in arrived if abs(w - sample.stamp_ns) <= 3 * MS]
            assert sample.wrench == sample.wrench_stamp_ns == max(usable)
    assert len(samples) == 1000
    intervals = np.array([s.interval for s in samples[1:]])
    np.testing.assert_allclose(intervals, np.diff(state_stamps) / 1e9)
    reference = samples[10].reference
    assert reference.time == samples[10].stamp_ns / 1e9
    np.testing.assert_allclose(reference.motion, TRAJECTORY.at((samples[10].stamp_ns - start) / 1e9).motion, atol=1e-12)


def test_only_the_newest_state_is_computed_and_a_backlog_is_dropped():
    pairing = InputPairing(wrench_skew=0.0, max_interval=0.02)
    pairing.add_reference(reference_over())
    for k in range(4):
        pairing.add_wrench(k * T_NS, k)
        pairing.add_state(k * T_NS, k)
    sample = pairing.next_sample()
    assert sample.state == 3 and pairing.next_sample() is None
    assert pairing.counts.superseded == 3 and pairing.counts.computed == 1
    pairing.add_state(2 * T_NS, "late")  # older than what was computed
    pairing.add_state(3 * T_NS, "duplicate")
    assert pairing.next_sample() is None and pairing.counts.stale == 2


def test_a_long_gap_is_integrated_over_at_most_max_interval():
    pairing = InputPairing(wrench_skew=0.0, max_interval=0.02)
    pairing.add_reference(reference_over())
    for k in (0, 1, 3, 100):
        pairing.add_wrench(k * T_NS, k)
        pairing.add_state(k * T_NS, k)
        sample = pairing.next_sample()
        assert sample.interval == {0: None, 1: 0.005, 3: 0.01, 100: 0.02}[k]
    assert pairing.counts.intervals_clipped == 1


def test_missing_wrench_or_reference_is_counted_and_the_health_says_which():
    pairing = InputPairing(0.004, 0.02, ("/joint_states", "/ft_sensor/wrench", "/reference"))
    assert pairing.health(None).level is Level.WARN
    for k in range(10):
        pairing.add_state(k * T_NS, k)
        assert pairing.next_sample() is None
    health = pairing.health(10 * T_NS)
    assert health.level is Level.ERROR
    assert "no /ft_sensor/wrench within 4 ms" in health.message and "none received" in health.message
    assert "no /reference at the state's stamp (none received)" in health.message
    assert pairing.counts.no_wrench == 9 and health.values["window.states"] == 10
    assert health.values["state_age_s"] == pytest.approx(0.005)

    pairing.add_reference(reference_over(count=12))  # covers up to 55 ms
    for k in range(10, 14):
        pairing.add_wrench(k * T_NS, k)
        pairing.add_state(k * T_NS, k)
        pairing.next_sample()
    health = pairing.health(14 * T_NS)
    assert health.level is Level.WARN and "2 of 4 states computed" in health.message
    assert "1 without a /ft_sensor/wrench" in health.message  # state 9, replaced by state 10
    assert "1 without a /reference" in health.message  # state 12, replaced by state 13
    assert "ends 0.010 s before the state" in pairing.missing_inputs()[0]

    pairing.add_reference(reference_over(first=13))
    pairing.next_sample()
    for k in range(14, 20):
        pairing.add_wrench(k * T_NS, k)
        pairing.add_state(k * T_NS, k)
        pairing.next_sample()
    health = pairing.health(20 * T_NS)
    assert health.level is Level.OK and health.values["interval_s.median"] == pytest.approx(0.005)
    assert pairing.health(30 * T_NS).message.startswith("no /joint_states received")


def run_dropping_samples(drop: float, measured_intervals: bool, duration: float = 6.0):
    """The plant runs at T; the controller computes only some samples and the plant holds its torque."""
    scenario = load_scenario(BASELINE)
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, model, surface)
    reference_at = build_trajectory(scenario.trajectory).at
    rng = np.random.default_rng(7)
    last, torque = None, None
    for _ in range(round(duration / scenario.sample_time) + 1):
        m = plant.measure()
        if torque is None or rng.uniform() >= drop:
            interval = m.time - last if measured_intervals and last is not None else None
            torque = controller.step(
                Measurement(m.position, m.velocity, m.contact_force), reference_at(m.time), interval
            ).torque
            last = m.time
        plant.step(torque)
    return controller


def test_measured_intervals_keep_dropped_samples_from_biasing_the_estimates():
    """40 % of the samples missed: with the measured intervals beta_hat stays near the full run's."""
    full = run_dropping_samples(0.0, True).parameter_estimate
    measured = run_dropping_samples(0.4, True).parameter_estimate
    nominal = run_dropping_samples(0.4, False).parameter_estimate
    assert np.linalg.norm(measured - full) < 0.5 * np.linalg.norm(nominal - full)


def test_nominal_interval_is_the_default_and_integrates_the_force_error_exactly():
    scenario = load_scenario(BASELINE)
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    m = build_plant(scenario.plant, model, surface).measure()
    measurement = Measurement(m.position, m.velocity, m.contact_force)
    reference = TRAJECTORY.at(0.0)
    default, explicit = (build_controller(scenario.controller, model, surface) for _ in range(2))
    intervals = [0.004, 0.0065, 0.005, 0.0031]
    for _ in intervals:
        a = default.step(measurement, reference)
        b = explicit.step(measurement, reference, 0.005)
        np.testing.assert_array_equal(a.torque, b.torque)
    jittered = build_controller(scenario.controller, model, surface)
    errors = []
    for interval in [None, *intervals]:
        errors.append(jittered.step(measurement, reference, interval).signals.force_error)
    expected = sum(e * d for e, d in zip(errors[:-1], intervals, strict=True))  # the last one's is pending
    np.testing.assert_allclose(jittered.force_error_integral, expected, rtol=1e-12)
