"""The rigid attachment tracker over a whole recording at once: the same phases, constraint
sums and publications as feeding `phases.attachment.RigidAttachmentTracker` frame by frame,
without a Python step per frame.

The tracker is a recursion along each pair's frames (a run's mean decides which frame is
inside, the inside frames change the mean), so it has no vectorised form over frames; but the
pairs are independent of each other. `attachment_history` runs the tracker's one compiled step
in a compiled loop over each pair's frames (`phases.attachment.track_pairs`) and records which
frames were inside (and added flipped, q ~ -q), where runs began and where phases started and
ended; the constraint estimates published along the way are rebuilt from the inside frames by
the same in-order sums as the tracker's (`history_snapshots`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.types import BoolArray, ConstraintEstimate, FloatArray
from interaction_segmenter.phases.attachment import (
    PHASE_ENDS,
    PHASE_STARTS,
    AttachmentSettingsFrames,
    AttachmentState,
    run_sums,
    track_pairs,
)
from interaction_segmenter.phases.constraints import ConstraintAccumulator, assembly_order

IntArray = NDArray[np.int64]


@dataclass
class AttachmentHistory:
    """What the tracker did at every frame of a recording, for Q object pairs and T frames."""

    in_phase: BoolArray  # (Q, T) after frame t's update (the tracker's `in_phase`)
    established: BoolArray  # (Q, T) a phase started at frame t
    updated: BoolArray  # (Q, T) frame t was added to a phase's sums (inside & in phase)
    intervals: list[list[tuple[float, float]]]  # per pair: finished and ongoing phases
    first_phase: FloatArray  # (Q,) start of the first phase (NaN: none)
    # Per pair, its phases as (first frame of the run, frame the phase started, last frame in
    # phase): the constraint of frame t in [started, last] sums the run's inside frames <= t.
    phase_runs: list[list[tuple[int, int, int]]] = field(default_factory=list)
    inside: BoolArray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    flipped: BoolArray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    signal: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 7)))  # relative poses


def attachment_history(
    seen: BoolArray,
    relative_signal: FloatArray,
    body_positions: FloatArray,
    body_a: IntArray,
    body_b: IntArray,
    times: FloatArray,
    settings: AttachmentSettingsFrames,
) -> AttachmentHistory:
    """The tracker fed frames 0..T-1 of pairs seen (Q, T) with relative poses (Q, T, 7)
    [position, quaternion] of bodies body_a / body_b (Q,) whose positions are (B, T, 3)."""
    n_pairs, n_frames = seen.shape
    inside = np.zeros((n_pairs, n_frames), dtype=bool)
    flipped = np.zeros((n_pairs, n_frames), dtype=bool)
    run_begins = np.zeros((n_pairs, n_frames), dtype=bool)
    phase_change = np.zeros((n_pairs, n_frames), dtype=np.int8)
    track_pairs(
        np.ascontiguousarray(seen, dtype=np.bool_),
        np.ascontiguousarray(relative_signal, dtype=np.float64),
        np.ascontiguousarray(body_positions, dtype=np.float64),
        np.asarray(body_a, dtype=np.int64),
        np.asarray(body_b, dtype=np.int64),
        settings.kernel_arguments(),
        AttachmentState.empty(n_pairs).arrays(),
        inside,
        flipped,
        run_begins,
        phase_change,
    )
    return _history(relative_signal, times, inside, flipped, run_begins, phase_change)


def _history(
    signal: FloatArray,
    times: FloatArray,
    inside: BoolArray,
    flipped: BoolArray,
    run_begins: BoolArray,
    phase_change: NDArray[np.int8],
) -> AttachmentHistory:
    """The history of the frames the loop recorded."""
    last = inside.shape[1] - 1
    phase_runs: list[list[tuple[int, int, int]]] = []
    for k in range(inside.shape[0]):
        begins = np.flatnonzero(run_begins[k])
        starts = np.flatnonzero(phase_change[k] == PHASE_STARTS).tolist()
        ends = np.flatnonzero(phase_change[k] == PHASE_ENDS).tolist()
        ends += [last + 1] * (len(starts) - len(ends))  # a phase still going at the end
        firsts = begins[np.searchsorted(begins, starts, side="right") - 1].tolist()
        phase_runs.append(
            [
                (first, started, end - 1)
                for first, started, end in zip(firsts, starts, ends, strict=True)
            ]
        )
    in_phase = np.cumsum(phase_change, axis=1, dtype=np.int8) > 0
    intervals = [
        [
            (float(times[first]), float(times[np.flatnonzero(inside[k, : end + 1])[-1]]))
            for first, _, end in runs
        ]
        for k, runs in enumerate(phase_runs)
    ]
    first_phase = np.array([float(times[runs[0][0]]) if runs else np.nan for runs in phase_runs])
    return AttachmentHistory(
        in_phase=in_phase,
        established=phase_change > 0,
        updated=inside & in_phase,
        intervals=intervals,
        first_phase=first_phase,
        phase_runs=phase_runs,
        inside=inside,
        flipped=flipped,
        signal=signal,
    )


def history_snapshots(
    history: AttachmentHistory,
    parents: list[str],
    children: list[str],
    times: FloatArray,
    frames: list[int],
) -> list[list[ConstraintEstimate]]:
    """The tracker's `estimates()` after each of `frames` (increasing): the pairs in a phase
    then, by the start of their phase, from the in-order sums of their run's inside frames."""
    wanted: dict[tuple[int, int], int] = {}  # (pair, frame) -> row of the sums below
    jobs: list[tuple[int, int, list[int]]] = []
    for k, runs in enumerate(history.phase_runs):
        for first, started, last in runs:
            needed = [f for f in frames if started <= f <= last]
            if needed:
                jobs.append((k, first, needed))
    counts: list[int] = []
    sums: list[FloatArray] = []
    for k, first, needed in jobs:
        run_sums = _run_sums(history, k, first, needed)
        for frame, values in zip(needed, run_sums, strict=True):
            wanted[k, frame] = len(counts)
            counts.append(int(values[0]))
            sums.append(values[1:])
    out = []
    accumulator = ConstraintAccumulator(parents, children)
    for frame in frames:
        current = np.flatnonzero(history.in_phase[:, frame])
        starts = np.array([times[_run_of(history, int(k), frame)] for k in current])
        order = current[np.argsort(starts, kind="stable")] if current.size else current
        estimates = []
        for k in order.tolist():
            row = wanted[k, frame]
            values = sums[row]
            accumulator.count[k] = counts[row]
            accumulator.sum_translation[k] = values[:3]
            accumulator.sum_squared_norm[k] = values[3]
            accumulator.sum_outer[k] = values[4:].reshape(4, 4)
            accumulator.time_established[k] = times[_run_of(history, k, frame)]
            estimates.append(accumulator.estimate(k))
        out.append(estimates)
    return out


