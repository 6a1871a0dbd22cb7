"""Play a bag into the ROS graph, as ``ros2 bag play`` does (a PyPI install of ROS 2 has none).

    ros2 run adaptive_force_control_ros player BAG [options] [--ros-args ...]
    python -m adaptive_force_control_ros.player_node BAG [options]

BAG is an .mcap file or a rosbag2 directory (see ``bag_reading``). Each played topic gets a
publisher of its recorded type with the QoS rosbag2's player would offer (``recorded_qos``),
and its recorded bytes are published as they are. Messages are paced on the steady clock
(``playback_timing``) at ``--rate``; by default the player publishes /clock from the log
times. With ``--answer-topic`` it plays in lockstep: each trigger message (``--trigger-topic``)
waits for one message on the answer topic before the next trigger goes out. Services
``~/pause``, ``~/resume``, ``~/toggle_paused`` (std_srvs/Trigger) and ``~/set_paused``
(std_srvs/SetBool). ``--help`` lists every option.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidTopicNameException
from rclpy.publisher import Publisher
from rclpy.qos import (
    InvalidQoSProfileException,
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSLivelinessPolicy,
    QoSProfile,
    QoSReliabilityPolicy,
)
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMessage
from std_srvs.srv import SetBool, Trigger

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control_ros.bag_reading import Bag, BagError, BagMessage, open_bag
from adaptive_force_control_ros.interface import CLOCK_TOPIC, clock_message
from adaptive_force_control_ros.node_runtime import StoppableNode, run_node
from adaptive_force_control_ros.playback_timing import (
    ClockTick,
    LatenessStats,
    PlaybackClock,
    PlaybackEvent,
    event_time_ns,
    with_clock_ticks,
)
from adaptive_force_control_ros.recorded_qos import (
    PLAYBACK_DEPTH,
    QosError,
    RecordedQos,
    load_qos_overrides,
    playback_qos,
    qos_from_mapping,
)
from adaptive_force_control_ros.recorder_node import adapted_qos, message_class

NODE_NAME = "player"
DEFAULT_CLOCK_HZ = 100.0
WAIT_CHECK_PERIOD = 0.05
PROGRESS_PERIOD = 1.0
#: wall seconds of publishing in one callback before services, answers and SIGINT get a turn
PUBLISH_SLICE = 0.01
#: the player's own /clock: reliable, so that a recorder keeps every tick (rclpy's best-effort
#: time-source subscriptions match it too)
CLOCK_QOS = RecordedQos(depth=PLAYBACK_DEPTH)


# Options ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlayOptions:
    """The player's command line."""

    bag: str
    rate: float = 1.0
    start_offset: float = 0.0
    playback_duration: float | None = None
    topics: tuple[str, ...] = ()
    exclude_topics: tuple[str, ...] = ()
    remap: dict[str, str] = field(default_factory=dict)
    loop: bool = False
    start_paused: bool = False
    clock_hz: float | None = DEFAULT_CLOCK_HZ
    wait_for_subscribers: int = 0
    wait_timeout: float = 30.0
    answer_topic: str | None = None
    trigger_topic: str = "/joint_states"
    answer_timeout: float = 2.0
    qos_profile_overrides_path: str | None = None

    @property
    def lockstep(self) -> bool:
        return self.answer_topic is not None


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _rate(text: str) -> float:
    value = _number(text)
    if value == 0 or value == math.inf:
        return math.inf
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0 (0 or inf: as fast as possible), got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _number(text)
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds or Hz, got {text!r}")
    return value


def _not_negative(text: str) -> float:
    value = _number(text)
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def _topic(text: str) -> str:
    if not text.startswith("/") or text.endswith("/") or any(character.isspace() for character in text):
        raise argparse.ArgumentTypeError(f"expected an absolute topic name such as /joint_states, got {text!r}")
    return text


