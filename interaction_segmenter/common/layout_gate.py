"""Which layout (channel names and count) of a vector stream to accept: decided by a vote.

A glove's `JointState` or a tactile array has a width and, often, channel names. The first
message must not fix them alone: a glove that starts with a 21-joint message and then sends
22 joints would otherwise lose all its samples but one. `LayoutGate` holds the messages of the
first ``vote_s`` seconds of stamps (at least one, at most ``max_votes`` messages), accepts the
layout most of them have (the earliest on a tie) and hands back those messages in order; the
others are dropped. Afterwards a message of another layout is held back; ``confirmation``
messages in a row with one and the same other layout are a real change (a glove re-configured
mid-stream): the gate switches to it and hands them back (``switched``), so no layout change
stops a stream for good. The live action node and the bag reader use the same gate on the
same samples (after the stamp gate), so both accept the same messages.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Hashable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

Item = TypeVar("Item")

DEFAULT_VOTE_S = 1.0
DEFAULT_MAX_VOTES = 300
DEFAULT_LAYOUT_CONFIRMATION = 30


@dataclass
class LayoutVerdict(Generic[Item]):
    accepted: list[Item] = field(default_factory=list)  # in arrival order
    dropped: list[Item] = field(default_factory=list)
    switched: bool = False  # the accepted items start a new layout


class LayoutGate(Generic[Item]):
    def __init__(
        self,
        vote_s: float = DEFAULT_VOTE_S,
        confirmation: int = DEFAULT_LAYOUT_CONFIRMATION,
        max_votes: int = DEFAULT_MAX_VOTES,
    ) -> None:
        if not (vote_s >= 0 and confirmation >= 1 and max_votes >= 1):
            raise ValueError("vote_s must be >= 0, confirmation and max_votes >= 1")
        self.vote_s = float(vote_s)
        self.confirmation = int(confirmation)
        self.max_votes = int(max_votes)
        self.layout: Hashable | None = None  # None until the vote is decided
        self._votes: list[tuple[Hashable, Item]] = []
        self._first_stamp: float | None = None
        self._other: list[Item] = []
        self._other_layout: Hashable | None = None

    @property
    def held(self) -> int:
        """Items held back now (the open vote, or a layout change not yet confirmed)."""
        return len(self._votes) + len(self._other)

    def offer(self, stamp: float, layout: Hashable, item: Item) -> LayoutVerdict[Item]:
        if self.layout is None:
            if self._first_stamp is None:
                self._first_stamp = stamp
            self._votes.append((layout, item))
            if stamp - self._first_stamp >= self.vote_s or len(self._votes) >= self.max_votes:
                return self._decide()
            return LayoutVerdict()
        if layout == self.layout:
            verdict: LayoutVerdict[Item] = LayoutVerdict([item], self._other)
            self._other, self._other_layout = [], None
            return verdict
        dropped: list[Item] = []
        if self._other and layout != self._other_layout:
            dropped, self._other = self._other, []  # not the same change: give those up
        self._other.append(item)
        self._other_layout = layout
        if len(self._other) < self.confirmation:
            return LayoutVerdict(dropped=dropped)
        self.layout = layout
        accepted, self._other, self._other_layout = self._other, [], None
        return LayoutVerdict(accepted, dropped, switched=True)

    def flush(self) -> LayoutVerdict[Item]:
        """End of the stream: decide a vote still open; messages still held are dropped."""
        if self.layout is None and self._votes:
            return self._decide()
        verdict: LayoutVerdict[Item] = LayoutVerdict(dropped=self._other)
        self._other, self._other_layout = [], None
        return verdict

    def _decide(self) -> LayoutVerdict[Item]:
        counts = Counter(layout for layout, _ in self._votes)
        top = max(counts.values())
        self.layout = next(layout for layout, _ in self._votes if counts[layout] == top)
        verdict: LayoutVerdict[Item] = LayoutVerdict(
            [item for layout, item in self._votes if layout == self.layout],
            [item for layout, item in self._votes if layout != self.layout],
        )
        self._votes = []
        return verdict
