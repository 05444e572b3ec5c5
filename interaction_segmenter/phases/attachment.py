"""Object-object phases from the forward-window cue: the rigid attachment tracker.

Two attached parts keep their relative pose from the attachment on: the relative pose over the
window [s, now] is constant. Per pair the tracker keeps the run since the last time the
relative pose left the run's mean by more than `position_tolerance_m` / `angle_tolerance_rad`
for `patience` consecutive seen frames (out-of-tolerance samples are not averaged in). A run
becomes a phase, starting at its first frame s, once the pair has *moved together*: either body
displaced by more than `joint_motion_m` since s while the run held. Resting side by side is
therefore never a phase; a part placed on the assembly is one from its placement as soon as the
assembly moves (a carry, a hand-over, the final inspection). A phase ends when its run breaks
(a part taken off).

The stage has one implementation, `_attachment_step` (one pair, one frame, compiled by numba):
its state is plain arrays, one row per pair (`AttachmentState`). The live tracker
(`RigidAttachmentTracker`) calls it for every pair of a frame in one compiled call
(`_attachment_frame`); the offline analysis (`phases.attachment_batch`) in a compiled loop over
each pair's frames (`track_pairs`). Tests are in squared distances and cosines of half angles
(no sqrt / arccos); the run's mean quaternion is the renormalised running sum
m_k = N(c m_{k-1} + a_k), samples kept on its side (q ~ -q). The constraint's running sums of
each run (`ConstraintAccumulator`) are added outside the step, the same way live and offline.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, ConstraintEstimate, FloatArray
from interaction_segmenter.phases.constraints import ConstraintAccumulator

IntArray = NDArray[np.int64]
PHASE_STARTS, PHASE_ENDS = 1, -1  # phase change codes of a frame
KernelSettings = tuple[float, float, int, float]  # `AttachmentSettingsFrames.kernel_arguments`
AttachmentArrays = tuple[np.ndarray, ...]  # `AttachmentState.arrays()`


@dataclass
class AttachmentState:
    """The tracker's state of Q pairs (one row per pair)."""

    count: IntArray  # (Q,) inside samples of the current run (0: no run)
    strikes: IntArray  # (Q,) consecutive seen frames outside the tolerance
    in_phase: BoolArray  # (Q,)
    total: FloatArray  # (Q, 3) sum of the run's relative positions
    squared: FloatArray  # (Q,) sum of their squared norms
    outer: FloatArray  # (Q, 4, 4) sum of q q^T of the run's unit quaternions (on one side)
    mean: FloatArray  # (Q, 4) the run's unit mean quaternion
    start_a: FloatArray  # (Q, 3) the bodies' positions at the run's first frame
    start_b: FloatArray  # (Q, 3)
    quat: FloatArray  # (4,) scratch

    @classmethod
    def empty(cls, n_pairs: int) -> AttachmentState:
        return cls(
            count=np.zeros(n_pairs, dtype=np.int64),
            strikes=np.zeros(n_pairs, dtype=np.int64),
            in_phase=np.zeros(n_pairs, dtype=np.bool_),
            total=np.zeros((n_pairs, 3)),
            squared=np.zeros(n_pairs),
            outer=np.zeros((n_pairs, 4, 4)),
            mean=np.tile([0.0, 0.0, 0.0, 1.0], (n_pairs, 1)),
            start_a=np.zeros((n_pairs, 3)),
            start_b=np.zeros((n_pairs, 3)),
            quat=np.zeros(4),
        )

    def arrays(self) -> AttachmentArrays:
        """The arrays in the compiled step's order."""
        return (
            self.count,
            self.strikes,
            self.in_phase,
            self.total,
            self.squared,
            self.outer,
            self.mean,
            self.start_a,
            self.start_b,
            self.quat,
        )


