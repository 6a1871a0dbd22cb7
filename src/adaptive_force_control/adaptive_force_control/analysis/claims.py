"""The claims of the paper's Section 4, each checked against the shipped scenarios' runs.

Every claim is a comparison of measured numbers with a stated tolerance; the numbers
are returned with the verdict so that the report (and the tests) show them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control.analysis.metrics import compute_metrics

PAPER_SCENARIOS = ("baseline", "no_adaptation", "kf_0", "kf_0p04", "gf_0p5", "gf_1")
TRUE_FRICTION = 0.2
#: the paper: "with G_f = 1, the system suddenly goes to unstable around t = 0.8 s"
PAPER_INSTABILITY_TIME = 0.8
#: the claims look at the first reversal (t = 2 s) and at windows after it
MIN_DURATION = 4.0


@dataclass(frozen=True)
class Claim:
    key: str
    statement: str
    reproduced: bool
    evidence: str


@dataclass(frozen=True)
class RunData:
    """What a claim may look at: a run's series, metrics and friction reversal times."""

    series: dict[str, np.ndarray]
    metrics: dict
    reversals: tuple[float, ...]


def run_data(series: dict[str, np.ndarray], reversals: list[float], fault_time: float | None) -> RunData:
    return RunData(series, compute_metrics(series, fault_time=fault_time), tuple(reversals))


def _window_rms(series: dict[str, np.ndarray], name: str, start: float, end: float) -> float:
    t = series["time"]
    mask = (t > start) & (t <= end)
    values = np.linalg.norm(series[name].reshape(len(t), -1)[mask], axis=1)
    return float(np.sqrt(np.mean(values**2)))


def _largest_torque_step(series: dict[str, np.ndarray], start: float, end: float) -> tuple[float, float]:
    """Largest |tau_k - tau_{k-1}| with t_k in (start, end], and its time."""
    t = series["time"][1:]
    steps = np.linalg.norm(np.diff(series["torque"], axis=0), axis=1)
    mask = (t > start) & (t <= end)
    index = int(np.argmax(steps[mask]))
    return float(steps[mask][index]), float(t[mask][index])


