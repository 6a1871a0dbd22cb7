"""Sweep files: the base scenario and the cells (a grid of axes or a list of cases), checked strictly.

A sweep file is YAML with the keys ``scenario`` (required: a scenario file, relative to the
sweep file or to the working directory), ``grid`` or ``cases`` (exactly one), and optionally
``name``, ``description``, ``duration`` and ``metric``. Parameters are spelled as in a scenario
file, node first: ``adaptive_controller.force_gain``, ``plant_sim.sensing.delay``,
``trajectory.force.r_f.offset``, ``experiment.duration``, ``/**.sample_time`` (every node).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, PLANT_NODE, TRAJECTORY_NODE
from adaptive_force_control.configuration.parameters import SHARED_SECTION, ConfigError, read_yaml_document
from adaptive_force_control.configuration.scenario import EXPERIMENT_SECTION, Scenario
from adaptive_force_control.sweeps.rows import METRICS

#: the node named in a sweep key -> the Scenario sections (override_scenario's names) it changes
NODE_SECTIONS: dict[str, tuple[str, ...]] = {
    PLANT_NODE: ("plant",),
    TRAJECTORY_NODE: ("trajectory",),
    CONTROLLER_NODE: ("controller",),
    EXPERIMENT_SECTION: ("experiment",),
    SHARED_SECTION: ("plant", "trajectory", "controller"),
}
TOP_LEVEL_KEYS = ("name", "description", "scenario", "duration", "metric", "grid", "cases")
DEFAULT_METRIC = "rms_e_f"


@dataclass(frozen=True)
class CellSpec:
    """One cell of a sweep, before it is built: its position, its name and the parameters it sets."""

    index: int
    name: str
    parameters: dict[str, Any]


@dataclass(frozen=True)
class SweepDefinition:
    """A checked sweep file: where its scenario is, the cells in file order, the axes of a grid."""

    name: str
    path: Path
    scenario_path: Path
    duration: float | None
    metric: str
    cells: list[CellSpec]
    axes: dict[str, list[Any]] | None
    document: dict[str, Any]

    @property
    def kind(self) -> str:
        return "grid" if self.axes is not None else "cases"

    @property
    def parameter_keys(self) -> list[str]:
        """Every parameter some cell sets, in order of first appearance."""
        keys: dict[str, None] = {}
        for cell in self.cells:
            keys.update(dict.fromkeys(cell.parameters))
        return list(keys)


def split_key(key: Any, where: str) -> tuple[str, str]:
    """``node.parameter`` -> (node, parameter), refusing an unknown node."""
    if not isinstance(key, str):
        raise ConfigError(f"{where}: {key!r}: parameter keys are strings such as adaptive_controller.force_gain")
    node, _, parameter = key.partition(".")
    if node not in NODE_SECTIONS or not parameter:
        raise ConfigError(
            f"{where}: {key!r}: expected <node>.<parameter> with node one of {', '.join(NODE_SECTIONS)} "
            "(e.g. adaptive_controller.force_gain)"
        )
    return node, parameter


def format_value(value: Any) -> str:
    """A parameter value as a cell name or a tick shows it (a one-element list as its element)."""
    if isinstance(value, list) and len(value) == 1:
        value = value[0]
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def scenario_changes(base: Scenario, parameters: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The cell's parameters as override_scenario's changes.

    A scalar given for a list parameter of the base scenario stands for the one-element list
    (``force_gain: 0.04`` is ``[0.04]``); lengths and types are then checked by override_scenario.
    """
    changes: dict[str, dict[str, Any]] = {}
    for key, value in parameters.items():
        node, parameter = split_key(key, "cell")
        for section in NODE_SECTIONS[node]:
            current = getattr(base, section).get(parameter)
            wrapped = [value] if isinstance(current, list) and not isinstance(value, list) else value
            changes.setdefault(section, {})[parameter] = wrapped
    return changes


def _grid_cells(where: str, grid: Any) -> tuple[dict[str, list[Any]], list[CellSpec]]:
    if not isinstance(grid, dict) or not grid:
        raise ConfigError(f"{where}: grid: expected a mapping of parameter keys to lists of values")
    for key, values in grid.items():
        split_key(key, f"{where}: grid")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: grid.{key}: expected a non-empty list of values, got {values!r}")
    short = [key.partition(".")[2] for key in grid]
    labels = [name if short.count(name) == 1 else key for name, key in zip(short, grid, strict=True)]
    cells = [
        CellSpec(
            index,
            ", ".join(f"{label}={format_value(value)}" for label, value in zip(labels, combination, strict=True)),
            dict(zip(grid, combination, strict=True)),
        )
        for index, combination in enumerate(itertools.product(*grid.values()))
    ]
    return dict(grid), cells


def _case_cells(where: str, cases: Any) -> list[CellSpec]:
    if not isinstance(cases, list) or not cases:
        raise ConfigError(f"{where}: cases: expected a non-empty list of mappings (name and parameter keys)")
    cells, names = [], set()
    for index, case in enumerate(cases):
        if not isinstance(case, dict):
            raise ConfigError(f"{where}: cases[{index}]: expected a mapping, got {case!r}")
        parameters = {key: value for key, value in case.items() if key != "name"}
        for key in parameters:
            split_key(key, f"{where}: cases[{index}]")
        name = case.get("name", f"case {index}")
        if not isinstance(name, str) or name in names:
            raise ConfigError(f"{where}: cases[{index}].name: expected a unique string, got {name!r}")
        names.add(name)
        cells.append(CellSpec(index, name, parameters))
    return cells


def _scenario_path(where: Path, value: Any) -> Path:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: scenario: expected the path of a scenario file, got {value!r}")
    candidates = [Path(value)] if Path(value).is_absolute() else [where.parent / value, Path.cwd() / value]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(f"{where}: scenario: no such file (looked at {', '.join(str(c) for c in candidates)})")


def load_sweep(path: str | Path) -> SweepDefinition:
    """Read and check a sweep file's structure; the cells' parameters are checked when they are built."""
    path = Path(path)
    document = read_yaml_document(path, "sweep file")
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: expected a mapping with the keys {', '.join(TOP_LEVEL_KEYS)}")
    for key in document:
        if key not in TOP_LEVEL_KEYS:
            raise ConfigError(f"{path}: {key}: unknown key (known: {', '.join(TOP_LEVEL_KEYS)})")
    if ("grid" in document) == ("cases" in document):
        raise ConfigError(f"{path}: give exactly one of grid (axes, every combination) and cases (a list)")
    name = document.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{path}: name: expected a string, got {name!r}")
    if not isinstance(document.get("description", ""), str):
        raise ConfigError(f"{path}: description: expected a string, got {document['description']!r}")
    duration = document.get("duration")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, int | float) or duration <= 0):
        raise ConfigError(f"{path}: duration: expected a positive number of seconds, got {duration!r}")
    metric = document.get("metric", DEFAULT_METRIC)
    if metric not in METRICS:
        raise ConfigError(f"{path}: metric: must be one of {list(METRICS)}, got {metric!r}")
    if "grid" in document:
        axes, cells = _grid_cells(str(path), document["grid"])
    else:
        axes, cells = None, _case_cells(str(path), document["cases"])
    return SweepDefinition(
        name=name,
        path=path,
        scenario_path=_scenario_path(path, document.get("scenario")),
        duration=None if duration is None else float(duration),
        metric=metric,
        cells=cells,
        axes=axes,
        document=document,
    )
