"""Still hands: a finger-object phase is not kept alive (or started) by stillness alone.

When a finger and an object are both still, the window features carry no evidence: a hand
that released a part and rests beside it looks like a hand holding it still (the relative pose
is constant either way), and the CRF keeps or even starts a phase there. Holding is only
visible when the object moves with the hand, so a CRF phase frame d of a finger-object pair is
reported as a phase only when

* **confirmed:** the object has moved more than `confirm_motion_m` away from where it was at the
  start s of the CRF phase, somewhere in [s, d + L]; and
* **recently moving:** the object moved (faster than `motion_speed_m_s` over
  `motion_window_s`) somewhere in [d - still_release_s, d + L],

and, in a hand-over, a phase that is recently moving but not confirmed yet is also reported
from the first frame in its CRF phase at which a finger of another hand is in a reported phase
with the same object (the taker grasps a part the giver holds still; it moves only once the
giver lets go);

where L is the model's smoothing lag: the decision for frame d is taken at frame d + L, so the
lag's look-ahead is used and a normal grasp (the part lifts within a second) is reported from
its first frame. A hand resting next to a part it released is never confirmed; a phase whose
object stays still for longer than `still_release_s` ends (dated to the last motion plus that
time, at most). Both are causal at the decision frame, so the live tracker and the offline
analysis give the same states (`StillnessGate` frame by frame, `gate_still_phases` for a
whole recording; tested equal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray


@dataclass(frozen=True)
class StillnessSettings:
    motion_speed_m_s: float = 0.05  # the object "moves" above this speed ...
    motion_window_s: float = 0.1  # ... measured over this window
    confirm_motion_m: float = 0.015  # a phase needs the object this far from its start
    still_release_s: float = 4.0  # a phase ends after this long without object motion


@dataclass(frozen=True)
class GateFrames:
    """The settings in frames at one rate."""

    lag: int
    motion_window: int
    still_release: int
    motion_step_m: float
    confirm_motion_m: float

    @classmethod
    def at_rate(cls, settings: StillnessSettings, rate_hz: float, lag: int) -> GateFrames:
        window = max(1, round(settings.motion_window_s * rate_hz))
        return cls(
            lag=lag,
            motion_window=window,
            still_release=max(0, round(settings.still_release_s * rate_hz)),
            motion_step_m=settings.motion_speed_m_s * window / rate_hz,
            confirm_motion_m=settings.confirm_motion_m,
        )


def moving_frames(positions: FloatArray, valid: BoolArray, window: int, step_m: float) -> BoolArray:
    """(Q, T): the object moved more than step_m since `window` frames earlier (both seen)."""
    moving = np.zeros(valid.shape, dtype=bool)
    if valid.shape[1] > window:
        moved = np.linalg.norm(positions[:, window:] - positions[:, :-window], axis=-1)
        moving[:, window:] = (moved > step_m) & valid[:, window:] & valid[:, :-window]
    return moving


def other_hand_pairs(object_of_pair: np.ndarray, hand_of_pair: np.ndarray) -> BoolArray:
    """(P, P): pair p' has the same object as p and another finger (of any hand)."""
    same_object = object_of_pair[:, None] == object_of_pair[None, :]
    return np.asarray(same_object & ~np.eye(len(object_of_pair), dtype=bool))


def gate_still_phases(
    decided: BoolArray,
    object_of_pair: np.ndarray,
    hand_of_pair: np.ndarray,
    positions: FloatArray,
    valid: BoolArray,
    frames: GateFrames,
) -> BoolArray:
    """Gated states (P, T) of CRF decisions (P, T) (decision of frame d, known at d + lag) for
    pairs whose object is row object_of_pair[p] of positions (Q, T, 3) / valid (Q, T) and
    whose finger belongs to hand hand_of_pair[p]."""
    n_pairs, n_frames = decided.shape
    if n_frames == 0:
        return np.zeros_like(decided)
    confirmed, recent = _confirmed_and_recent(decided, object_of_pair, positions, valid, frames)
    moved = decided & confirmed & recent
    # Hand-overs: held by another hand in a reported phase, since the CRF phase began.
    # (A float product: BLAS, exact for these 0/1 sums; an integer one is 10x slower.)
    others = other_hand_pairs(object_of_pair, hand_of_pair).astype(np.float64)
    held_by_other = (others @ moved.astype(np.float64)) > 0.5
    index = np.arange(n_frames)
    rising = decided & ~np.concatenate([np.zeros((n_pairs, 1), bool), decided[:, :-1]], axis=1)
    segment_start = np.maximum.accumulate(np.where(rising, index, -1), axis=1)
    last_held = np.maximum.accumulate(np.where(held_by_other & decided, index, -1), axis=1)
    held_since_start = last_held >= segment_start
    return np.asarray(decided & recent & (confirmed | held_since_start))


