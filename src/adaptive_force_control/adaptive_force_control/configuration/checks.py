"""Checks shared by the nodes' schemas: list lengths, and the box an estimate is projected onto."""

from __future__ import annotations

import math
from typing import Any

from adaptive_force_control.configuration.parameters import ConfigError


def check_lengths(section: str, params: dict[str, Any], expected: dict[str, int]) -> None:
    """Each named list has the expected number of values."""
    for name, length in expected.items():
        if len(params[name]) != length:
            raise ConfigError(f"{section}.{name}: expected {length} values, got {len(params[name])}")


def check_bounds(node: str, params: dict[str, Any], quantity: str, initial: str) -> None:
    """The box of one estimate: no NaN, lower <= upper, the initial estimate inside it."""
    lower_name, upper_name = f"{quantity}_lower_bound", f"{quantity}_upper_bound"
    lower, upper = params[lower_name], params[upper_name]
    for name, values in ((lower_name, lower), (upper_name, upper)):
        if any(math.isnan(value) for value in values):
            raise ConfigError(f"{node}.{name}: a bound cannot be NaN (write -.inf or .inf for none), got {values}")
    for i, (low, high, start) in enumerate(zip(lower, upper, params[initial], strict=True)):
        if low > high:
            raise ConfigError(f"{node}.{lower_name}: entry {i} ({low!r}) is above {upper_name} ({high!r})")
        if not low <= start <= high:
            raise ConfigError(
                f"{node}.{initial}: entry {i} ({start!r}) lies outside [{lower_name}, {upper_name}] = "
                f"[{low!r}, {high!r}]: the projection needs the initial estimate inside its bounds"
            )
