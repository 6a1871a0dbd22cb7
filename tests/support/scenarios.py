"""Scenarios the tests run: a shipped file, shortened."""

from __future__ import annotations

from pathlib import Path

from adaptive_force_control.configuration.scenario import Scenario, load_scenario, override_scenario


def short_scenario(path: Path, duration: float) -> Scenario:
    """The scenario file with ``experiment.duration`` set to ``duration`` (s)."""
    return override_scenario(load_scenario(path), {"experiment": {"duration": duration}})
