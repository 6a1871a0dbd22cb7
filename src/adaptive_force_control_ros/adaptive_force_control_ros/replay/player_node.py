"""Play a bag into the ROS graph, as ``ros2 bag play`` does (a PyPI install of ROS 2 has none).

    ros2 run adaptive_force_control_ros player BAG [options] [--ros-args ...]
    python -m adaptive_force_control_ros.replay.player_node BAG [options]

BAG is an .mcap file or a rosbag2 directory (see ``bags.bag_reading``); the options are ``replay.options``,
what is played ``replay.plan``. Each played topic gets a
publisher of its recorded type with the QoS rosbag2's player would offer (``recorded_qos``),
and its recorded bytes are published as they are. Messages are paced on the steady clock
(``playback_timing``) at ``--rate``; by default the player publishes /clock from the log
times. With ``--answer-topic`` it plays in lockstep: each trigger message (``--trigger-topic``)
waits for one message on the answer topic before the next trigger goes out. Services
``~/pause``, ``~/resume``, ``~/toggle_paused`` (std_srvs/Trigger) and ``~/set_paused``
(std_srvs/SetBool). ``--help`` lists every option.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from enum import Enum
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMessage
from std_srvs.srv import SetBool, Trigger

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control_ros.bags.bag_reading import Bag, BagError, BagMessage, open_bag
from adaptive_force_control_ros.bags.recorded_qos import (
    PLAYBACK_DEPTH,
    QosError,
    RecordedQos,
)
from adaptive_force_control_ros.bags.recorder_node import adapted_qos, message_class
from adaptive_force_control_ros.interface.messages import clock_message
from adaptive_force_control_ros.interface.topic_names import CLOCK_TOPIC
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode, run_node
from adaptive_force_control_ros.replay.options import PlayOptions, parse_options, split_ros_args
from adaptive_force_control_ros.replay.plan import TopicPlan, plan_playback
from adaptive_force_control_ros.replay.playback_report import PlaybackTally, progress_text, summary_text
from adaptive_force_control_ros.replay.playback_timing import (
    ClockTick,
    PlaybackClock,
    PlaybackEvent,
    event_time_ns,
    with_clock_ticks,
)
from adaptive_force_control_ros.replay.publishers import create_publishers, rclpy_qos, wait_for_acknowledgements

NODE_NAME = "player"
WAIT_CHECK_PERIOD = 0.05
PROGRESS_PERIOD = 1.0
#: wall seconds of publishing in one callback before services, answers and SIGINT get a turn
PUBLISH_SLICE = 0.01
#: the player's own /clock: reliable, so that a recorder keeps every tick (rclpy's best-effort
#: time-source subscriptions match it too)
CLOCK_QOS = RecordedQos(depth=PLAYBACK_DEPTH)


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
        self._played = create_publishers(self, plans)
        if not self._played:
            raise ConfigError(f"nothing to play: none of the selected topics of {bag.path} has an installed type")
        if options.lockstep and options.trigger_topic not in self._played:
            raise ConfigError(f"--trigger-topic {options.trigger_topic} cannot be played")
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
        self._tally = PlaybackTally()
        self._passes = 1
        self._span_done_ns = 0
        self._published_before_pass = 0
        self._last_event_ns = self._last_trigger_ns = self._first_ns
        self._progress_mark = (0.0, 0.0)
        self._next_progress = 0.0
        # lockstep
        self._answer_subscription: Subscription | None = None
        self._answer_deadline: float | None = None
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
            self._tally.unanswered += 1
            self.get_logger().warning(
                f"no answer on {self._options.answer_topic} to the {self._options.trigger_topic} message at "
                f"bag time {(self._last_trigger_ns - self._first_ns) * 1e-9:.3f} s within "
                f"{self._options.answer_timeout:g} s ({self._tally.unanswered} unanswered so far); going on"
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
            self._tally.clock_ticks += 1
        else:
            topic = self._played[event.topic]
            try:
                topic.publisher.publish(event.data)
            except Exception as error:  # a message the middleware refuses must not end the playback
                self._tally.failed += 1
                self.get_logger().warning(
                    f"could not publish a {event.topic} message: {error}", throttle_duration_sec=1.0
                )
            else:
                topic.published += 1
                if self._clock.paced:
                    self._tally.lateness.add(lateness)
            if self._is_trigger(event):
                self._tally.triggers += 1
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
            self._tally.unexpected_answers += 1
            return
        self._tally.answered += 1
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
        self.get_logger().info(
            progress_text(
                played - self._span_done_ns * 1e-9,
                (self._last_ns - self._first_ns) * 1e-9,
                self._published - self._published_before_pass,
                self._total,
                rate,
                self._clock.paused,
                self._passes if self._options.loop else None,
            )
        )

    def summary(self) -> str:
        """Messages per topic, wall time, rate, timing and (lockstep) answers."""
        if self._started_at is None:
            return "played nothing (stopped while waiting for subscribers)"
        end = self._ended_at if self._ended_at is not None else time.monotonic()
        return summary_text(
            {topic.plan.output: topic.published for topic in self._played.values()},
            self._tally,
            end - self._started_at,
            self._clock.paused_seconds,
            self._bag_played_s(),
            CLOCK_TOPIC if self._clock_publisher is not None else None,
            self._options.lockstep,
        )

    def close(self) -> None:
        """The summary, once the subscribers have what was sent (or ACKNOWLEDGE_TIMEOUT passed)."""
        wait_for_acknowledgements(self, [topic.publisher for topic in self._played.values()] + [self._clock_publisher])
        self.get_logger().info(self.summary())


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
