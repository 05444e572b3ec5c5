"""Input gates of the live controller: what a glitching tracker or sensor sends is dropped and
counted before it can move progress.

* `PoseGate`: a position further from the last accepted one than ``max_speed * dt + tolerance``
  is a glitch (a marker swap, a tracking jump) and dropped; when the new place persists for
  ``reanchor_s`` the body has really moved (or the tracker re-initialised) and the gate follows.
  dt is the larger of the arrival interval and the header stamps' interval (capped at
  ``reanchor_s``): samples that queued in transport arrive together but were taken apart.
* `WrenchGate`: force or torque beyond what the sensor can measure (``max_force``,
  ``max_torque``) is dropped.
* `FrameVote`: without a configured wrench frame, the frame is the majority of the frame_ids
  seen over ``window_s`` from the first message (more than half of them), never the first one
  alone. While voting, a sample is used when its frame leads the vote so far (more than half
  of the messages seen): a stream in one frame is not delayed, a stray first message is used
  at most until the others outnumber it, and a tie holds samples back.

Times are on a steady clock (seconds); no ROS here.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass
class PoseGate:
    max_speed: float  # m/s
    tolerance: float  # m, measurement noise allowed on top
    reanchor_s: float
    enabled: bool = True
    last: tuple[float, FloatArray, float | None] | None = field(default=None, init=False)
    rejected_since: float | None = field(default=None, init=False)
    counts: dict[str, int] = field(
        default_factory=lambda: {"pose_glitches": 0, "pose_reanchored": 0}
    )

    def reset(self) -> None:
        self.last, self.rejected_since = None, None

    def accept(self, now: float, position: FloatArray, stamp: float | None = None) -> bool:
        if not self.enabled or self.last is None:
            self.last = (now, position, stamp)
            return True
        then, previous, then_stamp = self.last
        dt = max(0.0, now - then)
        if stamp is not None and then_stamp is not None and stamp >= then_stamp:
            dt = max(dt, min(stamp - then_stamp, self.reanchor_s))
        allowed = self.max_speed * dt + self.tolerance
        with np.errstate(over="ignore", invalid="ignore"):  # 1e308 is a glitch like others
            distance = float(np.linalg.norm(position - previous))
        if distance <= allowed:
            self.last, self.rejected_since = (now, position, stamp), None
            return True
        if self.rejected_since is None:
            self.rejected_since = now
        if now - self.rejected_since >= self.reanchor_s:
            self.counts["pose_reanchored"] += 1
            self.last, self.rejected_since = (now, position, stamp), None
            return True
        self.counts["pose_glitches"] += 1
        return False


@dataclass
class WrenchGate:
    max_force: float  # N, per sample |F|
    max_torque: float  # Nm, |T|
    counts: dict[str, int] = field(default_factory=lambda: {"wrench_out_of_range": 0})

    def accept(self, values: FloatArray) -> bool:
        with np.errstate(over="ignore"):
            force = float(np.linalg.norm(values[:3]))
            torque = float(np.linalg.norm(values[3:]))
        if force > self.max_force or torque > self.max_torque:
            self.counts["wrench_out_of_range"] += 1
            return False
        return True


@dataclass
class FrameVote:
    configured: str  # "" : decide by majority
    window_s: float
    votes: Counter[str] = field(default_factory=Counter, init=False)
    started: float | None = field(default=None, init=False)
    decided: str | None = field(default=None, init=False)
    note: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if self.configured:
            self.decided = self.configured

    def frame(self, now: float, frame_id: str) -> tuple[str | None, bool]:
        """(the frame a sample must have now, whether that is decided); (None, False) while the
        vote is tied."""
        if self.decided is not None:
            return self.decided, True
        if self.started is None:
            self.started = now
        self.votes[frame_id] += 1
        total = sum(self.votes.values())
        winner, count = self.votes.most_common(1)[0]
        if now - self.started < self.window_s:
            return (winner if 2 * count > total else None), False
        if 2 * count > total:
            self.decided = winner
            self.note = f"wrench frame '{winner}': {count} of {total} messages in the first window"
            return winner, True
        self.note = f"no majority among wrench frames {dict(self.votes)}: voting again"
        self.votes.clear()
        self.started = now
        return None, False
