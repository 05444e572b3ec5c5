"""Still hands (phases.stillness): the batch gate equals the streaming one and a vectorised
form of its rules (written here from the module's definition, over whole recordings), and
stillness alone keeps no phase alive (closed-form cases)."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.phases.stillness import (
    GateFrames,
    StillnessGate,
    StillnessSettings,
    gate_still_phases,
)

RATE = 50.0


def _moving_frames(
    positions: FloatArray, valid: BoolArray, window: int, step_m: float
) -> BoolArray:
    """(Q, T): the object moved more than step_m since `window` frames earlier (both seen)."""
    moving = np.zeros(valid.shape, dtype=bool)
    if valid.shape[1] > window:
        moved = np.linalg.norm(positions[:, window:] - positions[:, :-window], axis=-1)
        moving[:, window:] = (moved > step_m) & valid[:, window:] & valid[:, :-window]
    return moving


def _other_pairs(object_of_pair: np.ndarray, hand_of_pair: np.ndarray) -> BoolArray:
    """(P, P): pair p' has the same object as p and another finger (of any hand)."""
    same_object = object_of_pair[:, None] == object_of_pair[None, :]
    return np.asarray(same_object & ~np.eye(len(object_of_pair), dtype=bool))


def vectorised_gate(
    decided: BoolArray,
    object_of_pair: np.ndarray,
    hand_of_pair: np.ndarray,
    positions: FloatArray,
    valid: BoolArray,
    frames: GateFrames,
) -> BoolArray:
    """The gate's rules as array operations over a whole recording (an independent form: a
    running maximum per phase for "confirmed", the newest motion known at d + lag for
    "recently moving", the first frame held by another finger for hand-overs)."""
    n_pairs, n_frames = decided.shape
    if n_frames == 0:
        return np.zeros_like(decided)
    confirmed, recent = _confirmed_and_recent(decided, object_of_pair, positions, valid, frames)
    moved = decided & confirmed & recent
    # Hand-overs: held by another hand in a reported phase, since the CRF phase began.
    # (A float product: BLAS, exact for these 0/1 sums; an integer one is 10x slower.)
    others = _other_pairs(object_of_pair, hand_of_pair).astype(np.float64)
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
    moving = _moving_frames(positions, valid, frames.motion_window, frames.motion_step_m)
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


def _streamed(decided, object_of_pair, hand_of_pair, positions, valid, frames):
    gate = StillnessGate(object_of_pair, hand_of_pair, positions.shape[0], frames)
    n_frames = decided.shape[1]
    out = np.zeros_like(decided)
    for t in range(n_frames):
        d = t - frames.lag
        states = gate.update(decided[:, d] if d >= 0 else None, positions[:, t], valid[:, t])
        if d >= 0:
            out[:, d] = states
    return out


