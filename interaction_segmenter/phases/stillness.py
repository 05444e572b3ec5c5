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
time, at most). Both are causal at the decision frame.

The gate has one implementation, `_gate_step` (one frame, every pair, compiled by numba), with
its state in plain arrays (`_GateState`): the live tracker calls it once per frame
(`StillnessGate`), the offline analysis in a compiled loop over the frames of a recording
(`gate_still_phases`), so the two give the same states (tested, and against a vectorised
form of the rules above).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, FloatArray

KernelSettings = tuple[int, int, float, int, float]  # `GateFrames.kernel_arguments()`
GateArrays = tuple[np.ndarray, ...]  # `_GateState.arrays()`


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

    def kernel_arguments(self) -> KernelSettings:
        """(lag, motion window, motion step, still release, confirm motion) for the steps."""
        return (
            int(self.lag),
            int(self.motion_window),
            float(self.motion_step_m),
            int(self.still_release),
            float(self.confirm_motion_m),
        )


@dataclass
class _GateState:
    """The gate's state: the objects' last frames (a ring of `depth`), the frame each object
    last moved, and per pair its CRF phase's origin, farthest distance from it and whether
    another finger held the object in a reported phase since it began."""

    positions: FloatArray  # (depth, Q, 3)
    valid: BoolArray  # (depth, Q)
    last_moving: np.ndarray  # (Q,) int64
    in_phase: BoolArray  # (P,)
    origin: FloatArray  # (P, 3) NaN: not seen since the phase began
    farthest: FloatArray  # (P,)
    held_by_other: BoolArray  # (P,)
    moved_on_object: np.ndarray  # (Q,) int64 scratch

    @classmethod
    def empty(cls, n_pairs: int, n_objects: int, frames: GateFrames) -> _GateState:
        depth = max(frames.lag, frames.motion_window) + 1
        return cls(
            positions=np.zeros((depth, n_objects, 3)),
            valid=np.zeros((depth, n_objects), dtype=np.bool_),
            last_moving=np.full(n_objects, -(10**12), dtype=np.int64),
            in_phase=np.zeros(n_pairs, dtype=np.bool_),
            origin=np.full((n_pairs, 3), np.nan),
            farthest=np.zeros(n_pairs),
            held_by_other=np.zeros(n_pairs, dtype=np.bool_),
            moved_on_object=np.zeros(n_objects, dtype=np.int64),
        )

    def arrays(self) -> GateArrays:
        """The arrays in the compiled steps' order."""
        return (
            self.positions,
            self.valid,
            self.last_moving,
            self.in_phase,
            self.origin,
            self.farthest,
            self.held_by_other,
            self.moved_on_object,
        )


@compiled
def _distance(a: FloatArray, b: FloatArray) -> float:
    dx, dy, dz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return float(np.sqrt(dx * dx + dy * dy + dz * dz))


@compiled
def _add_frame(
    t: int,
    positions: FloatArray,
    valid: BoolArray,
    settings: KernelSettings,
    state: GateArrays,
) -> None:
    """Frame t of the objects (Q, 3) / (Q,) into the ring, and which of them moved more than
    the motion step since `window` frames earlier (both seen)."""
    _, window, step_m, _, _ = settings
    ring_positions, ring_valid, last_moving = state[0], state[1], state[2]
    depth = ring_valid.shape[0]
    slot = t % depth
    for q in range(valid.shape[0]):
        for i in range(3):
            ring_positions[slot, q, i] = positions[q, i]
        ring_valid[slot, q] = valid[q]
    if t < window:
        return
    old = (t - window) % depth
    for q in range(valid.shape[0]):
        seen = valid[q] and ring_valid[old, q]
        if seen and _distance(ring_positions[slot, q], ring_positions[old, q]) > step_m:
            last_moving[q] = t