def _remap_rule(text: str) -> tuple[str, str]:
    old, separator, new = text.partition(":=")
    if not separator:
        raise argparse.ArgumentTypeError(f"expected FROM:=TO, got {text!r}")
    return _topic(old), _topic(new)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="player",
        description="Play a bag (an .mcap file or a rosbag2 directory of MCAP files) into the ROS 2 graph, "
        "like `ros2 bag play`. Put BAG first: options that take lists stop at the next option.",
        epilog="QoS: each topic is offered the recorded publishers' profile where they all agree (rosbag2's "
        f"rule), else reliable and volatile; keep_last, depth >= {PLAYBACK_DEPTH} (transient_local: the "
        "recorded depth). Services: ~/pause, ~/resume, ~/toggle_paused (std_srvs/Trigger), ~/set_paused "
        "(std_srvs/SetBool). ROS arguments go after --ros-args. Exit status: 0 at the end of the bag or on "
        "SIGINT, 1 on a failure while playing (subscribers not found in time), 2 on a bad option or bag.",
    )
    parser.add_argument("bag", metavar="BAG", help="an .mcap file or a rosbag2 directory")
    parser.add_argument(
        "-r", "--rate", type=_rate, default=1.0, help="playback rate factor (default 1; 0 or inf: as fast as possible)"
    )
    parser.add_argument(
        "--start-offset", type=_not_negative, default=0.0, metavar="S", help="skip the first S seconds of the bag"
    )
    parser.add_argument(
        "--playback-duration", type=_positive, metavar="S", help="play S seconds of the bag (default: to the end)"
    )
    parser.add_argument("--topics", type=_topic, nargs="+", default=[], metavar="T", help="play only these topics")
    parser.add_argument(
        "--exclude-topics", type=_topic, nargs="+", default=[], metavar="T", help="do not play these topics"
    )
    parser.add_argument(
        "-m",
        "--remap",
        type=_remap_rule,
        nargs="+",
        action="extend",
        default=[],
        metavar="FROM:=TO",
        help="publish bag topic FROM as TO (repeatable)",
    )
    parser.add_argument("-l", "--loop", action="store_true", help="play again from the start at the end, until SIGINT")
    parser.add_argument(
        "-p", "--start-paused", action="store_true", help="start paused (call ~/resume or ~/toggle_paused)"
    )
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument(
        "--clock",
        type=_positive,
        nargs="?",
        const=DEFAULT_CLOCK_HZ,
        default=DEFAULT_CLOCK_HZ,
        metavar="HZ",
        help="publish /clock from the recorded log times: before each message whose time advanced, and HZ times a "
        f"second of bag time in gaps (default: on, {DEFAULT_CLOCK_HZ:g} Hz); a recorded /clock is then not played",
    )
    clock.add_argument(
        "--no-clock", action="store_true", help="publish no /clock of its own; a recorded /clock is played as a topic"
    )
    parser.add_argument(
        "--wait-for-subscribers",
        type=_count,
        default=0,
        metavar="N",
        help="before playing, wait until every played topic has N matched subscribers",
    )
    parser.add_argument(
        "--wait-timeout",
        type=_positive,
        default=30.0,
        metavar="S",
        help="give up (exit 1, naming the topics) after S seconds of waiting (default 30)",
    )
    parser.add_argument(
        "--answer-topic",
        type=_topic,
        metavar="TOPIC",
        help="lockstep: after each trigger message wait for one message on TOPIC (e.g. /effort_controller/commands) "
        "before the next trigger; no time-based pacing; TOPIC itself is not played",
    )
    parser.add_argument(
        "--trigger-topic",
        type=_topic,
        default="/joint_states",
        metavar="TOPIC",
        help="lockstep: the bag topic whose messages wait for an answer (default /joint_states)",
    )
    parser.add_argument(
        "--answer-timeout",
        type=_positive,
        default=2.0,
        metavar="S",
        help="lockstep: go on after S seconds without an answer; counted and logged (default 2)",
    )
    parser.add_argument(
        "--qos-profile-overrides-path",
        metavar="FILE",
        help="YAML mapping topic names to QoS policies (rosbag2's keys) that replace the offered ones",
    )
    return parser


