"""Guarded adaptation: projection of beta_hat, mu_hat onto bounds, freeze, reset, discarding rates.

With inactive (infinite) bounds the controller must be the paper's gradient law (23)-(24)
bit for bit; the projection must never move an estimate away from true parameters inside
the box (the reason V of (29) still does not grow); freeze, reset and discard act exactly
at the next sample.
"""

import textwrap
from itertools import pairwise

import numpy as np
import pytest

from adaptive_force_control.configuration import controller_builders
from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import AdaptiveForceMotionController, Measurement
from adaptive_force_control.control.estimates import ESTIMATOR_LAW, EstimateBounds, project_onto_bounds
from adaptive_force_control.runners.experiment import run

BASELINE = "config/scenarios/baseline.yaml"
TRUE_BETA = np.array([0.363, 0.353, 3.694])
TRUE_MU = np.array([0.2])
#: bounds holding the true beta and mu (on the upper bound) that the baseline's estimates cross:
#: without bounds beta_1 falls to about -0.49 and beta_2 rises to about 0.77; with these beta
#: bounds mu_hat rises to about 0.208 after 6 s; mu_hat stays >= 0
TIGHT_BOUNDS = {
    "parameter_lower_bound": [0.0, 0.0, 1.0],
    "parameter_upper_bound": [0.5, 0.5, 4.0],
    "friction_lower_bound": [-0.01],
    "friction_upper_bound": [0.2],
}


class ClosedLoop:
    """The in-process sample loop of experiment.run, stepped by hand so a test can act between samples."""

    def __init__(self, scenario):
        model, surface = build_model(scenario.plant), build_surface(scenario.plant)
        self.plant = build_plant(scenario.plant, model, surface)
        self.controller = build_controller(scenario.controller, model, surface)
        self.trajectory = build_trajectory(scenario.trajectory)

    def step(self, interval: float | None = None):
        """One sample: measure, compute, apply; the controller's signals of this sample."""
        measured = self.plant.measure()
        output = self.controller.step(
            Measurement(measured.position, measured.velocity, measured.contact_force),
            self.trajectory.at(measured.time),
            interval,
        )
        self.plant.step(output.torque)
        return output.signals

    def steps(self, count: int) -> list:
        return [self.step() for _ in range(count)]


def weighted_distance(x: np.ndarray, y: np.ndarray, gain: np.ndarray) -> float:
    """||x - y|| in the Gamma^-1 norm of V (29): sum (x_i - y_i)^2 / gamma_i."""
    return float(np.sum((x - y) ** 2 / gain))


class UnboundedController(AdaptiveForceMotionController):
    """The controller built without any bounds: the projection code path is never entered."""

    def __init__(self, *args, parameter_bounds=None, friction_bounds=None, **kwargs):
        super().__init__(*args, **kwargs)


def test_inactive_bounds_are_the_gradient_law_bit_for_bit(monkeypatch):
    """Finite bounds the estimates never reach change nothing (the compiled step projects every
    Euler step; infinite bounds can never move an estimate)."""
    wide = {"parameter_lower_bound": [-1e6] * 3, "parameter_upper_bound": [1e6] * 3}
    wide |= {"friction_lower_bound": [0.0], "friction_upper_bound": [1e6]}
    scenario = load_scenario(BASELINE)
    bounded = run(override_scenario(scenario, {"controller": wide}))
    default = run(scenario)

    monkeypatch.setattr(controller_builders, "AdaptiveForceMotionController", UnboundedController)
    unbounded = run(scenario)
    assert bounded.termination == default.termination == unbounded.termination == "completed"
    for name, values in bounded.series.items():
        assert np.array_equal(values, unbounded.series[name]), name
        assert np.array_equal(default.series[name], unbounded.series[name]), name


def test_default_bounds_are_infinite_and_reported():
    scenario = load_scenario(BASELINE)
    model, surface = build_model(scenario.controller), build_surface(scenario.controller)
    state = build_controller(scenario.controller, model, surface).estimator_state()
    assert state.law == ESTIMATOR_LAW == "gradient (23)-(24)"
    assert np.array_equal(state.parameter_bounds.lower, [-np.inf] * 3)
    assert np.array_equal(state.parameter_bounds.upper, [np.inf] * 3)
    assert np.array_equal(state.friction_bounds.lower, [-np.inf])
    assert np.array_equal(state.friction_bounds.upper, [np.inf])
    assert np.array_equal(state.parameter_estimate, scenario.controller["initial_parameters"])
    assert not state.frozen and state.adaptation and state.friction_estimated


