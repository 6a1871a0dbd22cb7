"""The parameters of every node of a run, as the recorder stores them in the bag (no ROS runtime).

The recorder asks each node it discovers for all its parameters (the node's
``list_parameters`` and ``get_parameters`` services, as ``ros2 param dump`` does) and writes
one MCAP Metadata record per node: name ``ros2_parameters``, with ``node`` (the full node
name) and ``parameters`` (a YAML mapping of parameter name to value). A bag therefore
describes its own scenario: analysis and re-runs need no separate scenario file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from adaptive_force_control.configuration.parameters import flatten
from adaptive_force_control_ros.bags.recorded_qos import load_yaml

PARAMETERS_RECORD = "ros2_parameters"


def parameters_metadata(node: str, parameters: dict[str, Any]) -> dict[str, str]:
    """The Metadata record's key-value strings for one node's parameters."""
    return {"node": node, "parameters": yaml.safe_dump(dict(sorted(parameters.items())), sort_keys=False)}


def recorded_parameters(bag: Path) -> dict[str, dict[str, Any]]:
    """{full node name: {parameter: value}} of every node the recorder asked; {} for a bag without any.

    A node answered more than once (a restart) keeps its latest answer.
    """
    return {node: _parameters(text) for node, text in _parameter_texts(bag).items()}


def _parameter_texts(bag: Path) -> dict[str, str]:
    """{full node name: its parameters' YAML text} of the bag's parameter records (the latest of each node)."""
    texts: dict[str, str] = {}
    with Path(bag).open("rb") as stream:
        try:
            records = list(make_reader(stream).iter_metadata())
        except McapError:
            return {}  # no summary (a torn file): no index to find them by
    for record in records:
        if record.name == PARAMETERS_RECORD and "node" in record.metadata:
            texts[record.metadata["node"]] = record.metadata.get("parameters", "")
    return texts


def _parameters(text: str) -> dict[str, Any]:
    values = load_yaml(text) or {}
    return values if isinstance(values, dict) else {}


def node_parameters(bag: Path, node: str) -> dict[str, Any] | None:
    """One node's recorded parameters (``node`` with or without the leading ``/``), or None."""
    text = _parameter_texts(bag).get("/" + node.lstrip("/"))
    return None if text is None else _parameters(text)


def parameter_file_text(node: str, parameters: dict[str, Any]) -> str:
    """A ROS 2 parameter file (``--params-file``) that gives ``node`` these parameters (nested keys)."""
    nested: dict[str, Any] = {}
    for name, value in sorted(flatten(parameters).items()):
        parts = name.split(".")
        branch = nested
        for part in parts[:-1]:
            branch = branch.setdefault(part, {})
        branch[parts[-1]] = value
    return yaml.safe_dump({node: {"ros__parameters": nested}}, sort_keys=False)
