"""Record every topic of the ROS graph into one crash-safe MCAP file, like ``ros2 bag record -a``.

Parameters: ``output`` (path of the .mcap, required; its folder must exist; an existing
file is replaced only with ``overwrite:=true``), ``chunk_seconds`` and ``chunk_bytes``
(when a chunk is written: a crash loses at most about ``chunk_seconds`` of data),
``discovery_period`` (how often the graph is searched for new topics) and ``exclude``
(topic names not to record). Hidden topics (a name part starting with ``_``) are skipped,
as ``ros2 bag record -a`` does.

Self-describing bags: every node the recorder discovers (and the recorder itself) is asked
for all its parameters through its parameter services, as ``ros2 param dump`` does, and the
answer is written at once as a ``ros2_parameters`` Metadata record (``bag_parameters``). A
node that offers no parameter services within ``parameter_timeout`` is named in a warning.
Changes made while the run goes on are on ``/parameter_events``, recorded like any topic.

Each topic with publishers and exactly one type gets a raw subscription whose QoS is adapted
to its publishers (reliable only if all are, transient_local only if all are; keep_last
10000, see SUBSCRIPTION_DEPTH), a ``ros2msg`` schema with the full
message definition and a ``cdr`` channel whose ``offered_qos_profiles`` metadata holds the
publishers' QoS in rosbag2's (Jazzy, metadata version 9) YAML form. A message's log and
publish time are this node's clock at reception. In sim time (``use_sim_time:=true``) that is
the newest /clock message this recorder has recorded, so that the log times follow the order in
which the messages came: rclpy's own sim clock keeps only the newest /clock (a depth-1 best-effort
subscription), and on a loaded machine it ran up to 60 ms ahead of the messages still queued for
the recorder, which then bunched and jumped in the bag (and a re-run fed those log times as its
clock saw stale states the controller never saw). A message that comes before the first recorded
/clock is held (at most ``chunk_seconds``) and logged at the smaller of rclpy's sim clock and that
first /clock: at start-up rclpy's clock can already be ahead of it, and a bag's log times never go
back.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.client import Client
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.topic_endpoint_info import TopicEndpointInfo

from adaptive_force_control.configuration.parameters import ConfigError, Spec, validate_section
from adaptive_force_control_ros.bags.bag_parameters import PARAMETERS_RECORD, parameters_metadata
from adaptive_force_control_ros.bags.cdr_messages import CdrError
from adaptive_force_control_ros.bags.cdr_messages import clock_ns as clock_message_ns
from adaptive_force_control_ros.bags.mcap_checkpoint_writer import DEFAULT_CHUNK_BYTES, CheckpointingMcapWriter
from adaptive_force_control_ros.bags.message_definitions import MessageDefinitionNotFound, full_message_definition
from adaptive_force_control_ros.interface import topic_names
from adaptive_force_control_ros.nodes.node_runtime import clock_ns, run_node
from adaptive_force_control_ros.nodes.ros_parameters import declare

NODE_NAME = "recorder"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
#: messages a topic's subscription holds while the callbacks catch up: the callback takes the bytes
#: and stores them (a few µs), but a replay at 10x real time sends ~2000 messages/s per topic and on a
#: busy 2-core machine the recorder fell more than 1000 behind (a replay at 13.6x lost 40 % of them
#: with 1000, none with 10000: benchmarks/bench_bag_tools.py)
SUBSCRIPTION_DEPTH = 10000
FLUSH_CHECKS_PER_CHUNK = 4

PARAMETERS: dict[str, Spec] = {
    "output": Spec("str", "", doc="path of the .mcap file to write (its folder must exist)"),
    "overwrite": Spec("bool", False, doc="replace an existing output file"),
    "chunk_seconds": Spec("float", 0.5, minimum=0.01, doc="write the open chunk after this many seconds (wall clock)"),
    "chunk_bytes": Spec("int", DEFAULT_CHUNK_BYTES, minimum=1024, doc="write the open chunk beyond this size"),
    "discovery_period": Spec("float", 0.2, minimum=0.01, doc="seconds between searches for new topics"),
    "exclude": Spec("str[]", [], doc="topic names not to record"),
    "parameter_timeout": Spec(
        "float", 10.0, minimum=0.1, doc="wall seconds a discovered node has to offer its parameter services"
    ),
}


@dataclass
class RecordedTopic:
    """One topic being recorded: its type, MCAP channel and raw subscription."""

    name: str
    type_name: str
    channel_id: int
    subscription: Subscription


@dataclass
class ParameterQuery:
    """Asking one node for its parameters: list them, then get their values."""

    node: str
    list_client: Client
    get_client: Client
    asked_at: float
    in_flight: bool = False


def _duration_yaml(duration: Duration) -> dict[str, int]:
    """A duration as rosbag2 writes it (rmw_time_t: sec, nsec; infinite is 9223372036 s 854775807 ns)."""
    sec, nsec = divmod(duration.nanoseconds, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def offered_qos_profiles_yaml(profiles: Sequence[QoSProfile]) -> str:
    """The publishers' QoS as rosbag2 Jazzy stores it in ``offered_qos_profiles``: a YAML list of profiles.

    Same keys, order and policy names (``keep_last``, ``reliable``, ``transient_local``,
    ``automatic``, ``unknown``...) as rosbag2_storage's QoS encoder for metadata version 9.
    """
    entries: list[dict[str, Any]] = [
        {
            "history": profile.history.short_key,
            "depth": profile.depth,
            "reliability": profile.reliability.short_key,
            "durability": profile.durability.short_key,
            "deadline": _duration_yaml(profile.deadline),
            "lifespan": _duration_yaml(profile.lifespan),
            "liveliness": profile.liveliness.short_key,
            "liveliness_lease_duration": _duration_yaml(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
        }
        for profile in profiles
    ]
    return yaml.safe_dump(entries, sort_keys=False, default_flow_style=False).rstrip("\n") if entries else ""


def adapted_qos(profiles: Sequence[QoSProfile]) -> QoSProfile:
    """A subscription QoS every publisher matches: reliable / transient_local only if all publishers are."""
    reliable = all(profile.reliability == QoSReliabilityPolicy.RELIABLE for profile in profiles)
    transient_local = all(profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for profile in profiles)
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if transient_local else QoSDurabilityPolicy.VOLATILE,
    )


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type``."""
    package, interface, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{interface}"), name)


