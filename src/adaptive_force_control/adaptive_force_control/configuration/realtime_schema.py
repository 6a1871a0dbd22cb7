"""The controller node's real-time process options (``realtime.*``): all off by default, fixed while it runs.

What each does, and which limit of the OS it needs, is in docs/realtime.md.
"""

from __future__ import annotations

from typing import Any

from adaptive_force_control.configuration.parameters import ConfigError, Spec

#: the highest SCHED_FIFO priority Linux has
MAX_FIFO_PRIORITY = 99

REALTIME_SCHEMA: dict[str, Spec] = {
    "realtime.priority": Spec(
        "int", 0, minimum=0, doc="ROS: 1-99: every thread of the process at SCHED_FIFO at this priority; 0: off"
    ),
    "realtime.cpus": Spec("str", "", doc="ROS: CPU affinity of the process, e.g. '1' or '0,2-3'; empty: off"),
    "realtime.lock_memory": Spec("bool", False, doc="ROS: mlockall(MCL_CURRENT | MCL_FUTURE): no page faults"),
    "realtime.idle_gc": Spec(
        "bool", False, doc="ROS: the garbage collector frozen after start-up and disabled; collected between samples"
    ),
    "realtime.loop_thread": Spec(
        "bool", False, doc="ROS: the loop's subscriptions and timers on an executor in a thread of their own"
    ),
}


def parse_cpu_list(text: str) -> tuple[int, ...]:
    """'0,2-3' -> (0, 2, 3); '' -> () (no affinity). A malformed list is a ConfigError."""
    cpus: set[int] = set()
    for part in filter(None, (p.strip() for p in text.split(","))):
        low, _, high = part.partition("-")
        try:
            first, last = int(low), int(high or low)
        except ValueError:
            raise ConfigError(f"realtime.cpus: expected CPU numbers like '1' or '0,2-3', got {text!r}") from None
        if first < 0 or last < first:
            raise ConfigError(f"realtime.cpus: {part!r} is not a CPU number or an increasing range, in {text!r}")
        cpus.update(range(first, last + 1))
    return tuple(sorted(cpus))


def check_fifo_priority(node: str, params: dict[str, Any], key: str) -> None:
    """``params[key]`` within SCHED_FIFO's range (0: off)."""
    if params[key] > MAX_FIFO_PRIORITY:
        raise ConfigError(f"{node}.{key}: SCHED_FIFO priorities are 1-{MAX_FIFO_PRIORITY} (0: off), got {params[key]}")


def check_realtime(node: str, params: dict[str, Any]) -> None:
    """The priority within SCHED_FIFO's range, the CPU list well formed."""
    check_fifo_priority(node, params, "realtime.priority")
    try:
        parse_cpu_list(params["realtime.cpus"])
    except ConfigError as error:
        raise ConfigError(f"{node}.{error}") from None