@dataclass(frozen=True)
class AttachmentSettingsFrames:
    """The tracker's parameters (patience in frames)."""

    position_tolerance_m: float
    angle_tolerance_rad: float
    patience: int
    joint_motion_m: float

    def kernel_arguments(self) -> KernelSettings:
        """(tolerance^2, cos(angle tolerance / 2), patience, joint motion^2)."""
        return (
            self.position_tolerance_m**2,
            float(np.cos(self.angle_tolerance_rad / 2.0)),
            int(self.patience),
            self.joint_motion_m**2,
        )


@compiled
def _unit_quaternion(signal: FloatArray, quat: FloatArray) -> None:
    """The unit quaternion (4,) of a relative pose signal [position, quaternion] (7,)."""
    x, y, z, w = signal[3], signal[4], signal[5], signal[6]
    norm = np.sqrt((x * x + z * z) + (y * y + w * w))
    quat[0], quat[1], quat[2], quat[3] = x / norm, y / norm, z / norm, w / norm


@compiled
def _add_sample(
    signal: FloatArray,
    quat: FloatArray,
    sign: float,
    total: FloatArray,
    squared: FloatArray,
    outer: FloatArray,
) -> None:
    """A run's constraint sums (`ConstraintAccumulator`'s) take one inside sample: its relative
    position into total (3,) and squared[0], sign * quat's outer product into outer (4, 4)."""
    px, py, pz = signal[0], signal[1], signal[2]
    for i in range(3):
        total[i] += signal[i]
    squared[0] += (px * px + pz * pz) + py * py
    for i in range(4):
        for j in range(4):
            outer[i, j] += (sign * quat[i]) * (sign * quat[j])


@compiled
def _attachment_step(
    k: int,
    visible: bool,
    signal: FloatArray,
    position_a: FloatArray,
    position_b: FloatArray,
    settings: KernelSettings,
    state: AttachmentArrays,
) -> tuple[bool, bool, bool, int]:
    """One frame of pair k: relative pose signal (7,) [position, quaternion], the bodies'
    positions (3,). Returns (a run restarted, the sample is inside the run, it was added
    flipped (q -> -q), the phase change: PHASE_STARTS, PHASE_ENDS or 0)."""
    tolerance_sq, cos_tolerance, patience, motion_sq = settings
    count, strikes, in_phase, total, squared, outer, mean, start_a, start_b, quat = state
    outside = False
    restart = False
    change = 0
    dot = 1.0
    if visible:
        _unit_quaternion(signal, quat)
        n = count[k]
        if n > 0:
            dx = signal[0] - total[k, 0] / n
            dy = signal[1] - total[k, 1] / n
            dz = signal[2] - total[k, 2] / n
            distance_sq = dx * dx + dy * dy + dz * dz
            dot = 0.0
            for i in range(4):
                dot += quat[i] * mean[k, i]
            outside = distance_sq > tolerance_sq or abs(dot) < cos_tolerance
        if outside:
            strikes[k] += 1
        else:
            strikes[k] = 0
        if n == 0 or strikes[k] >= patience:  # a new run from this frame
            restart = True
            if in_phase[k]:
                change = PHASE_ENDS
            in_phase[k] = False
            strikes[k] = 0
            count[k] = 0
            squared[k] = 0.0
            outer[k] = 0.0
            for i in range(3):
                total[k, i] = 0.0
                start_a[k, i] = position_a[i]
                start_b[k, i] = position_b[i]
            for i in range(4):
                mean[k, i] = quat[i]
            dot = 1.0
    inside = visible and not outside
    if inside:
        sign = -1.0 if dot < 0 else 1.0
        count[k] += 1
        n = count[k]
        _add_sample(signal, quat, sign, total[k], squared[k:], outer[k])
        for i in range(4):
            mean[k, i] = mean[k, i] * (n - 1) + sign * quat[i]
    else:
        for i in range(4):
            mean[k, i] = mean[k, i] + mean[k, i]
    norm = np.sqrt(mean[k, 0] ** 2 + mean[k, 1] ** 2 + mean[k, 2] ** 2 + mean[k, 3] ** 2)
    for i in range(4):
        mean[k, i] /= norm
    if inside and not in_phase[k]:
        moved_a = 0.0
        moved_b = 0.0
        for i in range(3):
            da = position_a[i] - start_a[k, i]
            db = position_b[i] - start_b[k, i]
            moved_a += da * da
            moved_b += db * db
        if moved_a > motion_sq or moved_b > motion_sq:
            in_phase[k] = True
            change = PHASE_STARTS
    return restart, inside, inside and dot < 0, change


