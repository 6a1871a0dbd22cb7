"""Full ROS 2 message definitions in the ``ros2msg`` form rosbag2 stores in MCAP schemas.

The text is the type's ``.msg`` file, then for every message type it depends on
(recursively, each once, in order of first use) a newline, a line of 80 ``=``, a line
``MSG: pkg/Type`` and that type's ``.msg`` file, as rosbag2's MCAP storage plugin writes
it. Readers (rosbags, mcap-ros2-support, Foxglove) decode messages from this text alone.

The ``.msg`` files are looked up as ``<prefix>/share/<pkg>/msg/<Type>.msg`` for every
prefix of ``AMENT_PREFIX_PATH``. No ROS runtime is needed.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

DEFINITION_SEPARATOR = "=" * 80

PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)

_TYPE_NAME = re.compile(r"^(?P<package>[A-Za-z][A-Za-z0-9_]*)/(?:msg/)?(?P<name>[A-Za-z][A-Za-z0-9_]*)$")
_ARRAY_SUFFIX = re.compile(r"\[[^\]]*\]$")
_STRING_BOUND = re.compile(r"<=\d+$")


class MessageDefinitionNotFound(LookupError):  # noqa: N818 - reads better at the raise site than ...Error
    """No ``.msg`` file for a type under any prefix; the message names the type and the paths tried."""


def _split_type_name(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type)."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f"{type_name!r} is not a message type name of the form pkg/msg/Type or pkg/Type")
    return match["package"], match["name"]


def ament_prefixes() -> list[str]:
    """The prefixes of ``AMENT_PREFIX_PATH``, in order; empty if it is unset."""
    return [prefix for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if prefix]


def find_msg_file(type_name: str, prefixes: Sequence[str] | None = None) -> Path:
    """Path of the ``.msg`` file of ``type_name`` (first prefix that has it)."""
    package, name = _split_type_name(type_name)
    search_prefixes = ament_prefixes() if prefixes is None else list(prefixes)
    candidates = [Path(prefix) / "share" / package / "msg" / f"{name}.msg" for prefix in search_prefixes]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    looked_at = ", ".join(str(candidate) for candidate in candidates) or "nowhere: AMENT_PREFIX_PATH is empty or unset"
    raise MessageDefinitionNotFound(f"no .msg definition of {package}/{name}; looked at {looked_at}")


def field_dependencies(msg_text: str, package: str) -> list[str]:
    """Message types (``pkg/Type``) used by the fields of one ``.msg`` text, in order, without repeats."""
    dependencies: list[str] = []
    for line in msg_text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if not tokens:
            continue
        field_type = _STRING_BOUND.sub("", _ARRAY_SUFFIX.sub("", tokens[0]))
        if field_type in PRIMITIVE_TYPES:
            continue
        if "/" in field_type:
            dependency = "/".join(_split_type_name(field_type))
        elif field_type == "Header":
            dependency = "std_msgs/Header"
        else:
            dependency = f"{package}/{field_type}"
        if dependency not in dependencies:
            dependencies.append(dependency)
    return dependencies


def full_message_definition(type_name: str, prefixes: Sequence[str] | None = None) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``) with all dependencies.

    Raises MessageDefinitionNotFound (naming the type and the files tried) if a definition is missing.
    """
    root_package, root_name = _split_type_name(type_name)
    root = f"{root_package}/{root_name}"
    included = {root}
    parts: list[str] = []

    def append(current: str) -> None:
        try:
            text = find_msg_file(current, prefixes).read_text(encoding="utf-8")
        except MessageDefinitionNotFound as missing:
            if current == root:
                raise
            raise MessageDefinitionNotFound(f"{missing} (a dependency of {root})") from None
        parts.append(text)
        for dependency in field_dependencies(text, current.split("/", 1)[0]):
            if dependency not in included:
                included.add(dependency)
                parts.append(f"\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n")
                append(dependency)

    append(root)
    return "".join(parts)
