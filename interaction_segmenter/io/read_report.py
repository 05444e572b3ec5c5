"""What a bag read kept, dropped and ignored: `ReadReport` and its per-topic `TopicCounts`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

StampSource = Literal["header", "receive"]


@dataclass
@dataclass
class TopicCounts:
    """What happened to the messages of one body or stream."""

    messages: int = 0  # read from the bag (for TF: transforms of this body)
    kept: int = 0
    reordered: int = 0  # arrived with a stamp older than an earlier one; sorted into place
    dropped_duplicate: int = 0  # same stamp as an earlier message
    dropped_invalid: int = 0  # non-finite value, zero-norm quaternion, bad stamp or width
    undecodable: int = 0  # bytes that are not a message of the topic's type
    dropped_outlier: int = 0  # stamp far from the recording's recent stamps (`StampGate`)
    dropped_foreign_frame: int = 0  # header.frame_id other than the expected one

    @property
    def dropped(self) -> int:
        return (
            self.dropped_duplicate
            + self.dropped_invalid
            + self.undecodable
            + self.dropped_outlier
            + self.dropped_foreign_frame
        )


@dataclass
class ReadReport:
    """What `read_recording` read, dropped and ignored (see the module docstring)."""

    bag: str
    stamps: StampSource
    bodies: dict[str, TopicCounts] = field(default_factory=dict)  # every tracked body
    streams: dict[str, TopicCounts] = field(default_factory=dict)  # stream topic -> counts
    missing_topics: list[str] = field(default_factory=list)  # named by the scene, not in bag
    never_seen: list[str] = field(default_factory=list)  # scene bodies without any sample
    ignored_topics: dict[str, int] = field(default_factory=dict)  # topic -> message count
    ignored_frames: dict[str, int] = field(default_factory=dict)  # TF child frame -> count
    # Confirmed jumps of the pose stamps: (last stamp before, first stamp after), seconds.
    time_jumps: list[tuple[float, float]] = field(default_factory=list)
    frame_id: str | None = None  # the frame every pose had to be in (None: not checked)
    # Messages the bag's index announces that could not be read (damaged chunks), per topic.
    lost_messages: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def messages_dropped(self) -> int:
        return sum(c.dropped for c in [*self.bodies.values(), *self.streams.values()])

    def summary(self) -> str:
        kept = sum(c.kept for c in self.bodies.values())
        lines = [
            f"{self.bag}: {kept} pose samples of {len(self.bodies)} bodies "
            f"({self.stamps} stamps), {self.messages_dropped} messages dropped"
        ]
        for name, counts in [*self.bodies.items(), *self.streams.items()]:
            if counts.dropped or counts.reordered:
                lines.append(
                    f"  {name}: kept {counts.kept} of {counts.messages}, reordered "
                    f"{counts.reordered}, duplicates {counts.dropped_duplicate}, invalid "
                    f"{counts.dropped_invalid}, undecodable {counts.undecodable}, outlier "
                    f"stamps {counts.dropped_outlier}"
                )
        for before, after in self.time_jumps:
            lines.append(f"  time jump: stamps go from {before:.3f} s to {after:.3f} s")
        if self.lost_messages:
            lost = ", ".join(f"{t} ({n})" for t, n in self.lost_messages.items())
            lines.append(f"  LOST (damaged bag): {lost}")
        if self.never_seen:
            lines.append(f"  never seen: {', '.join(self.never_seen)}")
        if self.missing_topics:
            lines.append(f"  missing topics: {', '.join(self.missing_topics)}")
        if self.ignored_topics:
            ignored = ", ".join(f"{t} ({n})" for t, n in self.ignored_topics.items())
            lines.append(f"  ignored topics (not in the scene): {ignored}")
        if self.ignored_frames:
            frames = ", ".join(f"{f} ({n})" for f, n in self.ignored_frames.items())
            lines.append(f"  ignored TF frames (not in the scene): {frames}")
        return "\n".join(lines)
