"""Scenario files: one ROS 2 parameter file for every node of a run, loaded and validated.

A scenario is one ROS 2 parameter file with sections for the nodes ``plant_sim``,
``trajectory`` and ``adaptive_controller``, shared parameters under ``/**`` and run
settings under ``experiment`` (a section no node reads). Every parameter has a default,
and the defaults are the paper's baseline of Section 4.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from adaptive_force_control.configuration.controller_schema import CONTROLLER_SCHEMA
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, PLANT_NODE, TRAJECTORY_NODE, validate_node
from adaptive_force_control.configuration.parameters import (
    SHARED_SECTION,
    ConfigError,
    Spec,
    read_parameter_file,
    validate_section,
)
from adaptive_force_control.configuration.plant_schema import PLANT_SCHEMA
from adaptive_force_control.configuration.scenario_checks import check_scenario
from adaptive_force_control.configuration.shared_schema import SHARED_SCHEMA
from adaptive_force_control.configuration.trajectory_schema import trajectory_schema

EXPERIMENT_SECTION = "experiment"

EXPERIMENT_SCHEMA: dict[str, Spec] = {
    "duration": Spec("float", 10.0, minimum=1e-9, doc="simulated time (s)"),
    "divergence_threshold": Spec("float", 50.0, minimum=0.0, doc="|e_f| (N) that counts as diverged"),
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: each node's parameters (shared ones included)."""

    name: str
    plant: dict[str, Any]
    trajectory: dict[str, Any]
    controller: dict[str, Any]
    experiment: dict[str, Any]

    @property
    def sample_time(self) -> float:
        return self.plant["sample_time"]

    @property
    def duration(self) -> float:
        return self.experiment["duration"]


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise ConfigError naming the key on any problem."""
    path = Path(path)
    sections = read_parameter_file(path)
    known = {SHARED_SECTION, PLANT_NODE, TRAJECTORY_NODE, CONTROLLER_NODE, EXPERIMENT_SECTION}
    for name in sections:
        if name not in known:
            raise ConfigError(f"{path}: {name}: unknown section (known: {', '.join(sorted(known))})")
    shared_values = sections.get(SHARED_SECTION, {})
    validate_section(SHARED_SECTION, shared_values, SHARED_SCHEMA)
    shared = {**{k: s.default for k, s in SHARED_SCHEMA.items()}, **shared_values}

    def node(name: str, schema: dict[str, Spec]) -> dict[str, Any]:
        return validate_node(name, {**shared_values, **sections.get(name, {})}, {**SHARED_SCHEMA, **schema})

    scenario = Scenario(
        name=path.stem,
        plant=node(PLANT_NODE, PLANT_SCHEMA),
        trajectory=node(TRAJECTORY_NODE, trajectory_schema(shared)),
        controller=node(CONTROLLER_NODE, CONTROLLER_SCHEMA),
        experiment=validate_section(EXPERIMENT_SECTION, sections.get(EXPERIMENT_SECTION, {}), EXPERIMENT_SCHEMA),
    )
    check_scenario(scenario)
    return scenario


def override_scenario(scenario: Scenario, changes: dict[str, dict[str, Any]]) -> Scenario:
    """A copy of the scenario with some parameters changed, validated like a file.

    ``changes`` maps "plant", "trajectory", "controller" or "experiment" to {parameter: value}.
    """
    sections = {
        "plant": (PLANT_NODE, PLANT_SCHEMA),
        "trajectory": (TRAJECTORY_NODE, None),
        "controller": (CONTROLLER_NODE, CONTROLLER_SCHEMA),
    }
    updated: dict[str, dict[str, Any]] = {}
    for section, values in changes.items():
        merged = {**getattr(scenario, section), **values}
        if section == "experiment":
            updated[section] = validate_section(EXPERIMENT_SECTION, merged, EXPERIMENT_SCHEMA)
            continue
        if section not in sections:
            raise ConfigError(f"{section}: unknown section (known: plant, trajectory, controller, experiment)")
        node, schema = sections[section]
        schema = trajectory_schema(merged) if schema is None else schema
        updated[section] = validate_node(node, merged, {**SHARED_SCHEMA, **schema})
    result = dataclasses.replace(scenario, **updated)
    check_scenario(result)
    return result