def is_hidden(topic: str) -> bool:
    """True for topics ``ros2 bag record -a`` leaves out (a name part starting with ``_``)."""
    return any(part.startswith("_") for part in topic.split("/"))


class RecorderNode(Node):
    """Subscribes to every topic (also those that appear later) and writes them to one MCAP file."""

    #: on SIGINT it takes what was sent before for node_runtime.DRAIN_SECONDS more (nothing lost)
    drained_on_stop = True

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        params = validate_section(NODE_NAME, declare(self, NODE_NAME, PARAMETERS), PARAMETERS)
        output = self._checked_output(params["output"], params["overwrite"])
        self._exclude = set(params["exclude"])
        self._topics: dict[str, RecordedTopic] = {}
        self._ignored: set[str] = set()
        self._schema_ids: dict[str, int] = {}
        self._parameter_timeout = params["parameter_timeout"]
        self._queries: dict[str, ParameterQuery] = {}
        self._asked: set[str] = {self.get_fully_qualified_name()}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._recorded_clock_ns: int | None = None
        #: in sim time, before the first recorded /clock: (channel, rclpy's sim clock, bytes), and since when
        self._held: list[tuple[int, int, bytes]] = []
        self._held_since = 0.0
        self._hold_seconds = params["chunk_seconds"]
        self._closed = False
        try:
            self._writer = CheckpointingMcapWriter(
                output,
                library=f"adaptive_force_control_ros {NODE_NAME}",
                chunk_bytes=params["chunk_bytes"],
                chunk_seconds=params["chunk_seconds"],
                overwrite=params["overwrite"],
            )
        except FileExistsError:
            raise ConfigError(f"{NODE_NAME}.output: {output} exists; pass overwrite:=true to replace it") from None
        self._write_parameters(self.get_fully_qualified_name(), self._own_parameters())
        self.create_timer(params["discovery_period"], self._discover, clock=self._steady)
        self.create_timer(params["chunk_seconds"] / FLUSH_CHECKS_PER_CHUNK, self._flush_if_due, clock=self._steady)
        self.get_logger().info(f"writing {output}")

    @staticmethod
    def _checked_output(output: str, overwrite: bool) -> Path:
        """The output path, or ConfigError naming ``output`` if it is empty, has no folder, or exists."""
        if not output:
            raise ConfigError(
                f"{NODE_NAME}.output: required: the path of the .mcap file to write (-p output:=run.mcap)"
            )
        path = Path(output).expanduser()
        if not path.parent.is_dir():
            raise ConfigError(f"{NODE_NAME}.output: folder {path.parent} does not exist")
        if path.exists() and not overwrite:
            raise ConfigError(f"{NODE_NAME}.output: {path} exists; pass overwrite:=true to replace it")
        return path

    def _discover(self) -> None:
        """Subscribe to every new topic that has publishers and one type; ask every new node its parameters."""
        self._discover_nodes()
        for topic, type_names in self.get_topic_names_and_types():
            if topic in self._topics or topic in self._ignored:
                continue
            if topic in self._exclude or is_hidden(topic):
                self._ignored.add(topic)
            elif len(type_names) != 1:
                self.get_logger().warning(f"not recording {topic}: it has several types {type_names}")
                self._ignored.add(topic)
            else:
                publishers = self.get_publishers_info_by_topic(topic)
                if publishers:
                    self._subscribe(topic, type_names[0], publishers)

    def _subscribe(self, topic: str, type_name: str, publishers: list[TopicEndpointInfo]) -> None:
        """Register the topic's schema and channel and create its raw subscription."""
        try:
            msg_type = message_class(type_name)
            if type_name not in self._schema_ids:
                definition = full_message_definition(type_name).encode()
                self._schema_ids[type_name] = self._writer.register_schema(type_name, "ros2msg", definition)
        except (ImportError, AttributeError, ValueError, MessageDefinitionNotFound) as error:
            self.get_logger().warning(f"not recording {topic} [{type_name}]: {error}")
            self._ignored.add(topic)
            return
        offered = [publisher.qos_profile for publisher in publishers]
        qos = adapted_qos(offered)
        self._warn_about_mixed_offers(topic, offered, qos)
        metadata = {
            "offered_qos_profiles": offered_qos_profiles_yaml(offered),
            "topic_type_hash": str(publishers[0].topic_type_hash),
        }
        channel_id = self._writer.register_channel(topic, "cdr", self._schema_ids[type_name], metadata)
        record = (
            self._record_clock
            if self._sim_time and (topic, type_name) == (topic_names.CLOCK_TOPIC, CLOCK_TYPE)
            else self._record
        )
        subscription = self.create_subscription(msg_type, topic, partial(record, channel_id), qos, raw=True)
        self._topics[topic] = RecordedTopic(topic, type_name, channel_id, subscription)
        self.get_logger().info(
            f"recording {topic} [{type_name}] ({qos.reliability.short_key}, {qos.durability.short_key})"
        )

    def _warn_about_mixed_offers(self, topic: str, offered: list[QoSProfile], qos: QoSProfile) -> None:
        """Warn, as rosbag2 does, when only some publishers are reliable or transient_local."""
        if qos.reliability != QoSReliabilityPolicy.RELIABLE and any(
            profile.reliability == QoSReliabilityPolicy.RELIABLE for profile in offered
        ):
            self.get_logger().warning(f"{topic}: not all publishers are reliable; subscribing best effort")
        if qos.durability != QoSDurabilityPolicy.TRANSIENT_LOCAL and any(
            profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for profile in offered
        ):
            self.get_logger().warning(f"{topic}: not all publishers are transient_local; latched messages are missed")

    # ------------------------------------------------------------------ parameters
    def _own_parameters(self) -> dict[str, Any]:
        return {
            name: parameter_value_to_python(parameter.get_parameter_value())
            for name, parameter in self._parameters.items()
        }

    def _write_parameters(self, node: str, parameters: dict[str, Any]) -> None:
        self._writer.add_metadata(PARAMETERS_RECORD, parameters_metadata(node, parameters))
        self.get_logger().info(f"recorded the {len(parameters)} parameters of {node}")

    def _discover_nodes(self) -> None:
        """Start a query for each new node; send the pending ones whose services are up; give up on the late."""
        now = self._steady.now().nanoseconds * 1e-9
        for name, namespace in self.get_node_names_and_namespaces():
            node = f"{namespace.rstrip('/')}/{name}"
            if node in self._asked or is_hidden(node):
                continue
            self._asked.add(node)
            self._queries[node] = ParameterQuery(
                node,
                self.create_client(ListParameters, f"{node}/list_parameters"),
                self.create_client(GetParameters, f"{node}/get_parameters"),
                now,
            )
        for query in list(self._queries.values()):
            if query.in_flight:
                continue
            if query.list_client.service_is_ready() and query.get_client.service_is_ready():
                query.in_flight = True
                request = ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE)
                future = query.list_client.call_async(request)
                future.add_done_callback(partial(self._on_parameter_names, query))
            elif now - query.asked_at > self._parameter_timeout:
                self.get_logger().warning(
                    f"no parameters recorded for {query.node}: it offered no parameter services within "
                    f"{self._parameter_timeout:g} s"
                )
                self._end_query(query)

    def _on_parameter_names(self, query: ParameterQuery, future: Future) -> None:
        names = list(future.result().result.names)
        request = GetParameters.Request(names=names)
        query.get_client.call_async(request).add_done_callback(partial(self._on_parameter_values, query, names))

    def _on_parameter_values(self, query: ParameterQuery, names: list[str], future: Future) -> None:
        values = [parameter_value_to_python(value) for value in future.result().values]
        if not self._closed:
            self._write_parameters(query.node, dict(zip(names, values, strict=True)))
        self._end_query(query)

    def _end_query(self, query: ParameterQuery) -> None:
        self.destroy_client(query.list_client)
        self.destroy_client(query.get_client)
        self._queries.pop(query.node, None)

    def _record(self, channel_id: int, data: bytes) -> None:
        """Store one serialized message, stamped with this node's clock (in sim time the newest recorded
        /clock; before the first one it is held, see the module docstring)."""
        now = self._recorded_clock_ns
        if now is not None:
            self._writer.add_message(channel_id, now, data)
        elif self._sim_time:
            if not self._held:
                self._held_since = self._steady.now().nanoseconds * 1e-9
            self._held.append((channel_id, clock_ns(self.get_clock()), data))
        else:
            self._writer.add_message(channel_id, clock_ns(self.get_clock()), data)

    def _record_clock(self, channel_id: int, data: bytes) -> None:
        """Store a /clock message in sim time: the time it carries is the log time from then on."""
        try:
            clock = clock_message_ns(data)
        except CdrError as error:
            self.get_logger().warning(f"{topic_names.CLOCK_TOPIC}: {error}; the log time stays at the last good one")
            self._record(channel_id, data)
            return
        if self._recorded_clock_ns is None:
            self._write_held(clock)
        self._recorded_clock_ns = clock
        self._writer.add_message(channel_id, clock, data)

    def _write_held(self, ceiling: int | None = None) -> None:
        """The messages held before the first recorded /clock, logged at rclpy's sim clock (at most ``ceiling``)."""
        for channel_id, log_time, data in self._held:
            self._writer.add_message(channel_id, log_time if ceiling is None else min(log_time, ceiling), data)
        self._held.clear()

    def _flush_if_due(self) -> None:
        """Write what has been held for chunk_seconds with no /clock recorded, then the chunk when it is due."""
        if self._held and self._steady.now().nanoseconds * 1e-9 - self._held_since >= self._hold_seconds:
            self._write_held()
        self._writer.flush_if_due()

    def close(self) -> None:
        """Write the open chunk, finish the file and log the per-topic message counts (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._write_held()
        self._writer.close()
        counts = self._writer.message_counts
        summary = ", ".join(f"{topic}: {counts[recorded.channel_id]}" for topic, recorded in self._topics.items())
        self.get_logger().info(
            f"wrote {sum(counts.values())} messages to {self._writer.path} ({summary or 'no topics'})"
        )


def main() -> None:
    """Entry point ``recorder``."""
    sys.exit(run_node(RecorderNode))


if __name__ == "__main__":
    main()
