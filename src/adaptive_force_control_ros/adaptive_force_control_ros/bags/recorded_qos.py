"""The QoS a bag records for its publishers, and the QoS a player offers from it (no ROS import).

rosbag2 stores the publishers' QoS of a topic as ``offered_qos_profiles``: in the MCAP
channel metadata a YAML text, in a rosbag2 directory's ``metadata.yaml`` (version 9) a YAML
list, in older metadata a YAML text with the policies as rmw enum integers. All three are
read here into :class:`RecordedQos`.

:func:`playback_qos` follows rosbag2_transport's player (``adapt_offer_to_recorded_offers``,
Jazzy): if every recorded publisher offered the same compatibility policies (reliability,
durability, deadline, liveliness and its lease) the player offers that profile, otherwise
(and without any recorded profile) rosbag2's default offer, reliable and volatile. History
is always keep_last; the depth is this player's choice (:data:`PLAYBACK_DEPTH`, see there).
Policies a publisher cannot be created with (``unknown``) become the default offer's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import yaml

#: rmw_time_t of an infinite duration as rosbag2 writes it (9223372036 s 854775807 ns)
INFINITE_NS = 2**63 - 1
#: what Foxy-era middlewares reported as infinite; rosbag2 reads them as infinite
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), divmod(INFINITE_NS, 1_000_000_000)}
#: keep_last depth of the player's publishers. rosbag2 uses 10; a replay faster than real time
#: into a reliable reader (a recorder) needs room for the messages not yet acknowledged, so
#: topics get at least 1000 (the recorder's subscription depth). A transient_local topic whose
#: bag knows its depth keeps it: it is how many messages a late subscriber receives. (Fast DDS
#: reports no depth of remote publishers, so bags recorded from its graphs say 0, unknown.)
PLAYBACK_DEPTH = 1000
#: PyYAML's safe loader in C (libyaml; a tenth of the pure-Python one's time), where the wheel has it
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# rmw enum values of metadata versions < 9
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
_LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}
_POLICIES = {"history": _HISTORY, "reliability": _RELIABILITY, "durability": _DURABILITY, "liveliness": _LIVELINESS}
_DURATIONS = {
    "deadline": "deadline_ns",
    "lifespan": "lifespan_ns",
    "liveliness_lease_duration": "liveliness_lease_duration_ns",
}


class QosError(ValueError):
    """A QoS profile in a bag or an overrides file is malformed; the message says where."""


@dataclass(frozen=True)
class RecordedQos:
    """One QoS profile: policies by rosbag2's short names, durations in ns (0: unspecified)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "system_default"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def compatibility(self) -> tuple[str, str, int, str, int]:
        """The policies that decide which subscribers match (what rosbag2 compares)."""
        return (self.reliability, self.durability, self.deadline_ns, self.liveliness, self.liveliness_lease_duration_ns)

    def describe(self) -> str:
        return f"{self.reliability}, {self.durability}, {self.history} {self.depth}"


#: rosbag2's default publisher offer (Rosbag2QoS{}: rmw_qos_profile_default)
DEFAULT_OFFER = RecordedQos()


def _policy(key: str, value: Any, where: str) -> str:
    names = _POLICIES[key]
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise QosError(f"{where}: {key} must be a policy name or number, got {value!r}")
    if isinstance(value, int):
        if value not in names:
            raise QosError(f"{where}: {key} {value} is not an rmw {key} policy")
        return names[value]
    name = value.lower()
    if name not in names.values():
        raise QosError(f"{where}: {key} must be one of {sorted(names.values())}, got {value!r}")
    return name


def _duration_ns(key: str, value: Any, where: str) -> int:
    if not isinstance(value, Mapping) or not {"sec", "nsec"} <= value.keys():
        raise QosError(f"{where}: {key} must be a mapping with sec and nsec, got {value!r}")
    sec, nsec = value["sec"], value["nsec"]
    if not all(isinstance(part, int) and not isinstance(part, bool) and part >= 0 for part in (sec, nsec)):
        raise QosError(f"{where}: {key} needs non-negative integer sec and nsec, got {value!r}")
    if (sec, nsec) in _FOXY_INFINITE:
        return INFINITE_NS
    return min(sec * 1_000_000_000 + nsec, INFINITE_NS)