@compiled
def _attachment_frame(
    seen: BoolArray,
    signal: FloatArray,
    positions_a: FloatArray,
    positions_b: FloatArray,
    settings: KernelSettings,
    state: AttachmentArrays,
    restart: BoolArray,
    inside: BoolArray,
    flipped: BoolArray,
    change: NDArray[np.int8],
) -> None:
    """One frame of every pair: seen (Q,), signal (Q, 7), positions (Q, 3); the step's
    outputs into restart, inside, flipped, change (Q,)."""
    for k in range(seen.shape[0]):
        restart[k], inside[k], flipped[k], change[k] = _attachment_step(
            k,
            seen[k],
            signal[k],
            positions_a[k],
            positions_b[k],
            settings,
            state,
        )


@compiled
def track_pairs(
    seen: BoolArray,
    signal: FloatArray,
    body_positions: FloatArray,
    body_a: IntArray,
    body_b: IntArray,
    settings: KernelSettings,
    state: AttachmentArrays,
    inside: BoolArray,
    flipped: BoolArray,
    run_begins: BoolArray,
    phase_change: NDArray[np.int8],
) -> None:
    """The step over every frame of every pair, pair by pair: seen (Q, T), signal (Q, T, 7),
    body positions (B, T, 3) of bodies body_a / body_b (Q,), the state of Q fresh pairs;
    records (Q, T) which frames were inside (and flipped), where runs began with an inside
    frame and where phases started and ended."""
    n_pairs, n_frames = seen.shape
    for k in range(n_pairs):
        a, b = body_a[k], body_b[k]
        for t in range(n_frames):
            restart, now_inside, now_flipped, change = _attachment_step(
                k,
                seen[k, t],
                signal[k, t],
                body_positions[a, t],
                body_positions[b, t],
                settings,
                state,
            )
            inside[k, t] = now_inside
            flipped[k, t] = now_flipped
            run_begins[k, t] = restart and now_inside
            phase_change[k, t] = change


@compiled
def run_sums(
    signal: FloatArray,
    inside: BoolArray,
    flipped: BoolArray,
    first: int,
    needed: IntArray,
    out: FloatArray,
) -> None:
    """The constraint sums [count, sum p (3), sum |p|^2, sum q q^T (16)] (as the live tracker
    adds them, `_add_sample`) of one pair's run from frame `first` over its inside frames
    (signal (T, 7), inside and flipped (T,)) up to each frame of `needed` (increasing), into
    out (len(needed), 21)."""
    total = np.zeros(3)
    squared = np.zeros(1)
    outer = np.zeros((4, 4))
    quat = np.zeros(4)
    count = 0
    at = 0
    for frame in range(first, needed[needed.shape[0] - 1] + 1):
        if inside[frame]:
            count += 1
            _unit_quaternion(signal[frame], quat)
            _add_sample(signal[frame], quat, -1.0 if flipped[frame] else 1.0, total, squared, outer)
        while at < needed.shape[0] and needed[at] == frame:
            out[at, 0] = count
            out[at, 1:4] = total
            out[at, 4] = squared[0]
            out[at, 5:] = outer.ravel()
            at += 1


