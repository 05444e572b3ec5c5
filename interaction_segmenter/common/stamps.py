"""The one conversion between float seconds and ROS time (sec, nanosec) / nanoseconds.

Every reader, writer, message encoder and node converts through these, so a stamp survives a
round trip (bag -> arrays -> message) the same way everywhere. Nanoseconds are rounded to the
nearest integer; ``nanosec`` is always in [0, 1e9), also for negative times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Generic, Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

NS_PER_S = 1_000_000_000


def stamp_seconds(sec: ArrayLike, nanosec: ArrayLike) -> NDArray[np.float64]:
    """builtin_interfaces/Time (sec, nanosec) -> float64 seconds (arrays or scalars)."""
    return np.asarray(sec, dtype=np.float64) + np.asarray(nanosec, dtype=np.float64) * 1e-9


def seconds_to_nanoseconds(seconds: ArrayLike) -> NDArray[np.int64]:
    """Float seconds -> integer nanoseconds (rounded), e.g. a bag's log time."""
    return np.round(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.int64)


def split_nanoseconds(total_ns: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Integer nanoseconds -> (sec, nanosec) with nanosec in [0, 1e9)."""
    sec, nanosec = np.divmod(np.asarray(total_ns, dtype=np.int64), NS_PER_S)
    return sec, nanosec


def seconds_to_stamp(seconds: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Float seconds -> (sec, nanosec) as builtin_interfaces/Time holds them."""
    return split_nanoseconds(seconds_to_nanoseconds(seconds))


def scalar_stamp(seconds: float) -> tuple[int, int]:
    """One float second value -> (sec, nanosec) as Python ints (for a message's header)."""
    sec, nanosec = seconds_to_stamp(seconds)
    return int(sec), int(nanosec)


DEFAULT_MAX_STAMP_JUMP_S = 5.0
DEFAULT_JUMP_CONFIRMATION = 10
Item = TypeVar("Item")


@dataclass
class GateVerdict(Generic[Item]):
    """What `StampGate.offer` decided about one stamped item."""

    kind: Literal["accept", "hold", "jump"]
    dropped: list[Item] = field(default_factory=list)  # held outliers given up now
    segment: list[Item] = field(default_factory=list)  # "jump": the new segment's first items


class StampGate(Generic[Item]):
    """Keeps one stream of stamps (all bodies of a recording, in arrival order) coherent.

    A stamp more than `max_jump_s` away from the newest accepted stamp is an *outlier*: its item
    is held back, not accepted. One outlier (a pose stamped a day ahead, a sensor's bogus stamp)
    is dropped as soon as a coherent stamp arrives again. But `confirmation` outliers in a row
    that agree with each other (all within `max_jump_s` of the first of them) are a real *time
    jump* (a replay looping back, a tracker restarted with another clock): the gate moves to
    the new time and hands back the held items, in order, as the start of a new segment.

    The first stamp is accepted as it is; if it was the outlier, the stamps that follow confirm
    a jump away from it. Without this gate one stamp far ahead makes a frame clock span the
    distance (a day at 120 Hz is ten million frames).

    The receive clock (live: when the publisher sent the item, its DDS source timestamp;
    offline: the bag's log time), when given, widens the window forward by the time it advanced
    since the newest stamp: stamps that advanced as far as it did are a gap in the data (a
    tracker that paused, samples lost while a node was stalled), not a jump. So a node that
    falls behind never reads its own backlog as a jump; only stamps that move against that
    clock (back, or forward faster than it by more than `max_jump_s`) are outliers.
    """

    def __init__(
        self,
        max_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
        confirmation: int = DEFAULT_JUMP_CONFIRMATION,
    ) -> None:
        if not (math.isfinite(max_jump_s) and max_jump_s > 0):
            raise ValueError(f"max_jump_s must be a positive number of seconds, got {max_jump_s}")
        if confirmation < 1:
            raise ValueError(f"confirmation must be >= 1, got {confirmation}")
        self.max_jump_s = float(max_jump_s)
        self.confirmation = int(confirmation)
        self.newest: float | None = None
        self.newest_received: float | None = None  # receive time of the newest stamp
        # The last confirmed jump: (newest stamp before, newest after, receive time between
        # them or None), for the log line that explains a reset.
        self.last_jump: tuple[float, float, float | None] | None = None
        self._held: list[tuple[float, Item]] = []

    @property
    def held(self) -> int:
        """Items held back now (outliers, or the start of a jump not yet confirmed)."""
        return len(self._held)

    def _coherent(self, stamp: float, received: float | None) -> bool:
        assert self.newest is not None
        step = stamp - self.newest
        if step < -self.max_jump_s:
            return False
        allowed = self.max_jump_s
        if received is not None and self.newest_received is not None:
            allowed += max(0.0, received - self.newest_received)
        return step <= allowed

    def _advance(self, stamp: float, received: float | None) -> None:
        if self.newest is None or stamp > self.newest:
            self.newest, self.newest_received = stamp, received

    def offer(self, stamp: float, item: Item, received: float | None = None) -> GateVerdict[Item]:
        """Judge one item's stamp; `received`: its time on the receive clock (seconds), or
        None (stamps against stamps only)."""
        if self.newest is None or self._coherent(stamp, received):
            self._advance(stamp, received)
            dropped = [held for _, held in self._held]
            self._held = []
            return GateVerdict("accept", dropped=dropped)
        dropped = []
        if self._held and abs(stamp - self._held[0][0]) > self.max_jump_s:
            dropped = [held for _, held in self._held]  # not coherent with this one
            self._held = []
        self._held.append((stamp, item))
        if len(self._held) < self.confirmation:
            return GateVerdict("hold", dropped=dropped)
        before, before_received = self.newest, self.newest_received
        self.newest, self.newest_received = max(s for s, _ in self._held), received
        elapsed = None
        if received is not None and before_received is not None:
            elapsed = received - before_received
        self.last_jump = (before, self.newest, elapsed)
        segment = [held for _, held in self._held]
        self._held = []
        return GateVerdict("jump", dropped=dropped, segment=segment)

    def flush(self) -> list[Item]:
        """End of the stream: the items still held are outliers (dropped)."""
        dropped = [held for _, held in self._held]
        self._held = []
        return dropped
