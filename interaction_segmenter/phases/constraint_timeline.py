"""Constraint estimates as they stood at chosen frames of a whole recording (offline).

The live node publishes the current constraints when one is established and then at most
once per period while the estimates improve (`PublicationSchedule`). `analyze` writes the
same snapshots (`ConstraintUpdate`) into results.mcap. Summing every frame into a
`ConstraintAccumulator` one at a time would cost a Python loop over the recording, so the
frames between two snapshots are added as one block of sums (the accumulator's statistics
are plain sums, so this gives the same numbers). In 'rigid' object mode the analysis feeds
its attachment tracker frame by frame and takes the snapshots from it instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.types import BoolArray, ConstraintEstimate, FloatArray
from interaction_segmenter.phases.constraints import ConstraintAccumulator


@dataclass(frozen=True)
class ConstraintUpdate:
    """One publication of the current constraints (what the node sends on `constraints`)."""

    stamp: float  # the frame at which it is published
    estimates: list[ConstraintEstimate]
    assembly_order: list[str]


class PublicationSchedule:
    """When the current constraints go out: at once when one is established, otherwise at
    most once per `period_s` while the estimates change (the live node's rule)."""

    def __init__(self, period_s: float) -> None:
        self.period_s = float(period_s)
        self.last = -np.inf
        self.dirty = False  # estimates changed since the last publication

    def due(self, stamp: float, established: bool, updated: bool) -> bool:
        self.dirty |= updated or established
        if established or (self.dirty and stamp - self.last >= self.period_s):
            self.last = float(stamp)
            self.dirty = False
            return True
        return False


def publication_frames(times: FloatArray, in_phase: BoolArray, period_s: float) -> NDArray[np.intp]:
    """Frames at which the live node publishes constraints, for in_phase (Q, T) whose frame t
    reaches the accumulator at times[t] (with a smoothing lag: the stamps of the later frames)."""
    if in_phase.size == 0 or len(times) == 0:
        return np.zeros(0, dtype=np.intp)
    first = np.asarray(np.where(in_phase.any(axis=1), np.argmax(in_phase, axis=1), -1), np.intp)
    established = np.zeros(len(times), dtype=bool)
    established[first[first >= 0]] = True
    updated: BoolArray = np.asarray(in_phase.any(axis=0), dtype=bool)
    schedule = PublicationSchedule(period_s)
    frames = [
        int(t)
        for t in range(len(times))
        if schedule.due(float(times[t]), bool(established[t]), bool(updated[t]))
    ]
    return np.asarray(frames, dtype=np.intp)


def constraint_snapshots(
    parents: Sequence[str],
    children: Sequence[str],
    times: FloatArray,
    in_phase: BoolArray,
    relative_positions: FloatArray,
    relative_quaternions: FloatArray,
    frames: Sequence[int] | NDArray[np.intp],
) -> list[list[ConstraintEstimate]]:
    """For each frame in `frames` (increasing), the estimates from frames 0..frame inclusive.

    in_phase (Q, T), relative_positions (Q, T, 3), relative_quaternions (Q, T, 4).
    """
    accumulator = ConstraintAccumulator(parents, children)
    norms = np.linalg.norm(relative_quaternions, axis=-1, keepdims=True)
    unit = np.divide(
        relative_quaternions, norms, out=np.zeros_like(relative_quaternions), where=norms > 0
    )
    snapshots: list[list[ConstraintEstimate]] = []
    start = 0
    for frame in frames:
        stop = int(frame) + 1
        weight = in_phase[:, start:stop].astype(np.float64)
        block_pos = relative_positions[:, start:stop]
        block_quat = unit[:, start:stop]
        accumulator.count += in_phase[:, start:stop].sum(axis=1)
        accumulator.sum_translation += np.einsum("qt,qtd->qd", weight, block_pos)
        accumulator.sum_squared_norm += np.einsum("qt,qt->q", weight, np.sum(block_pos**2, axis=-1))
        accumulator.sum_outer += np.einsum("qt,qti,qtj->qij", weight, block_quat, block_quat)
        fresh = np.isnan(accumulator.time_established) & in_phase[:, start:stop].any(axis=1)
        first = np.argmax(in_phase[:, start:stop], axis=1)
        accumulator.time_established[fresh] = times[start + first[fresh]]
        snapshots.append(accumulator.estimates())
        start = stop
    return snapshots