@compiled
def _gate_step(
    decided: BoolArray,
    d: int,
    newest: int,
    extend: bool,
    object_of_pair: np.ndarray,
    settings: KernelSettings,
    state: GateArrays,
    out: BoolArray,
) -> None:
    """The gated states of frame d from the CRF decisions of frame d (P,), with the objects'
    frames up to `newest` in the ring (`extend`: frame `newest` is new since the previous
    decision, and continuing phases take it into their farthest distance)."""
    _, _, _, still_release, confirm_m = settings
    ring_positions, ring_valid, last_moving, in_phase = state[0], state[1], state[2], state[3]
    origin, farthest, held_by_other, moved_on_object = state[4], state[5], state[6], state[7]
    depth = ring_valid.shape[0]
    n_pairs = decided.shape[0]
    for p in range(n_pairs):
        q = object_of_pair[p]
        if decided[p] and not in_phase[p]:
            # A new CRF phase at d: its origin is the object's first seen position in
            # [d, newest], its farthest distance from there since.
            held_by_other[p] = False
            farthest[p] = 0.0
            origin[p, 0] = np.nan
            for frame in range(d, newest + 1):
                slot = frame % depth
                if not ring_valid[slot, q]:
                    continue
                if np.isnan(origin[p, 0]):
                    for i in range(3):
                        origin[p, i] = ring_positions[slot, q, i]
                farthest[p] = max(farthest[p], _distance(ring_positions[slot, q], origin[p]))
        elif decided[p] and extend:
            slot = newest % depth
            if ring_valid[slot, q]:
                if np.isnan(origin[p, 0]):
                    for i in range(3):
                        origin[p, i] = ring_positions[slot, q, i]
                else:
                    farthest[p] = max(farthest[p], _distance(ring_positions[slot, q], origin[p]))
        in_phase[p] = decided[p]
    # Held by another finger (of any hand) of the same object in a reported phase.
    moved_on_object[:] = 0
    for p in range(n_pairs):
        q = object_of_pair[p]
        recent = last_moving[q] >= d - still_release
        out[p] = recent  # kept for the vote below
        if in_phase[p] and farthest[p] > confirm_m and recent:
            moved_on_object[q] += 1
    for p in range(n_pairs):
        q = object_of_pair[p]
        confirmed = farthest[p] > confirm_m
        moved = in_phase[p] and confirmed and out[p]
        if in_phase[p] and moved_on_object[q] - (1 if moved else 0) > 0:
            held_by_other[p] = True
        out[p] = in_phase[p] and out[p] and (confirmed or held_by_other[p])


@compiled
def _gate_frames(
    decided: BoolArray,
    positions: FloatArray,
    valid: BoolArray,
    object_of_pair: np.ndarray,
    settings: KernelSettings,
    state: GateArrays,
    gated: BoolArray,
) -> None:
    """The step over a recording: frame t added, frame t - lag decided; then the last lag
    frames decided with the frames there are."""
    lag = settings[0]
    n_frames = decided.shape[1]
    out = np.zeros(decided.shape[0], dtype=np.bool_)
    for t in range(n_frames):
        _add_frame(t, positions[:, t], valid[:, t], settings, state)
        d = t - lag
        if d < 0:
            continue
        _gate_step(decided[:, d], d, t, True, object_of_pair, settings, state, out)
        gated[:, d] = out
    for d in range(max(n_frames - lag, 0), n_frames):
        _gate_step(decided[:, d], d, n_frames - 1, False, object_of_pair, settings, state, out)
        gated[:, d] = out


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
    whose finger belongs to hand hand_of_pair[p] (a finger of any other hand, or another
    finger of the same one, holding the object counts as another finger)."""
    n_pairs, n_frames = decided.shape
    gated = np.zeros((n_pairs, n_frames), dtype=np.bool_)
    if n_frames == 0:
        return gated
    _gate_frames(
        np.ascontiguousarray(decided, dtype=np.bool_),
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(valid, dtype=np.bool_),
        np.asarray(object_of_pair, dtype=np.int64),
        frames.kernel_arguments(),
        _GateState.empty(n_pairs, positions.shape[0], frames).arrays(),
        gated,
    )
    return gated


class StillnessGate:
    """The gate one frame at a time: call `update` once per frame t with the CRF decisions of
    frame t - lag (None before the first decided frame) and the objects' positions / valid
    flags of frame t; returns the gated states of frame t - lag."""

    def __init__(
        self,
        object_of_pair: np.ndarray,
        hand_of_pair: np.ndarray,
        n_objects: int,
        frames: GateFrames,
    ):
        self.object_of_pair = np.asarray(object_of_pair, dtype=np.int64)
        self.frames = frames
        self.state = _GateState.empty(len(self.object_of_pair), n_objects, frames)
        self._settings = frames.kernel_arguments()
        self._arrays = self.state.arrays()
        self._out = np.zeros(len(self.object_of_pair), dtype=np.bool_)
        self.t = 0

    def update(
        self, decided: BoolArray | None, positions: FloatArray, valid: BoolArray
    ) -> BoolArray:
        t, frames = self.t, self.frames
        _add_frame(
            t,
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(valid, dtype=np.bool_),
            self._settings,
            self._arrays,
        )
        self.t += 1
        if decided is None:
            return np.zeros(len(self.object_of_pair), dtype=bool)
        _gate_step(
            np.ascontiguousarray(decided, dtype=np.bool_),
            t - frames.lag,
            t,
            True,
            self.object_of_pair,
            self._settings,
            self._arrays,
            self._out,
        )
        return self._out.copy()


def warm_up() -> None:
    """Compile, or load from numba's cache, the live steps (one frame of one pair)."""
    frames = GateFrames(
        lag=0, motion_window=1, still_release=1, motion_step_m=0.1, confirm_motion_m=0.1
    )
    gate = StillnessGate(np.zeros(1, np.int64), np.zeros(1, np.int64), 1, frames)
    gate.update(np.ones(1, bool), np.zeros((1, 3)), np.ones(1, bool))