def parse_options(args: list[str]) -> PlayOptions:
    """The options of the non-ROS arguments; exits 2 with argparse's message on a bad one."""
    parser = build_parser()
    parsed = parser.parse_args(args)
    remap = dict(parsed.remap)
    if len(remap) < len(parsed.remap):
        parser.error("argument --remap: a topic is remapped twice")
    if len(set(remap.values())) < len(remap):
        parser.error("argument --remap: two topics are remapped onto the same name")
    return PlayOptions(
        bag=parsed.bag,
        rate=parsed.rate,
        start_offset=parsed.start_offset,
        playback_duration=parsed.playback_duration,
        topics=tuple(parsed.topics),
        exclude_topics=tuple(parsed.exclude_topics),
        remap=remap,
        loop=parsed.loop,
        start_paused=parsed.start_paused,
        clock_hz=None if parsed.no_clock else parsed.clock,
        wait_for_subscribers=parsed.wait_for_subscribers,
        wait_timeout=parsed.wait_timeout,
        answer_topic=parsed.answer_topic,
        trigger_topic=parsed.trigger_topic,
        answer_timeout=parsed.answer_timeout,
        qos_profile_overrides_path=parsed.qos_profile_overrides_path,
    )


# What is played (no ROS) ----------------------------------------------------------------------


@dataclass(frozen=True)
class TopicPlan:
    """A bag topic to play: the name it is published as, its type and the QoS offered."""

    name: str
    output: str
    type_name: str
    qos: RecordedQos
    qos_note: str = ""


def plan_playback(bag: Bag, options: PlayOptions) -> tuple[list[TopicPlan], list[str]]:
    """The topics to play and notes on what is left out; BagError naming an unknown topic or option."""
    own_clock = options.clock_hz is not None
    known = set(bag.topics)
    for option, names in (
        ("--topics", options.topics),
        ("--exclude-topics", options.exclude_topics),
        ("--remap", [name for name in options.remap if not (own_clock and name == CLOCK_TOPIC)]),
    ):
        unknown = sorted(set(names) - known)
        if unknown:
            raise BagError(
                f"{option}: {bag.path} has no topic {', '.join(unknown)} (it has {', '.join(sorted(known))})"
            )
    overrides = load_qos_overrides(options.qos_profile_overrides_path) if options.qos_profile_overrides_path else {}
    notes = [f"QoS override for {topic} ignored: not in the bag" for topic in sorted(set(overrides) - known)]
    selected = [name for name in (options.topics or sorted(known)) if name not in options.exclude_topics]
    plans = []
    for name in selected:
        topic = bag.topics[name]
        if own_clock and name == CLOCK_TOPIC:
            notes.append(f"not playing the recorded {CLOCK_TOPIC}: the player publishes its own (--no-clock plays it)")
        elif name == options.answer_topic:
            notes.append(f"not playing the recorded {name}: it is the answer topic")
        elif topic.message_encoding != "cdr":
            notes.append(f"not playing {name}: its messages are {topic.message_encoding!r}, not cdr")
        elif not topic.type_name:
            notes.append(f"not playing {name}: the bag does not say its type")
        else:
            qos, mixed = playback_qos(topic.offered_qos)
            note = "its recorded publishers offered different QoS: default offer" if mixed else ""
            if name in overrides:
                where = f"{options.qos_profile_overrides_path}: {name}"
                qos, note = qos_from_mapping(overrides[name], where, base=qos), "overridden"
            plans.append(TopicPlan(name, options.remap.get(name, name), topic.type_name, qos, note))
    if options.lockstep and options.trigger_topic not in {plan.name for plan in plans}:
        raise BagError(f"--trigger-topic {options.trigger_topic} is not among the played topics")
    return plans, notes


# The node -----------------------------------------------------------------------------------


