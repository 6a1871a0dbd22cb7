"""The controller's optional low-pass filter on the measured contact force, against its analytic response."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.control.force_filter import FirstOrderLowPass
from support.paths import ROOT

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
T = 0.005


def test_step_response_is_one_minus_exp_at_the_sample_times():
    cutoff = 8.0
    lowpass = FirstOrderLowPass(cutoff)
    assert lowpass.filter(np.zeros(2), T).tolist() == [0.0, 0.0]  # the first sample initialises
    for k in range(1, 200):
        output = lowpass.filter(np.array([1.0, -2.0]), T)
        expected = 1.0 - math.exp(-2.0 * math.pi * cutoff * k * T)
        np.testing.assert_allclose(output, [expected, -2.0 * expected], rtol=0, atol=1e-14)


def test_dc_gain_is_one():
    lowpass = FirstOrderLowPass(3.0)
    lowpass.filter(np.array([0.0]), T)
    for _ in range(2000):
        output = lowpass.filter(np.array([-15.0]), T)
    assert output[0] == pytest.approx(-15.0, abs=1e-12)


@pytest.mark.parametrize(("cutoff", "frequency"), [(10.0, 10.0), (10.0, 40.0), (5.0, 1.0)])
def test_gain_and_phase_at_a_frequency_are_those_of_the_discrete_transfer_function(cutoff, frequency):
    a = 1.0 - math.exp(-2.0 * math.pi * cutoff * T)
    response = a / (1.0 - (1.0 - a) * cmath.exp(-2j * math.pi * frequency * T))  # H(e^{jwT})
    lowpass = FirstOrderLowPass(cutoff)
    k = np.arange(4000)
    phase = 2.0 * math.pi * frequency * k * T
    output = np.array([lowpass.filter(np.array([math.sin(p)]), T)[0] for p in phase])
    settled = k >= 2000  # the transient decays as (1 - a)^k
    basis = np.column_stack([np.sin(phase[settled]), np.cos(phase[settled])])
    (in_phase, quadrature), *_ = np.linalg.lstsq(basis, output[settled], rcond=None)
    assert complex(in_phase, quadrature) == pytest.approx(response, abs=1e-9)
    if frequency == cutoff:  # a first-order filter's -3 dB point, up to the discretisation
        assert abs(response) == pytest.approx(1.0 / math.sqrt(2.0), rel=0.05)


def test_the_update_is_exact_on_any_interval():
    """Two updates over T with the same input are one update over 2 T."""
    halves, whole = FirstOrderLowPass(12.0), FirstOrderLowPass(12.0)
    for lowpass in (halves, whole):
        lowpass.filter(np.array([0.0]), T)
    halves.filter(np.array([1.0]), T)
    assert halves.filter(np.array([1.0]), T)[0] == pytest.approx(whole.filter(np.array([1.0]), 2 * T)[0], abs=1e-15)


def test_the_controller_computes_lambda_from_the_filtered_force():
    cutoff = 6.0
    scenario = override_scenario(load_scenario(BASELINE), {"controller": {"force_filter_cutoff": cutoff}})
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    filtered = build_controller(scenario.controller, model, surface)
    unfiltered = build_controller(load_scenario(BASELINE).controller, model, surface)
    assert unfiltered.force_filter is None
    reference = build_trajectory(scenario.trajectory).at(0.0)
    q, qd = plant.q, plant.qd
    forces = [np.array([0.0, 0.0])] + [np.array([3.0, -8.0])] * 30
    lambdas = []
    for k, force in enumerate(forces):
        measurement = Measurement(q, qd, force)
        interval = None if k == 0 else T
        lambdas.append(filtered.step(measurement, reference, interval).signals.normal_force[0])
        step_lambda = unfiltered.step(measurement, reference, interval).signals.normal_force[0]
    expected = step_lambda * (1.0 - np.exp(-2.0 * math.pi * cutoff * T * np.arange(len(forces))))
    np.testing.assert_allclose(lambdas, expected, rtol=0, atol=1e-12)


def test_a_negative_cutoff_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"adaptive_controller\.force_filter_cutoff: must be >= 0\.0"):
        override_scenario(load_scenario(BASELINE), {"controller": {"force_filter_cutoff": -1.0}})
    with pytest.raises(ValueError, match="cutoff frequency must be positive"):
        FirstOrderLowPass(0.0)