def _confirmed_and_recent(
    decided: BoolArray,
    object_of_pair: np.ndarray,
    positions: FloatArray,
    valid: BoolArray,
    frames: GateFrames,
) -> tuple[BoolArray, BoolArray]:
    """Per pair and frame (P, T): the CRF phase is confirmed / its object recently moving."""
    n_pairs, n_frames = decided.shape
    out = np.zeros_like(decided)
    moving = moving_frames(positions, valid, frames.motion_window, frames.motion_step_m)
    index = np.arange(n_frames)
    last_moving = np.maximum.accumulate(np.where(moving, index, -(10**12)), axis=1)
    seen_to = np.minimum(index + frames.lag, n_frames - 1)  # the newest frame known at d
    recent = last_moving[:, seen_to] >= index - frames.still_release  # (Q, T)
    object_of_pair = np.asarray(object_of_pair, dtype=np.int64)
    pad = np.zeros((n_pairs, 1), dtype=np.int8)
    edges = np.diff(np.concatenate([pad, decided.astype(np.int8), pad], axis=1), axis=1)
    for p in range(n_pairs):
        q = int(object_of_pair[p])
        starts = np.flatnonzero(edges[p] == 1)
        ends = np.flatnonzero(edges[p] == -1) - 1
        for s, e in zip(starts, ends, strict=True):
            last = min(e + frames.lag, n_frames - 1)
            seen = np.flatnonzero(valid[q, s : last + 1])
            if seen.size == 0:
                continue
            first = s + int(seen[0])
            distance = np.linalg.norm(positions[q, s : last + 1] - positions[q, first], axis=-1)
            distance[~valid[q, s : last + 1]] = 0.0
            farthest = np.maximum.accumulate(distance)  # over [s, s + k]
            known = seen_to[s : e + 1] - s
            out[p, s : e + 1] = farthest[known] > frames.confirm_motion_m
    return out, recent[object_of_pair]


class StillnessGate:
    """`gate_still_phases` one frame at a time: call `update` once per frame t with the CRF
    decisions of frame t - lag (None before the first decided frame) and the objects'
    positions / valid flags of frame t; returns the gated states of frame t - lag."""

    def __init__(
        self,
        object_of_pair: np.ndarray,
        hand_of_pair: np.ndarray,
        n_objects: int,
        frames: GateFrames,
    ):
        self.object_of_pair = np.asarray(object_of_pair, dtype=np.int64)
        self._others = other_hand_pairs(self.object_of_pair, np.asarray(hand_of_pair))
        self._others_float = self._others.astype(np.float64)  # BLAS product, exact for 0/1
        self.frames = frames
        depth = max(frames.lag, frames.motion_window) + 1
        self._depth = depth
        self._positions = np.zeros((depth, n_objects, 3))
        self._valid = np.zeros((depth, n_objects), dtype=bool)
        self._last_moving = np.full(n_objects, -(10**12), dtype=np.int64)
        n_pairs = len(self.object_of_pair)
        self._in_phase = np.zeros(n_pairs, dtype=bool)
        self._origin = np.full((n_pairs, 3), np.nan)
        self._farthest = np.zeros(n_pairs)
        self._held_by_other = np.zeros(n_pairs, dtype=bool)
        self.t = 0

    def update(
        self, decided: BoolArray | None, positions: FloatArray, valid: BoolArray
    ) -> BoolArray:
        t, frames, depth = self.t, self.frames, self._depth
        slot = t % depth
        self._positions[slot] = positions
        self._valid[slot] = valid
        if t >= frames.motion_window:
            old = (t - frames.motion_window) % depth
            moved = np.linalg.norm(positions - self._positions[old], axis=-1)
            moving = (moved > frames.motion_step_m) & valid & self._valid[old]
            self._last_moving[moving] = t
        self.t += 1
        n_pairs = len(self.object_of_pair)
        if decided is None:
            return np.zeros(n_pairs, dtype=bool)
        d = t - frames.lag
        q = self.object_of_pair
        starting = decided & ~self._in_phase
        if starting.any():
            slots = np.arange(d, t + 1) % depth
            for p in np.flatnonzero(starting):
                self._start(int(p), slots)
        for p in np.flatnonzero(decided & self._in_phase):
            self._extend(int(p), slot)
        self._in_phase = np.asarray(decided, dtype=bool).copy()
        confirmed = self._farthest > frames.confirm_motion_m
        recent = self._last_moving[q] >= d - frames.still_release
        moved = self._in_phase & confirmed & recent
        held = (self._others_float @ moved.astype(np.float64)) > 0.5
        self._held_by_other |= self._in_phase & held
        return np.asarray(self._in_phase & recent & (confirmed | self._held_by_other))

    def _start(self, p: int, slots: np.ndarray) -> None:
        """A new CRF phase at d: its origin is the object's first seen position in [d, t]
        (ring `slots`), and the farthest it has been from there since."""
        q = self.object_of_pair[p]
        self._held_by_other[p] = False
        self._farthest[p] = 0.0
        seen = slots[self._valid[slots, q]]
        if seen.size == 0:
            self._origin[p] = np.nan
            return
        self._origin[p] = self._positions[seen[0], q]
        distances = np.linalg.norm(self._positions[seen, q] - self._origin[p], axis=-1)
        self._farthest[p] = float(distances.max())

    def _extend(self, p: int, ring_slot: int) -> None:
        q = self.object_of_pair[p]
        if not self._valid[ring_slot, q]:
            return
        position = self._positions[ring_slot, q]
        if np.isnan(self._origin[p, 0]):
            self._origin[p] = position
            return
        distance = float(np.linalg.norm(position - self._origin[p]))
        self._farthest[p] = max(self._farthest[p], distance)
