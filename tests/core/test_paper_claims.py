"""Every claim of the paper's Section 4, checked on the shipped scenarios (10 s each).

The tolerances are those of claims.py; the mutation tests below show that a wrong sign
or a missing term in the law breaks at least one of them.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from adaptive_force_control.analysis.claims import PAPER_SCENARIOS, evaluate_claims, run_data
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.runners.experiment import run_many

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


#: runs in a fresh interpreter with NUMBA_DISABLE_JIT=1, where the step kernels are plain Python that
#: look their callees up at call time: one term of the one implementation is mutated, then the claims
#: are evaluated on the named scenarios (their full 10 s) and printed as {claim: reproduced}
MUTATED_RUN = """
import json, sys
import numpy as np
from adaptive_force_control.analysis.claims import evaluate_claims, run_data
from adaptive_force_control.compiled import INTERPRETED
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.control import step_kernels
from adaptive_force_control.runners.experiment import run
assert INTERPRETED
mutation, names, true_beta = sys.argv[1], sys.argv[2].split(","), np.array(json.loads(sys.argv[3]))
if mutation == "friction_sign":
    friction_regressor = step_kernels.friction_regressor
    step_kernels.friction_regressor = lambda *args: -friction_regressor(*args)
elif mutation == "no_coriolis":
    # C(q, dq) of (1) left out of every regressor, and dJ_q/dt = 0: no C(r, dr)
    model_regressor, task_terms = step_kernels.model_regressor, step_kernels.task_terms
    step_kernels.model_regressor = lambda kind, p, q, qd, a, w, g: model_regressor(kind, p, q, qd, a, 0.0 * w, g)
    def without_jq_dot(*args):
        xd, r, rd, jx, jq, jq_inv, jq_dot, regular, smallest = task_terms(*args)
        return xd, r, rd, jx, jq, jq_inv, 0.0 * jq_dot, regular, smallest
    step_kernels.task_terms = without_jq_dot
elif mutation == "b_m_prime_sign":
    # B'_m = -[0; M_21 K_f] of (11) with the sign flipped: the K_f lambda term of Y_beta's other rows
    arguments = step_kernels.parameter_regressor_arguments
    step_kernels.parameter_regressor_arguments = lambda z_r, z_v, kf, nf: arguments(z_r, z_v, kf, -nf)
elif mutation != "none":
    raise SystemExit(f"unknown mutation {mutation}")
runs = {}
for name in names:
    result = run(load_scenario(f"config/scenarios/{name}.yaml"))
    runs[name] = run_data(result.series, result.reversals, result.fault_time)
print(json.dumps({claim.key: bool(claim.reproduced) for claim in evaluate_claims(runs, true_beta)}))
"""


def claims_with(mutation: str, names: list[str]) -> dict[str, bool]:
    """Which claims the named scenarios reproduce with ``mutation`` applied to the controller's step."""
    process = subprocess.run(
        [sys.executable, "-c", MUTATED_RUN, mutation, ",".join(names), json.dumps(TRUE_BETA.tolist())],
        env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
        capture_output=True,
        text=True,
        check=False,
    )
    assert process.returncode == 0, process.stderr
    return json.loads(process.stdout.strip().splitlines()[-1])


def test_the_unmutated_interpreted_step_reproduces_the_claims_the_mutations_break():
    """The mutation runs below are interpreted: unmutated, that path reproduces every claim they look at."""
    claims = claims_with("none", ["baseline", "no_adaptation"])
    assert claims["friction_estimate"] and claims["force_tracking"] and claims["adaptation_helps"]
    assert claims["reversal_jump"]


def test_a_wrong_friction_sign_breaks_the_friction_claim():
    assert not claims_with("friction_sign", ["baseline"])["friction_estimate"]


def test_a_missing_coriolis_term_breaks_the_tracking_claims():
    claims = claims_with("no_coriolis", ["baseline", "no_adaptation"])
    assert not (claims["force_tracking"] and claims["adaptation_helps"])


def test_a_wrong_sign_of_b_m_prime_breaks_a_claim():
    """B'_m = -[0; M_21 K_f] of (11) with the sign flipped."""
    claims = claims_with("b_m_prime_sign", ["baseline"])
    assert not (claims["friction_estimate"] and claims["reversal_jump"])