def _run_of(history: AttachmentHistory, pair: int, frame: int) -> int:
    """The first frame of the pair's phase run that holds `frame`."""
    for first, started, last in history.phase_runs[pair]:
        if started <= frame <= last:
            return first
    raise ValueError(f"pair {pair} is not in a phase at frame {frame}")


def _run_sums(
    history: AttachmentHistory,
    pair: int,
    first: int,
    needed: list[int],
) -> list[FloatArray]:
    """[count, sum p (3), sum |p|^2, sum q q^T (16)] over the run's inside frames up to each
    frame of `needed`, added frame by frame by the tracker's own code (`run_sums`), so the
    numbers are the tracker's."""
    out = np.zeros((len(needed), 21))
    run_sums(
        history.signal[pair],
        history.inside[pair],
        history.flipped[pair],
        first,
        np.asarray(needed, dtype=np.int64),
        out,
    )
    return list(out)


def publication_updates(
    history: AttachmentHistory,
    object_names: list[tuple[str, str]],
    objects: tuple[str, ...] | list[str],
    times: FloatArray,
    due: list[int],
) -> list[tuple[int, list[ConstraintEstimate], list[str]]]:
    """(frame, estimates, assembly order) at each publication frame."""
    snapshots = history_snapshots(
        history,
        [a for a, _ in object_names],
        [b for _, b in object_names],
        times,
        due,
    )
    first_started = np.array(
        [runs[0][1] if runs else np.iinfo(np.int64).max for runs in history.phase_runs]
    )
    out = []
    for frame, estimates in zip(due, snapshots, strict=True):
        first = np.where(first_started <= frame, history.first_phase, np.nan)
        out.append((frame, estimates, assembly_order(objects, object_names, first)))
    return out