def test_projection_is_the_weighted_nearest_point_and_never_moves_away_from_the_truth():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        gain = 10.0 ** rng.uniform(-2.0, 3.0, 3)  # diagonal Gamma
        lower = rng.uniform(-2.0, 1.0, 3)
        upper = lower + rng.uniform(0.0, 2.0, 3)
        adapted = rng.random(3) < 0.8
        truth = rng.uniform(lower, upper)
        estimate = rng.uniform(lower, upper)
        step = estimate + rng.normal(0.0, 2.0, 3)  # an Euler step of (23), often leaving the box
        projected, moved = project_onto_bounds(step, EstimateBounds(lower, upper), adapted)

        assert np.array_equal(projected[~adapted], step[~adapted])  # beta_R untouched
        assert np.all((lower[adapted] <= projected[adapted]) & (projected[adapted] <= upper[adapted]))
        assert np.array_equal(moved, projected != step)
        # the adapted part does not get farther from the true parameters in the norm of V (29)
        assert weighted_distance(projected[adapted], truth[adapted], gain[adapted]) <= weighted_distance(
            step[adapted], truth[adapted], gain[adapted]
        )
        # and it is the box's nearest point to the step in that norm, whatever Gamma
        others = rng.uniform(lower[adapted], upper[adapted], (64, int(adapted.sum())))
        nearest = weighted_distance(projected[adapted], step[adapted], gain[adapted])
        assert all(nearest <= weighted_distance(other, step[adapted], gain[adapted]) for other in others)


def test_tight_bounds_hold_at_every_sample_and_are_reported():
    scenario = override_scenario(load_scenario(BASELINE), {"controller": TIGHT_BOUNDS})
    loop = ClosedLoop(scenario)
    signals = loop.steps(round(scenario.duration / scenario.sample_time))
    beta = np.array([s.parameter_estimate for s in signals])
    mu = np.array([s.friction_estimate for s in signals])
    lower, upper = np.array(TIGHT_BOUNDS["parameter_lower_bound"]), np.array(TIGHT_BOUNDS["parameter_upper_bound"])
    assert np.all((lower <= beta) & (beta <= upper))
    assert np.all((TIGHT_BOUNDS["friction_lower_bound"] <= mu) & (mu <= TIGHT_BOUNDS["friction_upper_bound"]))
    # the bounds were active: beta_1 sat on 0, beta_2 on 0.5, mu_hat on 0.2 at some samples
    assert np.any(beta[:, 0] == 0.0) and np.any(beta[:, 1] == 0.5) and np.any(mu[:, 0] == 0.2)

    state = loop.controller.estimator_state()
    assert np.array_equal(state.parameter_bounds.lower, lower)
    assert np.array_equal(state.friction_bounds.upper, TIGHT_BOUNDS["friction_upper_bound"])
    # a projection moved a component at each step on which the recorded estimate sits on a bound
    on_bound = (beta[1:] == lower) | (beta[1:] == upper)
    assert np.array_equal(state.parameter_clip_count, on_bound.sum(axis=0))
    friction_on_bound = (mu[1:] == -0.01) | (mu[1:] == 0.2)
    assert np.array_equal(state.friction_clip_count, friction_on_bound.sum(axis=0))
    assert state.parameter_clip_count[0] > 0 and state.parameter_clip_count[1] > 0 and state.friction_clip_count[0] > 0
    current = state.parameter_estimate
    assert np.array_equal(state.parameter_at_lower, current == lower)
    assert np.array_equal(state.parameter_at_upper, current == upper)


def test_known_parameters_are_not_projected():
    """A masked (beta_R) component keeps its value even with bounds around it, the others are clipped."""
    bounds = {**TIGHT_BOUNDS, "estimated_parameters": [True, True, False]}
    scenario = override_scenario(load_scenario(BASELINE), {"controller": bounds, "experiment": {"duration": 1.0}})
    loop = ClosedLoop(scenario)
    beta = np.array([s.parameter_estimate for s in loop.steps(200)])
    assert np.all(beta[:, 2] == scenario.controller["initial_parameters"][2])
    state = loop.controller.estimator_state()
    assert state.parameter_clip_count[2] == 0 and not state.parameter_at_lower[2] and not state.parameter_at_upper[2]
    assert state.parameter_clip_count[0] > 0


def test_frozen_estimates_hold_while_the_force_integral_integrates_and_unfreezing_resumes():
    loop = ClosedLoop(load_scenario(BASELINE))
    before = loop.steps(100)
    loop.controller.freeze_adaptation(True)
    assert loop.controller.estimator_state().frozen
    frozen = loop.steps(100)
    for s in frozen:
        assert np.array_equal(s.parameter_estimate, before[-1].parameter_estimate)
        assert np.array_equal(s.friction_estimate, before[-1].friction_estimate)
    sample_time = loop.controller.sample_time
    for previous, current in pairwise([before[-1], *frozen]):
        expected = previous.force_error_integral + sample_time * previous.force_error
        assert np.array_equal(current.force_error_integral, expected)  # I_{k+1} = I_k + T e_f(k) of (18)
    assert frozen[-1].force_error_integral[0] != frozen[0].force_error_integral[0]

    loop.controller.freeze_adaptation(False)
    assert not loop.controller.estimator_state().frozen
    resumed = loop.steps(20)
    assert not np.array_equal(resumed[0].parameter_estimate, frozen[-1].parameter_estimate)
    assert all(not np.array_equal(a.parameter_estimate, b.parameter_estimate) for a, b in pairwise(resumed))


