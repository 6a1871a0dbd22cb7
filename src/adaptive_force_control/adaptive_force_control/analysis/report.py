"""The Markdown report of a paper reproduction: metrics per scenario and the claims' verdicts."""

from __future__ import annotations

from typing import Any

from adaptive_force_control.analysis.claims import Claim

_COLUMNS = (
    ("rms_e_p", "rms e_p (mm)", 1e3),
    ("max_e_p", "max e_p (mm)", 1e3),
    ("rms_e_f", "rms e_f (N)", 1.0),
    ("max_e_f", "max e_f (N)", 1.0),
    ("rms_e_p_after_2s", "rms e_p t>=2 (mm)", 1e3),
    ("rms_e_f_after_2s", "rms e_f t>=2 (N)", 1.0),
)


def _number(value: Any, scale: float = 1.0) -> str:
    if value is None:
        return "-"
    return f"{value * scale:.4g}"


def metrics_table(metrics: dict[str, dict[str, Any]]) -> list[str]:
    header = ["scenario", *(label for _, label, _ in _COLUMNS), "final mu_hat", "final beta_hat", "diverged at (s)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, m in metrics.items():
        cells = [name, *(_number(m[key], scale) for key, _, scale in _COLUMNS)]
        cells.append(_number(m["final_mu_hat"][0]))
        cells.append(", ".join(f"{v:.3f}" for v in m["final_beta_hat"]))
        cells.append(_number(m["divergence_time"]) if m["diverged"] else "no")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _cell(text: str) -> str:
    """Table cell text: a literal | (as in |e_f|) must not end the cell."""
    return text.replace("|", "\\|")


def claims_table(claims: list[Claim]) -> list[str]:
    lines = ["| claim | reproduced | measured |", "|---|---|---|"]
    for claim in claims:
        verdict = "yes" if claim.reproduced else "**no**"
        lines.append(f"| {_cell(claim.statement)} | {verdict} | {_cell(claim.evidence)} |")
    return lines


def render_report(
    metrics: dict[str, dict[str, Any]],
    claims: list[Claim],
    notes: dict[str, str],
    figures: list[str],
) -> str:
    """report.md: the comparison table, every claim marked reproduced or not, the figures."""
    reproduced = sum(claim.reproduced for claim in claims)
    lines = [
        "# Reproduction of Yao & Tomizuka, Section 4",
        "",
        f"{reproduced} of {len(claims)} claims reproduced. Metrics in SI-derived units; force metrics leave "
        "out t = 0; 'diverged' is the first |e_f| > 50 N or the plant stopping the run (contact lost).",
        "",
        "## Claims",
        "",
        *claims_table(claims),
        "",
        "## Metrics per scenario",
        "",
        *metrics_table(metrics),
        "",
    ]
    ended = {name: note for name, note in notes.items() if note}
    if ended:
        lines += ["## Runs that ended early", ""]
        lines += [f"- {name}: {note}" for name, note in ended.items()]
        lines.append("")
    if figures:
        lines += ["## Figures", ""]
        lines += [f"- [{figure}]({figure})" for figure in figures]
        lines.append("")
    return "\n".join(lines)