@pytest.mark.parametrize("lag", [0, 3, 25])
def test_batch_gate_equals_streaming_gate(lag: int) -> None:
    rng = np.random.default_rng(lag)
    n_objects, n_frames = 3, 600
    # Objects that rest and move in bursts; phases decided at random; gaps in the tracking.
    steps = rng.normal(0.0, 0.004, (n_objects, n_frames, 3)) * (
        rng.random((n_objects, n_frames, 1)) < 0.2
    )
    positions = np.cumsum(steps, axis=1)
    valid = rng.random((n_objects, n_frames)) > 0.1
    object_of_pair = np.array([0, 1, 2, 0, 1])
    decided = np.repeat(rng.random((5, n_frames // 20)) < 0.6, 20, axis=1)
    frames = GateFrames.at_rate(StillnessSettings(still_release_s=0.5), RATE, lag)
    decided[:, n_frames - lag :] = False  # never decided (as analyze_tracks has it)
    hand_of_pair = np.array([0, 0, 1, 1, 1])
    batch = gate_still_phases(decided, object_of_pair, hand_of_pair, positions, valid, frames)
    streamed = _streamed(decided, object_of_pair, hand_of_pair, positions, valid, frames)
    assert batch.any() and not batch.all()
    assert np.array_equal(batch[:, : n_frames - lag], streamed[:, : n_frames - lag])
    assert np.array_equal(
        batch, vectorised_gate(decided, object_of_pair, hand_of_pair, positions, valid, frames)
    )


@pytest.mark.parametrize("lag", [0, 4, 30])
def test_gate_equals_its_vectorised_form_with_decisions_to_the_end(lag: int) -> None:
    """The exact decoders decide the last lag frames too: the gate then sees the frames
    there are. Hand-overs between many fingers of two hands on two objects."""
    rng = np.random.default_rng(100 + lag)
    n_objects, n_frames = 2, 800
    steps = rng.normal(0.0, 0.003, (n_objects, n_frames, 3)) * (
        rng.random((n_objects, n_frames, 1)) < 0.3
    )
    positions = np.cumsum(steps, axis=1)
    valid = rng.random((n_objects, n_frames)) > 0.15
    object_of_pair = np.array([0, 0, 0, 1, 1, 0, 1])
    hand_of_pair = np.array([0, 0, 0, 0, 0, 1, 1])
    decided = np.repeat(rng.random((7, n_frames // 16)) < 0.5, 16, axis=1)
    frames = GateFrames.at_rate(StillnessSettings(still_release_s=0.4), RATE, lag)
    gated = gate_still_phases(decided, object_of_pair, hand_of_pair, positions, valid, frames)
    want = vectorised_gate(decided, object_of_pair, hand_of_pair, positions, valid, frames)
    assert gated.any() and not gated.all() and (gated != decided).any()
    assert np.array_equal(gated, want)


def test_a_phase_over_a_still_object_is_never_reported() -> None:
    n_frames = 1000  # 20 s at 50 Hz, the object resting (1 mm noise), the CRF "in a phase"
    positions = np.random.default_rng(1).normal(0.0, 0.0005, (1, n_frames, 3))
    decided = np.zeros((1, n_frames), dtype=bool)
    decided[0, 100:900] = True
    frames = GateFrames.at_rate(StillnessSettings(), RATE, lag=50)
    gated = gate_still_phases(
        decided, np.array([0]), np.array([0]), positions, np.ones((1, n_frames), bool), frames
    )
    assert not gated.any()


def test_a_phase_ends_when_its_object_has_been_still_for_the_release_time() -> None:
    n_frames, lag = 1500, 50
    settings = StillnessSettings(still_release_s=4.0)
    positions = np.zeros((1, n_frames, 3))
    # Carried 0.2 m between frames 200 and 300 (0.1 m/s), then resting.
    positions[0, 200:300, 0] = np.linspace(0.0, 0.2, 100)
    positions[0, 300:, 0] = 0.2
    decided = np.zeros((1, n_frames), dtype=bool)
    decided[0, 190:1300] = True  # the CRF holds the phase through 20 s of stillness
    frames = GateFrames.at_rate(settings, RATE, lag)
    gated = gate_still_phases(
        decided, np.array([0]), np.array([0]), positions, np.ones((1, n_frames), bool), frames
    )
    on = np.flatnonzero(gated[0])
    # Confirmed from its first frame (the lag sees the carry begin within 1 s), kept while the
    # object moved within the last 4 s. Moving = more than 0.05 m/s x 0.1 s = 5 mm over 5
    # frames; the carry steps 0.2 / 99 m a frame, so the last frame t with
    # x(t) - x(t - 5) > 5 mm is 301 (x(301) - x(296) = 3 steps = 6.1 mm; at 302: 4.0 mm).
    assert on[0] == 190
    assert on[-1] == 301 + round(4.0 * RATE)
    assert np.all(np.diff(on) == 1)


def test_a_hand_over_is_confirmed_by_the_giver() -> None:
    """(Any other finger in a reported phase with the object confirms, of either hand.)"""
    # Object carried by hand 0 (frames 100-200), held still in the air, taken by hand 1 at
    # frame 400, which carries it on only from frame 600 (the giver lets go first).
    n_frames, lag = 900, 50
    positions = np.zeros((1, n_frames, 3))
    positions[0, 100:200, 0] = np.linspace(0.0, 0.2, 100)
    positions[0, 200:600, 0] = 0.2
    positions[0, 600:700, 0] = np.linspace(0.2, 0.4, 100)
    positions[0, 700:, 0] = 0.4
    decided = np.zeros((2, n_frames), dtype=bool)
    decided[0, 90:480] = True  # giver
    decided[1, 400:720] = True  # taker
    frames = GateFrames.at_rate(StillnessSettings(still_release_s=8.0), RATE, lag)
    valid = np.ones((1, n_frames), bool)
    gated = gate_still_phases(decided, np.array([0, 0]), np.array([0, 1]), positions, valid, frames)
    assert np.array_equal(gated[0], decided[0])
    assert np.flatnonzero(gated[1])[0] == 400  # from the grasp, not from the carry at 600
    alone = gate_still_phases(decided[1:], np.array([0]), np.array([1]), positions, valid, frames)
    assert np.flatnonzero(alone[0])[0] > 400  # without the giver: only once it is carried