def evaluate_claims(runs: dict[str, RunData], true_parameters: np.ndarray) -> list[Claim]:
    """Check every claim of Section 4 that the given runs allow (see PAPER_SCENARIOS)."""
    claims: list[Claim] = []
    base = runs["baseline"]
    bm = base.metrics
    if bm["simulated_time"] < MIN_DURATION:
        return [
            Claim(
                "not_evaluated",
                "Section 4 claims",
                False,
                f"not evaluated: the baseline covers {bm['simulated_time']:.2f} s, the claims need {MIN_DURATION} s",
            )
        ]

    ok = bm["rms_e_p_after_2s"] < 1e-4 and bm["max_e_p"] < 1e-3
    claims.append(
        Claim(
            "position_tracking",
            "Good position tracking (Figs. 2-3): rms e_p (t >= 2 s) < 0.1 mm and max |e_p| < 1 mm",
            ok,
            f"rms e_p (t >= 2 s) = {bm['rms_e_p_after_2s'] * 1e3:.4f} mm, max |e_p| = {bm['max_e_p'] * 1e3:.4f} mm",
        )
    )
    ok = bm["rms_e_f_after_2s"] < 0.5 and not bm["diverged"]
    claims.append(
        Claim(
            "force_tracking",
            "Good force tracking (Figs. 4-5): rms e_f (t >= 2 s) < 0.5 N, i.e. under 5 % of |lambda_d| >= 10 N",
            ok,
            f"rms e_f (t >= 2 s) = {bm['rms_e_f_after_2s']:.3f} N, max |e_f| (t > 0) = {bm['max_e_f']:.3f} N",
        )
    )
    t = base.series["time"]
    late_mu = float(np.mean(base.series["friction_estimate"][t >= t[-1] - 2.0, 0]))
    claims.append(
        Claim(
            "friction_estimate",
            f"mu_hat approaches the true mu = {TRUE_FRICTION} (Fig. 7): mean over the last 2 s within 0.02",
            abs(late_mu - TRUE_FRICTION) < 0.02,
            f"mean mu_hat over the last 2 s = {late_mu:.4f}, final {bm['final_mu_hat'][0]:.4f}",
        )
    )
    beta_error = float(
        np.linalg.norm(np.array(bm["final_beta_hat"]) - true_parameters) / np.linalg.norm(true_parameters)
    )
    claims.append(
        Claim(
            "parameters_not_converged",
            "beta_hat need not reach the true beta (Fig. 6, no persistent excitation): relative error stays > 5 %",
            beta_error > 0.05,
            f"final beta_hat = {np.round(bm['final_beta_hat'], 3).tolist()}, true {true_parameters.tolist()}, "
            f"relative error {beta_error:.1%}",
        )
    )
    near = [time for time in base.reversals if abs(time - 2.0) < 0.05]
    if near:
        jump, jump_time = _largest_torque_step(base.series, 1.0, 3.0)
        before, _ = _largest_torque_step(base.series, 1.0, 1.9)
        ok = abs(jump_time - near[0]) <= 0.025 and jump >= 5.0 * before
        evidence = (
            f"sliding velocity reverses at t = {near[0]:.4f} s; largest torque step in 1-3 s is "
            f"{jump:.3f} N m at t = {jump_time:.3f} s, {jump / before:.1f} x the largest in 1-1.9 s"
        )
    else:
        ok, evidence = False, f"no velocity reversal within 50 ms of t = 2 s (reversals: {base.reversals})"
    claims.append(
        Claim(
            "reversal_jump",
            "A sudden change near t = 2 s where the motion reverses (Figs. 3-9): the torque steps by >= 5 x "
            "its largest step before, within 25 ms of the reversal",
            ok,
            evidence,
        )
    )
    if "no_adaptation" in runs:
        na = runs["no_adaptation"]
        nm = na.metrics
        s_base = _window_rms(base.series, "sliding_vector", 0.0, t[-1])
        s_none = _window_rms(na.series, "sliding_vector", 0.0, t[-1])
        ok = nm["rms_e_p"] > 2.0 * bm["rms_e_p"] and nm["rms_e_f"] > bm["rms_e_f"] and s_none > s_base
        claims.append(
            Claim(
                "adaptation_helps",
                "Larger errors without adaptation (Figs. 3, 5, 8): rms e_p more than doubles, rms e_f and rms |s| grow",
                ok,
                f"rms e_p {nm['rms_e_p'] * 1e3:.4f} vs {bm['rms_e_p'] * 1e3:.4f} mm; "
                f"rms e_f {nm['rms_e_f']:.3f} vs {bm['rms_e_f']:.3f} N; rms |s| {s_none:.2e} vs {s_base:.2e}",
            )
        )
    if "kf_0" in runs and "kf_0p04" in runs:
        values = [runs["kf_0"].metrics["rms_e_f"], bm["rms_e_f"], runs["kf_0p04"].metrics["rms_e_f"]]
        claims.append(
            Claim(
                "force_gain_ordering",
                "Larger K_f gives better force tracking (Fig. 11): rms e_f falls from K_f = 0 to 0.02 to 0.04",
                values[0] > values[1] > values[2],
                f"rms e_f = {values[0]:.3f} / {values[1]:.3f} / {values[2]:.3f} N for K_f = 0 / 0.02 / 0.04",
            )
        )
    if "gf_0p5" in runs:
        gm = runs["gf_0p5"]
        early_base = _window_rms(base.series, "force_error", 0.0, 1.0)
        early_gf = _window_rms(gm.series, "force_error", 0.0, 1.0)
        claims.append(
            Claim(
                "force_feedback_transient",
                "G_f = 0.5 gives a better force transient than G_f = 0 (Fig. 13): smaller rms e_f over 0 < t <= 1 s",
                early_gf < early_base and not gm.metrics["diverged"],
                f"rms e_f over (0, 1] s = {early_gf:.3f} N (G_f = 0.5) vs {early_base:.3f} N (G_f = 0)",
            )
        )
        ratio = gm.metrics["rms_e_p"] / bm["rms_e_p"]
        claims.append(
            Claim(
                "force_feedback_motion",
                "G_f has little effect on position tracking (Fig. 12): rms e_p with G_f = 0.5 within 25 % of G_f = 0",
                0.8 < ratio < 1.25,
                f"rms e_p = {gm.metrics['rms_e_p'] * 1e3:.4f} vs {bm['rms_e_p'] * 1e3:.4f} mm (ratio {ratio:.3f})",
            )
        )
    if "gf_1" in runs and "gf_0p5" in runs:
        unstable = runs["gf_1"].metrics
        ok = unstable["diverged"] and not bm["diverged"] and not runs["gf_0p5"].metrics["diverged"]
        claims.append(
            Claim(
                "force_feedback_unstable",
                "G_f = 1 goes unstable (Fig. 13) while G_f = 0 and 0.5 stay stable",
                ok,
                f"G_f = 1 diverged at t = {unstable['divergence_time']} s; G_f = 0 / 0.5 diverged: "
                f"{bm['diverged']} / {runs['gf_0p5'].metrics['diverged']}",
            )
        )
        onset = unstable["divergence_time"]
        claims.append(
            Claim(
                "instability_onset",
                f"... suddenly, around t = {PAPER_INSTABILITY_TIME} s (Fig. 13): onset within 0.3 s of it",
                onset is not None and abs(onset - PAPER_INSTABILITY_TIME) <= 0.3,
                f"onset (|e_f| > 50 N or contact lost) at t = {onset} s",
            )
        )
    return claims
