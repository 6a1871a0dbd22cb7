"""The player's command line: its options, checked before ROS starts (no ROS import).

BAG first; options that take lists stop at the next option. The ``--ros-args ... [--]``
sections are split off for rcl (``split_ros_args``).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

from adaptive_force_control_ros.bags.recorded_qos import PLAYBACK_DEPTH
from adaptive_force_control_ros.interface.topic_names import JOINT_STATES_TOPIC

DEFAULT_CLOCK_HZ = 100.0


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
    trigger_topic: str = JOINT_STATES_TOPIC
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
        default=JOINT_STATES_TOPIC,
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
