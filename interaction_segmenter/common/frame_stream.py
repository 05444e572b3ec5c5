"""The streaming frame clock of the live node: `FrameAssembler` (see `common.frames` for the
rules it shares with the batch clock, `tracks_from_samples`), the `Frame`s it emits, and
`tracks_from_frames`.

Load shedding (``max_backlog_s``, live only): a frame that becomes due more than
``max_skew + max_backlog_s`` behind the newest accepted stamp is *shed*: not built, not
emitted, counted in ``stats.frames_shed``. In a steady stream a frame is due at most
``max_skew`` behind the newest stamp (plus one sample's step), so a frame that far behind
means the input jumped ahead in one step: the node
was stalled or busy (its input queue kept each body's newest samples and lost the rest) or
every body was silent at once. Working through that backlog frame by frame would keep the
node behind, and every sample arriving meanwhile would be lost too; shedding it lets the node
resume at the present. Off (None) in batch comparisons: shed frames are what live and offline
may differ by, and they are counted.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from interaction_segmenter.common.frames import FrameClock, Position, Quaternion, slerp_one
from interaction_segmenter.common.stamps import (
    DEFAULT_JUMP_CONFIRMATION,
    DEFAULT_MAX_STAMP_JUMP_S,
    StampGate,
)
from interaction_segmenter.common.types import BoolArray, FloatArray, PoseTracks

_Pending = tuple[int, float, Position, Quaternion]  # body index, stamp, position, unit quaternion


@dataclass
class Frame:
    """One frame of the clock: every body's pose at `time`, or missing."""

    index: int
    time: float
    positions: FloatArray  # (B, 3)
    quaternions: FloatArray  # (B, 4) x, y, z, w
    valid: BoolArray  # (B,)
    segment: int = 0  # counts the time jumps before this frame (`StampGate`)


@dataclass
class AssemblerStats:
    """What the streaming assembler did with its input (per body, in body order)."""

    accepted: list[int]
    dropped_invalid: list[int]  # non-finite value or zero-norm quaternion
    dropped_out_of_order: list[int]  # stamp not newer than the body's previous sample
    late: list[int]  # accepted, but older than a frame already emitted
    dropped_outlier: list[int]  # stamp far from the recent ones (`StampGate`)
    frames_emitted: int = 0
    frames_shed: int = 0  # due too far behind the newest stamp (`max_backlog_s`): skipped
    frames_by_skew: int = 0  # emitted because a body stayed silent longer than max_skew
    time_jumps: int = 0  # confirmed jumps of the stamps (each starts a new segment)

    @classmethod
    def for_bodies(cls, n_bodies: int) -> AssemblerStats:
        zeros = [0] * n_bodies
        return cls(list(zeros), list(zeros), list(zeros), list(zeros), list(zeros))

    @property
    def dropped(self) -> int:
        return (
            sum(self.dropped_invalid) + sum(self.dropped_out_of_order) + sum(self.dropped_outlier)
        )


@dataclass
class _Sample:
    # Plain floats: numpy scalars and tiny arrays cost microseconds per operation here, and
    # IEEE float arithmetic gives the same results as the batch path's numpy element-wise.
    stamp: float
    position: tuple[float, float, float]
    quaternion: Quaternion  # unit


@dataclass
class _BodyState:
    samples: deque[_Sample] = field(default_factory=deque)
    newest: float = -math.inf
    # Sign continuity: the previous valid frame's quaternion before alignment, and its sign.
    last_raw: Quaternion | None = None
    last_sign: float = 1.0