def qos_from_mapping(entry: Any, where: str, base: RecordedQos = DEFAULT_OFFER) -> RecordedQos:
    """``base`` with the policies ``entry`` gives (rosbag2's keys); QosError naming ``where`` if malformed."""
    if not isinstance(entry, Mapping):
        raise QosError(f"{where}: a QoS profile must be a mapping, got {entry!r}")
    changes: dict[str, Any] = {}
    for key, value in entry.items():
        if key in _POLICIES:
            changes[key] = _policy(key, value, where)
        elif key in _DURATIONS:
            changes[_DURATIONS[key]] = _duration_ns(key, value, where)
        elif key == "depth":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise QosError(f"{where}: depth must be a non-negative integer, got {value!r}")
            changes["depth"] = value
        elif key == "avoid_ros_namespace_conventions":
            if not isinstance(value, bool):
                raise QosError(f"{where}: avoid_ros_namespace_conventions must be true or false, got {value!r}")
            changes[key] = value
        else:
            known = sorted([*_POLICIES, *_DURATIONS, "depth", "avoid_ros_namespace_conventions"])
            raise QosError(f"{where}: unknown QoS key {key!r} (known: {', '.join(known)})")
    return replace(base, **changes)


def load_yaml(text: str | bytes) -> Any:
    """``yaml.safe_load`` of the bag's metadata texts, with libyaml's parser."""
    return yaml.load(text, Loader=_SAFE_LOADER)


def parse_offered_qos_profiles(value: Any, where: str) -> list[RecordedQos]:
    """The profiles of an ``offered_qos_profiles`` entry: YAML text, a list of mappings, or empty."""
    if value is None or value == "":
        return []
    if isinstance(value, bytes | str):
        try:
            value = load_yaml(value)
        except yaml.YAMLError as error:
            raise QosError(f"{where}: offered_qos_profiles is not YAML: {error}") from None
        if value is None:
            return []
    if not isinstance(value, list):
        raise QosError(f"{where}: offered_qos_profiles must be a list of profiles, got {type(value).__name__}")
    return [qos_from_mapping(entry, f"{where}, profile {index + 1}") for index, entry in enumerate(value)]


def playback_qos(offered: list[RecordedQos]) -> tuple[RecordedQos, bool]:
    """The profile to publish a topic with, and whether the recorded publishers disagreed.

    rosbag2's rule: the recorded profile when all publishers agree on reliability,
    durability, deadline and liveliness, else (and without profiles) the default offer.
    """
    mixed = len({profile.compatibility() for profile in offered}) > 1
    chosen = DEFAULT_OFFER if mixed or not offered else offered[0]
    latched_depth_known = chosen.durability == "transient_local" and chosen.depth > 0
    depth = chosen.depth if latched_depth_known else max(chosen.depth, PLAYBACK_DEPTH)
    known = {
        policy: getattr(chosen, policy) if getattr(chosen, policy) != "unknown" else getattr(DEFAULT_OFFER, policy)
        for policy in ("reliability", "durability", "liveliness")
    }
    return replace(chosen, history="keep_last", depth=depth, **known), mixed


def load_qos_overrides(path: str) -> dict[str, Mapping[str, Any]]:
    """``--qos-profile-overrides-path``: topic -> the policies to override (rosbag2's YAML keys)."""
    try:
        with open(path, encoding="utf-8") as stream:
            content = yaml.safe_load(stream)
    except OSError as error:
        raise QosError(f"{path}: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise QosError(f"{path}: not YAML: {error}") from None
    if not isinstance(content, dict) or not all(isinstance(topic, str) for topic in content):
        raise QosError(f"{path}: expected a mapping of topic names to QoS profiles")
    for topic, entry in content.items():
        qos_from_mapping(entry, f"{path}: {topic}")
    return content