class RigidAttachmentTracker:
    """The live tracker: `_attachment_step` for every pair once per frame, plus the stamps of
    runs and phases and each run's constraint sums (see the module docstring)."""

    def __init__(
        self,
        parents: Sequence[str],
        children: Sequence[str],
        position_tolerance_m: float = 0.004,
        angle_tolerance_rad: float = 0.05,
        patience: int = 3,
        joint_motion_m: float = 0.03,
    ):
        self.accumulator = ConstraintAccumulator(parents, children)
        n_pairs = len(self.accumulator.parents)
        self.settings = AttachmentSettingsFrames(
            position_tolerance_m, angle_tolerance_rad, patience, joint_motion_m
        )
        self._arguments = self.settings.kernel_arguments()
        self.state = AttachmentState.empty(n_pairs)
        # The step keeps each run's constraint sums: the accumulator reads them.
        acc = self.accumulator
        acc.count, acc.sum_translation = self.state.count, self.state.total
        acc.sum_squared_norm, acc.sum_outer = self.state.squared, self.state.outer
        self.in_phase = self.state.in_phase  # a view of the state, updated by every frame
        self.run_start = np.full(n_pairs, np.nan)
        self.last_in_run = np.full(n_pairs, np.nan)
        self.intervals: list[list[tuple[float, float]]] = [[] for _ in range(n_pairs)]
        self.first_phase = np.full(n_pairs, np.nan)
        self._restart = np.zeros(n_pairs, dtype=np.bool_)
        self._inside = np.zeros(n_pairs, dtype=np.bool_)
        self._flipped = np.zeros(n_pairs, dtype=np.bool_)
        self._change = np.zeros(n_pairs, dtype=np.int8)
        self._signal = np.zeros((n_pairs, 7))

    def update(
        self,
        seen: BoolArray,
        relative_positions: FloatArray,
        relative_quaternions: FloatArray,
        positions_a: FloatArray,
        positions_b: FloatArray,
        stamp: float,
    ) -> tuple[BoolArray, BoolArray]:
        """One frame; returns (phases started this frame, pairs whose run got a sample)."""
        signal = self._signal
        signal[:, :3] = relative_positions
        signal[:, 3:] = relative_quaternions
        _attachment_frame(
            np.ascontiguousarray(seen, dtype=np.bool_),
            signal,
            np.ascontiguousarray(positions_a, dtype=np.float64),
            np.ascontiguousarray(positions_b, dtype=np.float64),
            self._arguments,
            self.state.arrays(),
            self._restart,
            self._inside,
            self._flipped,
            self._change,
        )
        restart, inside, change = self._restart, self._inside, self._change
        acc = self.accumulator
        if restart.any():
            # A phase whose run breaks ends at the run's last in-tolerance frame.
            for pair in np.flatnonzero(change == PHASE_ENDS):
                self.intervals[pair].append(
                    (float(self.run_start[pair]), float(self.last_in_run[pair]))
                )
            self.run_start[restart] = stamp
            acc.time_established[restart] = np.nan
        if inside.any():
            self.last_in_run[inside] = stamp
        started = change == PHASE_STARTS
        if started.any():
            acc.time_established[started] = self.run_start[started]
            first = started & np.isnan(self.first_phase)
            self.first_phase[first] = self.run_start[first]
        return started, inside & self.in_phase

    def phase_intervals(self, pair: int) -> list[tuple[float, float]]:
        """Finished phases plus the ongoing one (ending at its last in-tolerance frame)."""
        out = list(self.intervals[pair])
        if self.in_phase[pair]:
            out.append((float(self.run_start[pair]), float(self.last_in_run[pair])))
        return out

    def estimates(self) -> list[ConstraintEstimate]:
        """Constraints of the pairs in a phase now, in order of establishment."""
        current = np.flatnonzero(self.in_phase)
        order = current[np.argsort(self.run_start[current], kind="stable")]
        return [self.accumulator.estimate(int(pair)) for pair in order]


def warm_up() -> None:
    """Compile, or load from numba's cache, the live step (one frame of one pair), so that
    the node's first frame does not wait for it."""
    tracker = RigidAttachmentTracker(["a"], ["b"])
    origin = np.zeros((1, 3))
    tracker.update(np.ones(1, bool), origin, np.array([[0.0, 0.0, 0.0, 1.0]]), origin, origin, 0.0)
