"""Parameter files in the ROS 2 format (node name -> ros__parameters), validated strictly.

The same YAML files configure the in-process runner and the ROS nodes. Validation mirrors
ROS 2's strict typing (a float parameter given as an integer is an error: write 1.0, not 1)
and names the offending key as a dotted path, before anything runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

SHARED_SECTION = "/**"


class ConfigError(ValueError):
    """A parameter file is malformed; the message names the key."""


@dataclass(frozen=True)
class Spec:
    """Expected type of one parameter: 'float', 'int', 'bool', 'str', 'float[]', 'bool[]', 'str[]'."""

    kind: str
    default: Any = None
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    required: bool = False
    doc: str = ""


def _is_float(value: Any) -> bool:
    return isinstance(value, float)


def _check(path: str, spec: Spec, value: Any) -> Any:
    scalar_kind = spec.kind.removesuffix("[]")
    items = value if spec.kind.endswith("[]") else [value]
    if spec.kind.endswith("[]") and not isinstance(value, list):
        raise ConfigError(f"{path}: expected a list of {scalar_kind}s, got {value!r}")
    for item in items:
        if scalar_kind == "float" and not _is_float(item):
            hint = " (write 1.0, not 1: ROS 2 parameters are strictly typed)" if isinstance(item, int) else ""
            if isinstance(item, str) and item.strip().lstrip("+-").lower() in ("inf", "infinity"):
                hint = " (YAML spells infinity .inf and -.inf)"
            raise ConfigError(f"{path}: expected a float, got {item!r}{hint}")
        if scalar_kind == "int" and (not isinstance(item, int) or isinstance(item, bool)):
            raise ConfigError(f"{path}: expected an integer, got {item!r}")
        if scalar_kind == "bool" and not isinstance(item, bool):
            raise ConfigError(f"{path}: expected true or false, got {item!r}")
        if scalar_kind == "str" and not isinstance(item, str):
            raise ConfigError(f"{path}: expected a string, got {item!r}")
        if spec.choices and item not in spec.choices:
            raise ConfigError(f"{path}: must be one of {list(spec.choices)}, got {item!r}")
        if spec.minimum is not None and item < spec.minimum:
            raise ConfigError(f"{path}: must be >= {spec.minimum}, got {item!r}")
    return value


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML mappings to ROS 2's dotted parameter names."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        if not isinstance(key, str):
            raise ConfigError(f"{prefix}{key!r}: parameter names must be strings")
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def validate_section(section: str, values: dict[str, Any], schema: dict[str, Spec]) -> dict[str, Any]:
    """Check one node's flattened parameters against its schema and fill defaults."""
    for name in values:
        if name not in schema:
            raise ConfigError(f"{section}.{name}: unknown parameter (known: {', '.join(sorted(schema))})")
    result = {}
    for name, spec in schema.items():
        path = f"{section}.{name}"
        if name in values:
            result[name] = _check(path, spec, values[name])
        elif spec.required:
            raise ConfigError(f"{path}: required parameter is missing")
        else:
            result[name] = spec.default
    return result


def read_yaml_document(path: str | Path, kind: str) -> Any:
    """The YAML document in ``path``; a missing file or bad YAML is a ConfigError naming the ``kind`` of file."""
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {kind}") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None


def read_parameter_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter file: {node: {ros__parameters: {...}}} -> {node: {dotted: value}}."""
    path = Path(path)
    document = read_yaml_document(path, "parameter file")
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: expected a mapping of node names to ros__parameters")
    sections = {}
    for node, body in document.items():
        if (
            not isinstance(body, dict)
            or set(body) != {"ros__parameters"}
            or not isinstance(body["ros__parameters"], dict)
        ):
            raise ConfigError(f"{path}: {node}: expected exactly one key 'ros__parameters' holding a mapping")
        sections[str(node)] = flatten(body["ros__parameters"])
    return sections
