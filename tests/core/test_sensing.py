"""The simulated sensor chain (sensing.py) and the lockstep rule the in-process runner follows with it."""

from __future__ import annotations

import numpy as np
import pytest

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sensing.sensor_chain import SensingSettings, SensorChain, SensorChannel
from adaptive_force_control.sensing.sensor_frames import sensor_reading
from support.paths import ROOT

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
SAMPLES = 20_000


def channel(std=(0.0, 0.0), bias=(0.0, 0.0), delay=0, drop=0.0, seed=1) -> SensorChannel:
    noise_rng, drop_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    return SensorChannel(np.array(std), np.array(bias), delay, drop, noise_rng, drop_rng)


def short(changes: dict, duration: float = 0.5):
    return override_scenario(load_scenario(BASELINE), {"plant": changes, "experiment": {"duration": duration}})


def test_with_everything_off_the_chain_hands_back_the_very_arrays_it_got():
    chain = SensorChain(SensingSettings(), joints=2, force_dimension=2)
    q, qd, force = np.array([0.1, -0.2]), np.array([0.3, 0.4]), np.array([-1.0, 2.0])
    assert not chain.enabled
    stamp, q_out, qd_out, payload = chain.sample_state(5, q, qd, "truth")
    assert (stamp, payload) == (5, "truth") and q_out is q and qd_out is qd
    assert chain.sample_wrench(5, force) == (5, force) and chain.sample_wrench(5, force)[1] is force


def test_noise_has_the_configured_mean_and_standard_deviation():
    std = np.array([0.3, 2.0])
    sensor = channel(std=std)
    readings = np.array([sensor.sample(k, np.array([1.0, -4.0])).values for k in range(SAMPLES)])
    errors = readings - [1.0, -4.0]
    # sampling tolerances at about 4 standard errors: mean sigma / sqrt(n), std sigma / sqrt(2 n)
    assert np.all(np.abs(errors.mean(axis=0)) < 4.0 * std / np.sqrt(SAMPLES))
    assert np.all(np.abs(errors.std(axis=0) - std) < 4.0 * std / np.sqrt(2.0 * SAMPLES))
    assert abs(np.corrcoef(errors.T)[0, 1]) < 4.0 / np.sqrt(SAMPLES)  # independent components
    assert abs(np.corrcoef(errors[1:, 0], errors[:-1, 0])[0, 1]) < 4.0 / np.sqrt(SAMPLES)  # white


def test_bias_is_added_exactly_and_the_seed_makes_the_noise_reproducible():
    biased = channel(bias=(0.25, -0.5))
    assert biased.sample(0, np.array([1.0, 1.0])).values.tolist() == [1.25, 0.5]
    settings = SensingSettings(seed=3, position_noise=0.01, velocity_noise=0.1, force_noise=1.0)
    draws = [SensorChain(settings, 2, 2).sample_wrench(0, np.zeros(2))[1] for _ in range(2)]
    np.testing.assert_array_equal(draws[0], draws[1])
    other = SensorChain(SensingSettings(seed=4, force_noise=1.0), 2, 2).sample_wrench(0, np.zeros(2))[1]
    assert not np.array_equal(draws[0], other)


def test_position_noise_and_bias_touch_q_and_velocity_noise_only_qd():
    settings = SensingSettings(seed=2, velocity_noise=0.1, position_bias=(0.01, -0.02))
    chain = SensorChain(settings, joints=2, force_dimension=2)
    _, q, qd, _ = chain.sample_state(0, np.array([1.0, 2.0]), np.array([0.0, 0.0]))
    assert q.tolist() == [1.01, 1.98] and np.all(qd != 0.0)


def test_a_delay_of_d_samples_is_an_exact_shift_with_honest_stamps():
    delay = 3
    sensor = channel(std=(0.1, 0.1), delay=delay, seed=5)
    undelayed = channel(std=(0.1, 0.1), seed=5)  # same noise draws
    inputs = [np.array([k, -k], dtype=float) for k in range(20)]
    arrived = [sensor.sample(k, value) for k, value in enumerate(inputs)]
    expected = [undelayed.sample(k, value) for k, value in enumerate(inputs)]
    assert arrived[:delay] == [None] * delay
    for k in range(delay, 20):
        assert arrived[k].stamp == k - delay
        np.testing.assert_array_equal(arrived[k].values, expected[k - delay].values)


def test_drops_lose_the_configured_fraction_and_leave_the_noise_as_it_was():
    p = 0.2
    lossy, clean = channel(std=(1.0, 1.0), drop=p, seed=9), channel(std=(1.0, 1.0), seed=9)
    arrived = [lossy.sample(k, np.zeros(2)) for k in range(SAMPLES)]
    reference = [clean.sample(k, np.zeros(2)) for k in range(SAMPLES)]
    lost = sum(reading is None for reading in arrived)
    assert abs(lost / SAMPLES - p) < 4.0 * np.sqrt(p * (1 - p) / SAMPLES)
    assert lossy.dropped == lost
    for got, want in zip(arrived, reference, strict=True):
        if got is not None:
            assert got.stamp == want.stamp and np.array_equal(got.values, want.values)


