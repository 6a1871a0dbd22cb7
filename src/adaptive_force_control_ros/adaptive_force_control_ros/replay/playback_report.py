"""What a playback counts and how it reports it (no ROS import): the summary at the end, the progress line."""

from __future__ import annotations

from dataclasses import dataclass, field

from adaptive_force_control_ros.replay.playback_timing import LatenessStats


@dataclass
class PlaybackTally:
    """Counts over a playback, besides the messages each topic published."""

    clock_ticks: int = 0
    failed: int = 0  # messages the middleware refused
    triggers: int = 0  # lockstep: trigger messages published
    answered: int = 0
    unanswered: int = 0  # a trigger whose answer did not come within --answer-timeout
    unexpected_answers: int = 0  # answers while none was awaited
    lateness: LatenessStats = field(default_factory=LatenessStats)


def summary_text(
    published: dict[str, int],
    tally: PlaybackTally,
    wall_s: float,
    paused_s: float,
    bag_played_s: float,
    clock_topic: str | None,
    lockstep: bool,
) -> str:
    """Messages per topic (by the name they were published as), wall time, rate, timing and answers."""
    total = sum(published.values())
    running = max(wall_s - paused_s, 1e-9)
    per_topic = ", ".join(f"{name}: {count}" for name, count in published.items())
    clock = f", {clock_topic}: {tally.clock_ticks}" if clock_topic is not None else ""
    parts = [
        f"played {total} messages ({per_topic}{clock}) in {wall_s:.3f} s of wall time "
        f"({paused_s:.3f} s paused): {total / running:.0f} messages/s, {bag_played_s / running:.2f}x real time"
    ]
    lateness = tally.lateness
    if lateness.count:
        parts.append(
            f"lateness behind schedule: median {lateness.quantile(0.5) * 1e3:.2f} ms, "
            f"p99 {lateness.quantile(0.99) * 1e3:.2f} ms, max {lateness.max_s * 1e3:.2f} ms"
        )
    if lockstep:
        parts.append(
            f"lockstep: {tally.triggers} triggers, {tally.answered} answered, {tally.unanswered} unanswered, "
            f"{tally.unexpected_answers} answers while none was awaited"
        )
    if tally.failed:
        parts.append(f"{tally.failed} messages could not be published")
    return "; ".join(parts)


def progress_text(
    in_pass_s: float, span_s: float, published: int, total: int, rate: float, paused: bool, loop_pass: int | None
) -> str:
    """Where the playback is: bag time and messages of this pass, and the rate over the last second."""
    loop = f"pass {loop_pass}, " if loop_pass is not None else ""
    status = " (paused)" if paused else ""
    return (
        f"{loop}bag time {in_pass_s:.2f} / {span_s:.2f} s, {published} / {total} messages "
        f"({100.0 * published / total:.0f} %), {rate:.2f}x real time{status}"
    )