def rclpy_qos(qos: RecordedQos) -> QoSProfile:
    return QoSProfile(
        history=QoSHistoryPolicy.get_from_short_key(qos.history),
        depth=qos.depth,
        reliability=QoSReliabilityPolicy.get_from_short_key(qos.reliability),
        durability=QoSDurabilityPolicy.get_from_short_key(qos.durability),
        deadline=Duration(nanoseconds=qos.deadline_ns),
        lifespan=Duration(nanoseconds=qos.lifespan_ns),
        liveliness=QoSLivelinessPolicy.get_from_short_key(qos.liveliness),
        liveliness_lease_duration=Duration(nanoseconds=qos.liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


@dataclass
class PlayedTopic:
    plan: TopicPlan
    publisher: Publisher
    published: int = 0


class State(Enum):
    WAITING = "waiting for subscribers"
    PLAYING = "playing"
    DONE = "done"


class PlayerNode(StoppableNode):
    """Publishes a bag's messages at their recorded pace (or in lockstep with an answer topic)."""

    def __init__(self, bag: Bag, plans: list[TopicPlan], notes: list[str], options: PlayOptions):
        super().__init__(NODE_NAME)
        self._bag, self._options = bag, options
        log = self.get_logger()
        for text in [*bag.warnings, *notes]:
            log.warning(text)
        self._played = self._create_publishers(plans)
        self._first_ns, self._last_ns = bag.window(options.start_offset, options.playback_duration)
        self._total = bag.count_messages(list(self._played), self._first_ns, self._last_ns)
        if self._total == 0:
            raise ConfigError(
                f"nothing to play: no message of {', '.join(self._played)} in the selected "
                f"{(self._last_ns - self._first_ns) * 1e-9:.3f} s from {options.start_offset:g} s into the bag"
            )
        self._clock_publisher: Publisher | None = None
        if options.clock_hz is not None:
            clock_name = options.remap.get(CLOCK_TOPIC, CLOCK_TOPIC)
            self._clock_publisher = self.create_publisher(ClockMessage, clock_name, rclpy_qos(CLOCK_QOS))
            log.info(f"publishing {clock_name} from the log times ({options.clock_hz:g} Hz of bag time in gaps)")
        self._clock = PlaybackClock(math.inf if options.lockstep else options.rate, paused=options.start_paused)
        self._events: Iterator[PlaybackEvent] = self._pass_events()
        self._next: PlaybackEvent | None = None
        self._state = State.WAITING
        self._created_at = time.monotonic()
        self._started_at: float | None = None
        self._ended_at: float | None = None
        self._clock_ticks = 0
        self._failed = 0
        self._passes = 1
        self._span_done_ns = 0
        self._published_before_pass = 0
        self._last_event_ns = self._last_trigger_ns = self._first_ns
        self._lateness = LatenessStats()
        self._progress_mark = (0.0, 0.0)
        self._next_progress = 0.0
        # lockstep
        self._answer_subscription: Subscription | None = None
        self._answer_deadline: float | None = None
        self._triggers = self._answered = self._unanswered = self._unexpected_answers = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(WAIT_CHECK_PERIOD, self._step, clock=steady)
        self.create_timer(PROGRESS_PERIOD, self._log_progress, clock=steady)
        self.create_service(Trigger, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/resume", self._on_resume)
        self.create_service(Trigger, "~/toggle_paused", self._on_toggle)
        self.create_service(SetBool, "~/set_paused", self._on_set_paused)
        span = (self._last_ns - self._first_ns) * 1e-9
        if options.lockstep:
            pace = f"lockstep: each {options.trigger_topic} message waits for an answer on {options.answer_topic}"
        else:
            pace = "as fast as possible" if math.isinf(options.rate) else f"rate {options.rate:g}"
        log.info(
            f"playing {bag.path}: {self._total} messages on {len(self._played)} topics, {span:.3f} s of bag time "
            f"from {options.start_offset:g} s, {pace}{', looping' if options.loop else ''}"
        )

    def _create_publishers(self, plans: list[TopicPlan]) -> dict[str, PlayedTopic]:
        """A publisher per plan whose type is installed; ConfigError if none is."""
        played = {}
        for plan in plans:
            try:
                publisher = self.create_publisher(message_class(plan.type_name), plan.output, rclpy_qos(plan.qos))
            except (ImportError, AttributeError, ValueError) as error:
                self.get_logger().warning(f"not playing {plan.name}: type {plan.type_name} is not available ({error})")
                continue
            except (InvalidQoSProfileException, InvalidTopicNameException) as error:
                self.get_logger().warning(f"not playing {plan.name}: no publisher for it ({error})")
                continue
            played[plan.name] = PlayedTopic(plan, publisher)
            renamed = f" as {plan.output}" if plan.output != plan.name else ""
            note = f"; {plan.qos_note}" if plan.qos_note else ""
            self.get_logger().info(f"publishing {plan.name}{renamed} [{plan.type_name}] ({plan.qos.describe()}{note})")
        if not played:
            raise ConfigError(f"nothing to play: none of the selected topics of {self._bag.path} has an installed type")
        if self._options.lockstep and self._options.trigger_topic not in played:
            raise ConfigError(f"--trigger-topic {self._options.trigger_topic} cannot be played")
        return played

    # Events -----------------------------------------------------------------------------

    def _pass_events(self) -> Iterator[PlaybackEvent]:
        """One pass over the selected messages, with /clock ticks if the player publishes /clock."""
        messages = self._bag.messages(
            list(self._played), self._first_ns, self._last_ns, on_warning=self.get_logger().warning
        )
        if self._options.clock_hz is None:
            return messages
        return with_clock_ticks(messages, max(1, round(1e9 / self._options.clock_hz)))

    def _peek(self) -> PlaybackEvent | None:
        if self._next is None:
            self._next = next(self._events, None)
        return self._next

    def _schedule(self, delay: float) -> None:
        """Run _step again after ``delay`` wall seconds."""
        self._timer.timer_period_ns = max(0, int(delay * 1e9))
        self._timer.reset()

    def _step(self) -> None:
        """Wait for the graph, or publish what is due, then schedule the next call."""
        now = time.monotonic()
        if self._state is State.WAITING:
            self._check_ready(now)
            return
        if self._state is State.DONE or self._clock.paused:
            self._timer.cancel()
            return
        if self._answer_deadline is not None and now >= self._answer_deadline:
            self._unanswered += 1
            self.get_logger().warning(
                f"no answer on {self._options.answer_topic} to the {self._options.trigger_topic} message at "
                f"bag time {(self._last_trigger_ns - self._first_ns) * 1e-9:.3f} s within "
                f"{self._options.answer_timeout:g} s ({self._unanswered} unanswered so far); going on"
            )
            self._answer_deadline = None
        slice_end = now + PUBLISH_SLICE
        while True:
            try:
                event = self._peek()
            except OSError as error:
                self._finish(1, f"reading {self._bag.path} failed: {error}")
                return
            if event is None or self._is_trigger(event):
                if self._answer_deadline is not None:
                    self._schedule(self._answer_deadline - now)
                    return
                if event is None:
                    self._end_of_pass(now)
                    return
            due = self._clock.due(event_time_ns(event))
            if due > now:
                self._schedule(due - now)
                return
            self._publish(event, now - due)
            self._next = None
            now = time.monotonic()
            if now > slice_end:
                self._schedule(0.0)
                return

    def _is_trigger(self, event: PlaybackEvent) -> bool:
        return self._options.lockstep and isinstance(event, BagMessage) and event.topic == self._options.trigger_topic

    def _publish(self, event: PlaybackEvent, lateness: float) -> None:
        if isinstance(event, ClockTick):
            self._clock_publisher.publish(clock_message(event.time_ns))
            self._clock_ticks += 1
        else:
            topic = self._played[event.topic]
            try:
                topic.publisher.publish(event.data)
            except Exception as error:  # a message the middleware refuses must not end the playback
                self._failed += 1
                self.get_logger().warning(
                    f"could not publish a {event.topic} message: {error}", throttle_duration_sec=1.0
                )
            else:
                topic.published += 1
                if self._clock.paced:
                    self._lateness.add(lateness)
            if self._is_trigger(event):
                self._triggers += 1
                self._last_trigger_ns = event.log_time_ns
                self._answer_deadline = time.monotonic() + self._options.answer_timeout
        self._last_event_ns = event_time_ns(event)

    def _end_of_pass(self, now: float) -> None:
        if not self._options.loop:
            self._finish(0, f"reached the end of {self._bag.path}")
            return
        self._span_done_ns += self._last_event_ns - self._first_ns
        self._published_before_pass = self._published
        self._passes += 1
        self._events = self._pass_events()
        self._clock.start(self._first_ns, now)
        self._last_event_ns = self._first_ns
        self.get_logger().info(f"looping: pass {self._passes}")
        self._schedule(0.0)

    def _finish(self, code: int, reason: str) -> None:
        self._state = State.DONE
        self._ended_at = time.monotonic()
        self._timer.cancel()
        self.request_exit(code, reason)

    # Start-up ---------------------------------------------------------------------------

    def _check_ready(self, now: float) -> None:
        """Start playing once every played topic has its subscribers (and the answer topic a publisher)."""
        missing = self._missing()
        if not missing:
            self._state = State.PLAYING
            self._started_at = now
            self._progress_mark = (now, 0.0)
            self._clock.start(self._first_ns, now)
            if self._clock.paused:
                self.get_logger().info("paused: call ~/resume or ~/toggle_paused to start")
            self._schedule(0.0)
        elif now - self._created_at > self._options.wait_timeout:
            self._finish(1, f"gave up after {self._options.wait_timeout:g} s waiting for {'; '.join(missing)}")

    def _missing(self) -> list[str]:
        """What the playback still waits for, one entry per topic."""
        need = self._options.wait_for_subscribers
        publishers = [(topic.plan.name, topic.publisher) for topic in self._played.values()]
        if self._clock_publisher is not None:
            publishers.append((CLOCK_TOPIC, self._clock_publisher))
        missing = []
        for name, publisher in publishers:
            wanted = max(need, 1) if self._options.lockstep and name == self._options.trigger_topic else need
            count = publisher.get_subscription_count()
            if count < wanted:
                missing.append(f"{publisher.topic_name} ({count}/{wanted} subscribers)")
        if self._options.lockstep and not self._answer_topic_ready():
            missing.append(f"{self._options.answer_topic} (the answer topic: no publisher yet)")
        return missing

    def _answer_topic_ready(self) -> bool:
        """Subscribe to the answer topic once the graph has it; True when a publisher is matched."""
        if self._answer_subscription is None:
            name = self._options.answer_topic
            types = dict(self.get_topic_names_and_types()).get(name, [])
            publishers = self.get_publishers_info_by_topic(name)
            if len(types) != 1 or not publishers:
                return False
            try:
                msg_type = message_class(types[0])
            except (ImportError, AttributeError, ValueError):
                return False
            qos = adapted_qos([publisher.qos_profile for publisher in publishers])
            self._answer_subscription = self.create_subscription(msg_type, name, self._on_answer, qos, raw=True)
            self.get_logger().info(f"answers: {name} [{types[0]}]")
        return self._answer_subscription.get_publisher_count() > 0

    def _on_answer(self, _: Any) -> None:
        if self._answer_deadline is None:
            self._unexpected_answers += 1
            return
        self._answered += 1
        self._answer_deadline = None
        self._step()

    # Pause and resume -------------------------------------------------------------------

    def _set_paused(self, paused: bool) -> tuple[bool, str]:
        """Pause or resume; (changed, what the playback does now)."""
        now = time.monotonic()
        bag_time = f"bag time {(self._last_event_ns - self._first_ns) * 1e-9:.3f} s"
        if paused:
            if not self._clock.pause(now):
                return False, f"already paused at {bag_time}"
            self.get_logger().info(f"paused at {bag_time}")
            return True, f"paused at {bag_time}"
        if not self._clock.resume(now):
            return False, f"not paused (playing at {bag_time})"
        if self._answer_deadline is not None:
            self._answer_deadline = now + self._options.answer_timeout
        if self._state is State.PLAYING:
            self._schedule(0.0)
        self.get_logger().info(f"resumed at {bag_time}")
        return True, f"resumed at {bag_time}"

    def _on_pause(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._set_paused(True)
        return response

    def _on_resume(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._set_paused(False)
        return response

    def _on_toggle(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._set_paused(not self._clock.paused)
        return response

    def _on_set_paused(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = self._set_paused(request.data)
        return response

    # Reports ----------------------------------------------------------------------------

    @property
    def _published(self) -> int:
        return sum(topic.published for topic in self._played.values())

    def _bag_played_s(self) -> float:
        return (self._span_done_ns + self._last_event_ns - self._first_ns) * 1e-9

    def _log_progress(self) -> None:
        """Once a second: where the playback is. (Gated on the clock: rclpy's EventsExecutor fires this
        timer in bursts once the playback timer's period is changed often.)"""
        now = time.monotonic()
        if now < self._next_progress:
            return
        self._next_progress = now + PROGRESS_PERIOD * 0.9
        if self._state is State.WAITING:
            self.get_logger().info(f"waiting for {'; '.join(self._missing()) or 'nothing'}")
            return
        if self._state is State.DONE:
            return
        played = self._bag_played_s()
        last_time, last_played = self._progress_mark
        rate = (played - last_played) / max(now - last_time, 1e-9)
        self._progress_mark = (now, played)
        span = (self._last_ns - self._first_ns) * 1e-9
        in_pass = played - self._span_done_ns * 1e-9
        published = self._published - self._published_before_pass
        status = " (paused)" if self._clock.paused else ""
        loop = f"pass {self._passes}, " if self._options.loop else ""
        self.get_logger().info(
            f"{loop}bag time {in_pass:.2f} / {span:.2f} s, {published} / {self._total} messages "
            f"({100.0 * published / self._total:.0f} %), {rate:.2f}x real time{status}"
        )

    def summary(self) -> str:
        """Messages per topic, wall time, rate, timing and (lockstep) answers."""
        if self._started_at is None:
            return "played nothing (stopped while waiting for subscribers)"
        end = self._ended_at if self._ended_at is not None else time.monotonic()
        wall = end - self._started_at
        running = max(wall - self._clock.paused_seconds, 1e-9)
        per_topic = ", ".join(f"{topic.plan.output}: {topic.published}" for topic in self._played.values())
        clock = f", {CLOCK_TOPIC}: {self._clock_ticks}" if self._clock_publisher is not None else ""
        parts = [
            f"played {self._published} messages ({per_topic}{clock}) in {wall:.3f} s of wall time "
            f"({self._clock.paused_seconds:.3f} s paused): {self._published / running:.0f} messages/s, "
            f"{self._bag_played_s() / running:.2f}x real time"
        ]
        if self._lateness.count:
            parts.append(
                f"lateness behind schedule: median {self._lateness.quantile(0.5) * 1e3:.2f} ms, "
                f"p99 {self._lateness.quantile(0.99) * 1e3:.2f} ms, max {self._lateness.max_s * 1e3:.2f} ms"
            )
        if self._options.lockstep:
            parts.append(
                f"lockstep: {self._triggers} triggers, {self._answered} answered, {self._unanswered} unanswered, "
                f"{self._unexpected_answers} answers while none was awaited"
            )
        if self._failed:
            parts.append(f"{self._failed} messages could not be published")
        return "; ".join(parts)

    def close(self) -> None:
        self.get_logger().info(self.summary())


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(the player's arguments, the ``--ros-args ... [--]`` sections) of a command line without its program.

    Not rclpy's remove_ros_args: rcl also takes a bare ``FROM:=TO`` for a (deprecated) remap
    rule, so it would swallow ``--remap``'s values and apply them to every name of the node.
    """
    own: list[str] = []
    ros: list[str] = []
    in_ros = False
    for argument in argv:
        if argument == "--ros-args":
            in_ros = True
            ros.append(argument)
        elif in_ros and argument == "--":
            in_ros = False
        else:
            (ros if in_ros else own).append(argument)
    return own, ros


def main(argv: list[str] | None = None) -> None:
    """Entry point ``player``: options and bag checked before ROS starts (exit 2 if bad)."""
    argv = list(sys.argv if argv is None else argv)
    own, ros = split_ros_args(argv[1:])
    options = parse_options(own)
    warnings: list[str] = []
    try:
        bag = open_bag(options.bag, on_warning=warnings.append)
        plans, notes = plan_playback(bag, options)
    except (BagError, QosError) as error:
        for text in warnings:
            print(f"warning: {text}", file=sys.stderr)
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    sys.exit(run_node(lambda: PlayerNode(bag, plans, notes, options), [argv[0], *ros]))


if __name__ == "__main__":
    main()
