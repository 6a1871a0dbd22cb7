"""What a playback plays (no ROS import): the bag's topics selected by the options, each with the
name it is published as, its type and the QoS offered, and notes on what is left out."""

from __future__ import annotations

from dataclasses import dataclass

from adaptive_force_control_ros.bags.bag_reading import Bag, BagError
from adaptive_force_control_ros.bags.recorded_qos import RecordedQos, load_qos_overrides, playback_qos, qos_from_mapping
from adaptive_force_control_ros.interface.topic_names import CLOCK_TOPIC
from adaptive_force_control_ros.replay.options import PlayOptions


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