def test_an_unloaded_tare_removes_the_bias_and_a_loaded_one_offsets_by_the_load():
    sensor = SensorChain(SensingSettings(force_bias=(0.7, -0.3)), 2, 2)
    message = sensor.tare_wrench(np.zeros(2))
    assert "unloaded" in message and "bias is removed" in message
    assert sensor.sample_wrench(0, np.array([2.0, -1.0]))[1].tolist() == [2.0, -1.0]
    message = sensor.tare_wrench(np.array([3.0, 4.0]))
    assert "true load of 5 N" in message
    np.testing.assert_allclose(sensor.sample_wrench(1, np.array([3.0, 4.0]))[1], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(sensor.sample_wrench(2, np.array([1.0, 1.0]))[1], [-2.0, -3.0], atol=1e-15)


def test_a_clean_tare_at_start_leaves_the_run_bit_identical():
    plain = run(short({}))
    tared = run(short({"sensing.tare_at_start": True, "sensing.force_bias": [0.5, -0.25]}))
    assert not tared.truth  # the tare removed exactly the bias: nothing is corrupted any more
    for name, values in plain.series.items():
        assert values.tobytes() == tared.series[name].tobytes(), name


def test_a_force_bias_without_tare_reaches_the_controller_as_the_sensor_frame_bias():
    scenario = short({"sensing.force_bias": [0.5, -0.25]}, duration=0.05)
    result = run(scenario)
    model = build_model(scenario.plant)
    surface = build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    measured = plant.measure()
    true_reading = sensor_reading(model, measured.position, measured.contact_force, 0.0)
    expected = -(model.tool_rotation(measured.position) @ (true_reading + np.array([0.5, -0.25])))
    np.testing.assert_allclose(result.series["contact_force"][0], expected, atol=1e-12)
    np.testing.assert_allclose(result.truth["normal_force"][0], measured.normal_force, atol=0)


def test_in_process_computes_exactly_the_samples_whose_state_and_wrench_both_arrived():
    seed, p_state, p_wrench, samples = 11, 0.1, 0.2, 201
    result = run(
        short({"sensing.seed": seed, "sensing.joint_state_drop": p_state, "sensing.wrench_drop": p_wrench}, 1.0)
    )
    # the documented seeding: SeedSequence(seed).spawn(4) = state noise, state drops, wrench noise, wrench drops
    streams = np.random.SeedSequence(seed).spawn(4)
    state_lost = np.random.default_rng(streams[1]).random(samples) < p_state
    wrench_lost = np.random.default_rng(streams[3]).random(samples) < p_wrench
    expected = np.flatnonzero(~state_lost & ~wrench_lost)
    assert result.termination == "completed"
    np.testing.assert_array_equal(np.round(result.time / 0.005).astype(int), expected)


def test_with_a_delay_the_controller_computes_each_sample_delay_samples_late():
    delay = 2
    result = run(short({"sensing.delay": delay}, duration=0.1))
    undelayed = run(short({}, duration=0.1))
    # the first delay samples are answered by no command (the initial torque is held), then
    # sample k computes the state sampled at k - delay: the first row is the same t = 0 state
    np.testing.assert_array_equal(result.series["q"][0], undelayed.series["q"][0])
    np.testing.assert_array_equal(result.series["torque"][0], undelayed.series["torque"][0])
    assert len(result.time) == len(undelayed.time) - delay
    np.testing.assert_array_equal(result.time, undelayed.time[: len(result.time)])
    # sample 0 was held at the initial torque (zero: no preload), not the computed one: the contact
    # force measured at 0.005 s, under that torque, is what it was at t = 0
    assert np.linalg.norm(undelayed.series["contact_force"][1]) > 1.0
    np.testing.assert_allclose(result.series["contact_force"][1], result.series["contact_force"][0], atol=1e-9)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"sensing.joint_state_drop": 1.0}, r"plant_sim\.sensing\.joint_state_drop: a drop probability must be in"),
        ({"sensing.wrench_drop": -0.1}, r"plant_sim\.sensing\.wrench_drop: must be >= 0\.0"),
        ({"sensing.position_bias": [0.1]}, r"plant_sim\.sensing\.position_bias: expected 2 values, got 1"),
        ({"sensing.force_bias": [0.1, 0.2, 0.3]}, r"plant_sim\.sensing\.force_bias: expected 2 values, got 3"),
        ({"sensing.force_noise": -1.0}, r"plant_sim\.sensing\.force_noise: must be >= 0\.0"),
        ({"sensing.delay": -1}, r"plant_sim\.sensing\.delay: must be >= 0"),
        ({"sensing.delay": 1.0}, r"plant_sim\.sensing\.delay: expected an integer"),
        ({"sensing.seed": -3}, r"plant_sim\.sensing\.seed: must be >= 0"),
    ],
)
def test_sensing_parameters_are_validated(changes, fragment):
    with pytest.raises(ConfigError, match=fragment):
        override_scenario(load_scenario(BASELINE), {"plant": changes})