class FrameAssembler:
    """Streaming frame clock for the live node: push samples one by one, get frames.

    Same rules and results as `tracks_from_samples` (see the module docstring).
    """

    def __init__(
        self,
        bodies: Sequence[str],
        clock: FrameClock,
        max_stamp_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
        jump_confirmation: int = DEFAULT_JUMP_CONFIRMATION,
        max_backlog_s: float | None = None,
    ) -> None:
        if max_backlog_s is not None and not (math.isfinite(max_backlog_s) and max_backlog_s > 0):
            raise ValueError(
                f"max_backlog must be a positive number of seconds, got {max_backlog_s}"
            )
        self.bodies = tuple(bodies)
        self.clock = clock
        self.max_backlog_s = max_backlog_s
        self.stats = AssemblerStats.for_bodies(len(self.bodies))
        self._gate_settings = (max_stamp_jump_s, jump_confirmation)
        self.segment = 0
        self.last_jump_note = ""  # what the last time jump was, in words
        self.reset()

    def reset(self) -> None:
        """Forget every sample and start a new clock (keeps `stats`).

        For a time jump backwards (a looped replay, a restarted recording): without it every
        later sample would be older than the ones seen and be dropped as out of order.
        Frames not yet emitted are discarded; call `flush` first to keep them.
        """
        self._states = [_BodyState() for _ in self.bodies]
        self._gate: StampGate[_Pending] = StampGate(*self._gate_settings)
        self._next_index: int | None = None  # next frame to emit; None until the first sample
        self._newest = -math.inf  # newest accepted stamp of any body
        self._last_emitted_time = -math.inf
        self._behind = 0  # a body that was behind the pending frame at the last check

    def push(
        self,
        body_index: int,
        stamp: float,
        position: Sequence[float] | FloatArray,
        quaternion: Sequence[float] | FloatArray,
        received: float | None = None,
    ) -> list[Frame]:
        """Add one sample of body `body_index`; return the frames that became complete.
        `received`: its arrival on the receive clock (s), for the stamp gate (`StampGate`)."""
        stamp = float(stamp)
        x, y, z = (float(v) for v in position)
        qx, qy, qz, qw = (float(v) for v in quaternion)
        # `clean_pose_samples` for one sample, in the same IEEE operations and order.
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        finite = all(math.isfinite(v) for v in (stamp, x, y, z, norm))
        if not (finite and norm > 0.0):
            self.stats.dropped_invalid[body_index] += 1
            return []
        unit = (qx / norm, qy / norm, qz / norm, qw / norm)
        verdict = self._gate.offer(stamp, (body_index, stamp, (x, y, z), unit), received)
        for dropped in verdict.dropped:
            self.stats.dropped_outlier[dropped[0]] += 1
        if verdict.kind == "hold":
            return []
        if verdict.kind == "jump":
            self.last_jump_note = _jump_note(self._gate.last_jump)
            # The old segment ends with what it has; the held samples start the new one.
            frames = self.flush()
            self.reset()
            self.segment += 1
            self.stats.time_jumps += 1
            for pending in verdict.segment:
                frames += self._accept(*pending)
            return frames
        return self._accept(body_index, stamp, (x, y, z), unit)

    def _accept(
        self, body_index: int, stamp: float, position: Position, unit: Quaternion
    ) -> list[Frame]:
        state = self._states[body_index]
        if stamp <= state.newest:
            self.stats.dropped_out_of_order[body_index] += 1
            return []
        if stamp < self._last_emitted_time:
            self.stats.late[body_index] += 1
        self.stats.accepted[body_index] += 1
        state.samples.append(_Sample(stamp, position, unit))
        state.newest = stamp
        self._newest = max(self._newest, stamp)
        if self._next_index is None:
            self._next_index = self.clock.first_index(stamp)
        return self._emit_ready(final=False)

    def flush(self) -> list[Frame]:
        """End of data: emit every remaining frame (as the batch function would)."""
        return self._emit_ready(final=True)

    def _emit_ready(self, final: bool) -> list[Frame]:
        frames: list[Frame] = []
        if self._next_index is None:
            return frames
        last_index = self.clock.last_index(self._newest)
        skew = self.clock.max_skew_s
        backlog = math.inf if final or self.max_backlog_s is None else self.max_backlog_s + skew
        while self._next_index <= last_index:
            time = self.clock.time_of(self._next_index)
            if self._newest - time > backlog:
                self.stats.frames_shed += 1
                self._last_emitted_time = time
                self._next_index += 1
                continue
            if not final and self._some_body_behind(time):
                if self._newest - time <= skew:
                    break
                self.stats.frames_by_skew += 1
            frames.append(self._make_frame(self._next_index, time))
            self._last_emitted_time = time
            self._next_index += 1
        self.stats.frames_emitted += len(frames)
        return frames

    def _some_body_behind(self, time: float) -> bool:
        """Whether a body has no sample at or after `time` yet.

        The body found behind last time is checked first: it usually still is, which keeps the
        check O(1) per push instead of a scan over all bodies.
        """
        if self._states[self._behind].newest < time:
            return True
        for b, state in enumerate(self._states):
            if state.newest < time:
                self._behind = b
                return True
        return False

    def _make_frame(self, index: int, time: float) -> Frame:
        n = len(self.bodies)
        positions = np.zeros((n, 3))
        quaternions = np.zeros((n, 4))
        valid = np.zeros(n, dtype=bool)
        tolerance = self.clock.tolerance_s
        for b, state in enumerate(self._states):
            queue = state.samples
            # Keep only the last sample before `time` and everything after it: frames only
            # move forward, so older samples can never be a neighbour again (O(1) amortised).
            while len(queue) >= 2 and queue[1].stamp < time:
                queue.popleft()
            if not queue:
                continue
            before = queue[0] if queue[0].stamp < time else None
            if before is None:
                after: _Sample | None = queue[0]
            else:
                after = queue[1] if len(queue) >= 2 else None
            distance_before = time - before.stamp if before is not None else math.inf
            distance_after = after.stamp - time if after is not None else math.inf
            raw: Quaternion
            if distance_before <= distance_after and distance_before <= tolerance:
                assert before is not None
                positions[b], raw = before.position, before.quaternion
            elif distance_after < distance_before and distance_after <= tolerance:
                assert after is not None
                positions[b], raw = after.position, after.quaternion
            elif (
                before is not None
                and after is not None
                and after.stamp - before.stamp <= self.clock.max_gap
            ):
                weight = distance_before / (after.stamp - before.stamp)
                positions[b] = [
                    p0 + weight * (p1 - p0)
                    for p0, p1 in zip(before.position, after.position, strict=True)
                ]
                raw = slerp_one(before.quaternion, after.quaternion, weight)
            else:
                continue
            valid[b] = True
            # The batch rule of `_align_signs`, step by step on the unaligned quaternions.
            if state.last_raw is None:
                sign = 1.0 if raw[3] >= 0.0 else -1.0
            else:
                previous = state.last_raw
                dot = (
                    raw[0] * previous[0]
                    + raw[1] * previous[1]
                    + raw[2] * previous[2]
                    + raw[3] * previous[3]
                )
                sign = state.last_sign if dot >= 0.0 else -state.last_sign
            quaternions[b] = [sign * v for v in raw]
            state.last_raw, state.last_sign = raw, sign
        return Frame(index, time, positions, quaternions, valid, self.segment)


def tracks_from_frames(bodies: Sequence[str], frames: Sequence[Frame]) -> PoseTracks:
    """Stack frames emitted by a `FrameAssembler` into `PoseTracks`."""
    names = tuple(bodies)
    if not frames:
        return PoseTracks(
            names,
            np.zeros(0),
            np.zeros((len(names), 0, 3)),
            np.zeros((len(names), 0, 4)),
            np.zeros((len(names), 0), dtype=bool),
        )
    return PoseTracks(
        names,
        np.array([f.time for f in frames]),
        np.stack([f.positions for f in frames], axis=1),
        np.stack([f.quaternions for f in frames], axis=1),
        np.stack([f.valid for f in frames], axis=1),
    )


def _jump_note(jump: tuple[float, float, float | None] | None) -> str:
    if jump is None:
        return ""
    before, after, elapsed = jump
    note = f"from {before:.3f} s to {after:.3f} s"
    if elapsed is not None:
        note += f" while the receive clock advanced {elapsed:.3f} s"
    return note
