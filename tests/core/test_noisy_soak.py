"""A long run with sensor noise: the projection keeps beta_hat and mu_hat in their bounds and the
errors bounded; without it the same run takes estimates out of the physical box.

Measured here over 10 minutes (AFC_SOAK=1): with this noise the gradient law does not drift
(after the first minute beta_hat stays within 0.1 of the truth, mu_hat within 0.2 +- 0.013, the
errors constant); what the projection prevents is the transient's excursion of beta_1 and beta_2
below zero (to -0.49), which the noise-free law makes too.

In CI the runs last 60 s of simulated time; AFC_SOAK=1 runs the issue's 10 minutes. In-process,
the same rules as the ROS graph in lockstep (sensor chain, supervisor, projection).
"""

import os

import numpy as np
import pytest

from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from support.paths import BASELINE

pytestmark = pytest.mark.soak

DURATION = 600.0 if os.environ.get("AFC_SOAK") == "1" else 60.0
#: noise a wrist sensor and encoder-differenced velocities have (within the limits of docs/robustness.md)
NOISE = {"sensing.seed": 7, "sensing.force_noise": 0.5, "sensing.velocity_noise": 0.002, "sensing.position_noise": 1e-5}
#: the box a user knows the parameters lie in: each true beta_i within a factor of 3, 0 <= mu <= 1
BOUNDS = {
    "parameter_lower_bound": [0.1, 0.1, 1.0],
    "parameter_upper_bound": [1.0, 1.0, 10.0],
    "friction_lower_bound": [0.0],
    "friction_upper_bound": [1.0],
}
TRUE_BETA = np.array([0.363, 0.353, 3.694])


def noisy_run(projection: bool):
    controller = dict(BOUNDS) if projection else {}
    scenario = override_scenario(
        load_scenario(BASELINE),
        {"plant": NOISE, "controller": controller, "experiment": {"duration": DURATION}},
    )
    return run(scenario)


@pytest.fixture(scope="module")
def runs():
    return {projection: noisy_run(projection) for projection in (True, False)}


def test_projection_keeps_the_estimates_in_their_bounds_and_the_errors_bounded(runs):
    result = runs[True]
    assert result.termination == "completed", result.message
    beta, mu = result.series["parameter_estimate"], result.series["friction_estimate"]
    assert np.all(beta >= BOUNDS["parameter_lower_bound"]) and np.all(beta <= BOUNDS["parameter_upper_bound"])
    assert np.all(mu >= 0.0) and np.all(mu <= 1.0)
    time, truth = result.series["time"], result.truth
    last = time > time[-1] - 10.0
    rms_f = float(np.sqrt(np.mean(truth["force_error"][last] ** 2)))
    rms_p = float(np.sqrt(np.mean(truth["motion_error"][last] ** 2)))
    print(
        f"{DURATION:g} s with noise, projection: true rms e_f {rms_f:.3f} N, rms e_p {rms_p * 1e3:.3f} mm over the "
        f"last 10 s; beta_hat {beta[-1].round(3).tolist()} (true {TRUE_BETA.tolist()}), mu_hat {mu[-1, 0]:.3f}"
    )
    assert rms_f < 2.0 and rms_p < 1e-3
    assert np.max(np.abs(result.series["torque"])) <= 50.0


def test_without_projection_the_estimates_leave_the_box(runs):
    """What the safeguard prevents: the unprojected gradient law, fed the same noise, takes an estimate
    out of the physically meaningful box (a negative beta in the transient); neither run drifts after it."""
    projected, free = runs[True], runs[False]
    beta, mu = free.series["parameter_estimate"], free.series["friction_estimate"]
    below = beta < BOUNDS["parameter_lower_bound"]
    above = beta > BOUNDS["parameter_upper_bound"]
    outside = below.any(axis=1) | above.any(axis=1) | (mu[:, 0] < 0.0) | (mu[:, 0] > 1.0)
    print(
        f"{DURATION:g} s with noise, no projection: estimates outside the box in {np.mean(outside):.1%} of samples; "
        f"beta_hat range {beta.min(axis=0).round(3).tolist()} .. {beta.max(axis=0).round(3).tolist()}, "
        f"mu_hat {mu.min():.3f} .. {mu.max():.3f}; ended: {free.termination}"
    )
    assert outside.any()
    assert not np.array_equal(projected.series["parameter_estimate"], beta)
    settled = free.series["time"] > 30.0
    for result in (projected, free):
        drift = np.abs(result.series["parameter_estimate"][settled] - TRUE_BETA).max(axis=0)
        assert np.all(drift < 0.2), drift
