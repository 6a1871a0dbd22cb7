"""Every claim of the paper's Section 4, checked on the shipped scenarios (10 s each).

The tolerances are those of claims.py; the mutation tests below show that a wrong sign
or a missing term in the law breaks at least one of them.
"""

import dataclasses

import numpy as np
import pytest

from adaptive_force_control.analysis.claims import PAPER_SCENARIOS, evaluate_claims, run_data
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.control import controller as controller_module
from adaptive_force_control.runners.experiment import run, run_many

TRUE_BETA = np.array([0.363, 0.353, 3.694])


def scenario(name):
    return load_scenario(f"config/scenarios/{name}.yaml")


@pytest.fixture(scope="module")
def paper_runs():
    results = run_many([scenario(name) for name in PAPER_SCENARIOS], quiet=True)
    return {r.scenario: run_data(r.series, r.reversals, r.fault_time) for r in results}


@pytest.fixture(scope="module")
def claims(paper_runs):
    return {claim.key: claim for claim in evaluate_claims(paper_runs, TRUE_BETA)}


REPRODUCED = [
    "position_tracking",
    "force_tracking",
    "friction_estimate",
    "parameters_not_converged",
    "reversal_jump",
    "adaptation_helps",
    "force_gain_ordering",
    "force_feedback_transient",
    "force_feedback_motion",
    "force_feedback_unstable",
]


@pytest.mark.parametrize("key", REPRODUCED)
def test_claim_is_reproduced(claims, key):
    assert claims[key].reproduced, claims[key].evidence


def test_every_claim_is_covered(claims):
    assert set(claims) == {*REPRODUCED, "instability_onset"}


def test_instability_onset_is_later_than_the_paper_reports(paper_runs, claims):
    """Our G_f = 1 run loses contact at ~1.4 s, not ~0.8 s (docs/reproduction.md: 'Deviation: the G_f = 1 onset')."""
    onset = paper_runs["gf_1"].metrics["divergence_time"]
    assert not claims["instability_onset"].reproduced
    assert 1.2 < onset < 1.6
    series = paper_runs["gf_1"].series
    early = np.abs(series["force_error"][(series["time"] > 0.2) & (series["time"] < 1.0)])
    late = np.abs(series["force_error"][series["time"] > onset - 0.1])
    assert early.max() < 1.5 < late.max()


def test_numbers_the_claims_rest_on(paper_runs):
    base = paper_runs["baseline"].metrics
    assert base["rms_e_p"] < 5e-5
    assert base["rms_e_f_after_2s"] < 0.3
    assert abs(base["final_mu_hat"][0] - 0.2) < 0.02
    assert paper_runs["kf_0"].metrics["rms_e_f"] > 3 * base["rms_e_f"]
    assert not any(paper_runs[name].metrics["diverged"] for name in PAPER_SCENARIOS if name != "gf_1")


def claims_with(monkeypatch, names, **replacements):
    for attribute, replacement in replacements.items():
        monkeypatch.setattr(controller_module, attribute, replacement)
    runs = {}
    for name in names:
        result = run(scenario(name))
        runs[name] = run_data(result.series, result.reversals, result.fault_time)
    return {claim.key: claim for claim in evaluate_claims(runs, TRUE_BETA)}


def test_a_wrong_friction_sign_breaks_the_friction_claim(monkeypatch):
    original = controller_module.friction_regressor
    claims = claims_with(monkeypatch, ["baseline"], friction_regressor=lambda *a: -original(*a))
    assert not claims["friction_estimate"].reproduced


class WithoutCoriolis:
    """The controller's model with C(q, dq) of (1) left out of every regressor (with dJ_q = 0: no C(r, dr))."""

    def __init__(self, model):
        self.model = model

    def regressor(self, q, qd, acceleration, velocity, gravity=True):
        return self.model.regressor(q, qd, acceleration, 0.0 * velocity, gravity)


def test_a_missing_coriolis_term_breaks_the_tracking_claims(monkeypatch):
    original = controller_module.parameter_regressor

    def without_coriolis(model, kin, *rest):
        still = dataclasses.replace(kin, joint_task_jacobian_dot=0.0 * kin.joint_task_jacobian_dot)
        return original(WithoutCoriolis(model), still, *rest)

    claims = claims_with(monkeypatch, ["baseline", "no_adaptation"], parameter_regressor=without_coriolis)
    assert not (claims["force_tracking"].reproduced and claims["adaptation_helps"].reproduced)


def test_a_wrong_sign_of_b_m_prime_breaks_a_claim(monkeypatch):
    """B'_m = -[0; M_21 K_f] of (11) with the sign flipped."""
    original = controller_module.parameter_regressor

    def flipped(model, kin, z_r, z_v, force_gain, normal_force):
        b_m_prime = original(model, kin, 0 * z_r, 0 * z_v, force_gain, normal_force) - original(
            model, kin, 0 * z_r, 0 * z_v, force_gain, 0 * normal_force
        )
        return original(model, kin, z_r, z_v, force_gain, normal_force) - 2 * b_m_prime

    claims = claims_with(monkeypatch, ["baseline"], parameter_regressor=flipped)
    assert not (claims["friction_estimate"].reproduced and claims["reversal_jump"].reproduced)