def test_reset_gives_exactly_the_initial_estimates_at_the_next_sample():
    scenario = load_scenario(BASELINE)
    loop = ClosedLoop(scenario)
    before = loop.steps(300)
    assert not np.array_equal(before[-1].parameter_estimate, scenario.controller["initial_parameters"])
    loop.controller.reset_estimates()
    state = loop.controller.estimator_state()
    assert np.array_equal(state.parameter_estimate, scenario.controller["initial_parameters"])
    after = loop.step()
    assert np.array_equal(after.parameter_estimate, scenario.controller["initial_parameters"])
    assert np.array_equal(after.friction_estimate, scenario.controller["initial_friction"])
    # the force integral is not an estimate: the last sample's force error still enters it
    expected = before[-1].force_error_integral + loop.controller.sample_time * before[-1].force_error
    assert np.array_equal(after.force_error_integral, expected)
    # and adaptation goes on from the initial values
    assert not np.array_equal(loop.step().parameter_estimate, scenario.controller["initial_parameters"])


def test_discarded_rates_are_not_integrated_over_the_gap():
    loop = ClosedLoop(load_scenario(BASELINE))
    before = loop.steps(100)
    assert not np.array_equal(before[-1].parameter_estimate, before[-2].parameter_estimate)
    loop.controller.discard_pending_rates()
    after_gap = loop.step(interval=1.0)  # a long gap: nothing of the last sample is integrated over it
    assert np.array_equal(after_gap.parameter_estimate, before[-1].parameter_estimate)
    assert np.array_equal(after_gap.friction_estimate, before[-1].friction_estimate)
    assert np.array_equal(after_gap.force_error_integral, before[-1].force_error_integral)
    # the sample after the gap's own rates are integrated as usual
    following = loop.step()
    expected = after_gap.force_error_integral + loop.controller.sample_time * after_gap.force_error
    assert np.array_equal(following.force_error_integral, expected)
    assert not np.array_equal(following.parameter_estimate, after_gap.parameter_estimate)


def write(tmp_path, text: str):
    path = tmp_path / "scenario.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_yaml_infinity_is_the_default_and_finite_bounds_load(tmp_path):
    spelled_out = write(
        tmp_path,
        """
        adaptive_controller:
          ros__parameters:
            parameter_lower_bound: [-.inf, -.inf, -.inf]
            parameter_upper_bound: [.inf, .Inf, .INF]
            friction_lower_bound: [-.inf]
            friction_upper_bound: [.inf]
        """,
    )
    assert load_scenario(spelled_out).controller == load_scenario(BASELINE).controller
    finite = write(tmp_path, "adaptive_controller:\n  ros__parameters:\n    friction_lower_bound: [0.0]\n")
    assert load_scenario(finite).controller["friction_lower_bound"] == [0.0]


@pytest.mark.parametrize(
    ("values", "fragment"),
    [
        ("parameter_lower_bound: [0.0, 0.0]", "adaptive_controller.parameter_lower_bound: expected 3 values, got 2"),
        ("friction_upper_bound: [1.0, 1.0]", "adaptive_controller.friction_upper_bound: expected 1 values, got 2"),
        (
            "parameter_upper_bound: [.inf, .nan, .inf]",
            "adaptive_controller.parameter_upper_bound: a bound cannot be NaN",
        ),
        (
            "parameter_lower_bound: [0.0, 0.3, 0.0]\n    parameter_upper_bound: [1.0, 0.2, 5.0]",
            "adaptive_controller.parameter_lower_bound: entry 1 (0.3) is above parameter_upper_bound (0.2)",
        ),
        (
            "parameter_lower_bound: [0.2, 0.0, 0.0]",
            "adaptive_controller.initial_parameters: entry 0 (0.18) lies outside "
            "[parameter_lower_bound, parameter_upper_bound] = [0.2, inf]",
        ),
        ("friction_lower_bound: [0.1]", "adaptive_controller.initial_friction: entry 0 (0.0) lies outside"),
        (
            "friction_lower_bound: [-1.0]\n    friction_upper_bound: [-0.5]\n    initial_friction: [-0.7]",
            "adaptive_controller.friction_upper_bound: must be >= 0",
        ),
        ("parameter_upper_bound: [inf, inf, inf]", "expected a float, got 'inf' (YAML spells infinity .inf and -.inf)"),
        ("parameter_upper_bound: [1, 1, 5]", "expected a float, got 1 (write 1.0, not 1"),
    ],
)
def test_bad_bounds_name_the_key(tmp_path, values, fragment):
    with pytest.raises(ConfigError) as error:
        load_scenario(write(tmp_path, f"adaptive_controller:\n  ros__parameters:\n    {values}\n"))
    assert fragment in str(error.value)
