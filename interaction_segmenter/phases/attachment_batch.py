"""`RigidAttachmentTracker` over a whole recording at once: the same phases, constraint sums
and publications as feeding it frame by frame, without a Python step per frame.

Why: fed frame by frame the tracker makes some forty numpy calls per frame on a few dozen
pairs, about 100 us: 7 s for a 10-minute 120 Hz recording, the largest part of `analyze`.
The pairs are independent of each other, and between two events a pair's frames change
nothing but its run's sums, which are plain cumulative sums. So every pair advances through
the recording on its own clock, all pairs in one vectorised step:

* **frozen**: after a frame outside the tolerance the run's mean does not change; the next
  frames are tested against that fixed mean until one is inside again (the run goes on) or
  `patience` seen frames in a row are outside (the run breaks: the tracker restarts it, and
  the next seen frame begins a fresh run);
* **accumulating**: from there on every seen frame is assumed inside; the run's count and
  translation sum before each frame are cumulative sums (`np.cumsum` adds in order, so they
  equal the tracker's `+=` bit for bit, and so do its tolerance tests on positions); the first
  frame that is then outside ends the step.

One step takes, for every pair, the next window of frames from its own position and covers
one frozen stretch and the accumulating stretch after it. Pairs whose last window had no
event get long windows, the others short ones, so a pair at rest costs little and a pair in
relative motion (a run breaks every few frames) costs one step per break. A phase starts at
the first inside frame at which a body has moved `joint_motion_m` from the run's start, as in
the tracker. The constraint estimates published along the way are rebuilt afterwards from the
recorded inside frames by the same in-order sums.

The one quantity that is not a cumulative sum is the tracker's running mean quaternion,
m_k = N(c m_{k-1} + a_k) (c samples so far, a_k the new sample on m's side, N normalising).
With V_k = V_{k-1} + (|V_{k-1}| / c) a_k it is m_k = V_k / |V_k|, a cumulative sum whose
weights |V_{k-1}| / c (the samples' mean resultant length, 1 to within the squared spread of
the run) are found by a few fixed-point passes: the result equals the tracker's mean to about
1e-13, far inside the margin `_MARGIN` by which every angle test must clear its tolerance.
A frame closer to a tolerance than that (never seen on real or simulated recordings) makes
the caller fall back to the frame-by-frame tracker (`NearToleranceError`), so the result is the
tracker's in every case.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.types import BoolArray, ConstraintEstimate, FloatArray
from interaction_segmenter.phases.constraints import ConstraintAccumulator, assembly_order

IntArray = NDArray[np.int64]

_MARGIN = 1e-9  # |cos| and squared-distance tests must clear their tolerance by this
_MEAN_PASSES = 3  # fixed-point passes for the weights of the running mean quaternion
_FROZEN_FRAMES = 64  # frames tested against a frozen run per step
_SHORT_WINDOW = 32  # frames per step for a pair that had an event in its last window
_LONG_WINDOW = 1024  # ... and for a pair that had none
_SUM_CHUNK = 8192  # frames per block of the in-order sums of the constraint snapshots


class NearToleranceError(Exception):
    """A tolerance test too close to call with the batch mean quaternion: use the tracker."""


@dataclass(frozen=True)
class AttachmentSettingsFrames:
    """`RigidAttachmentTracker`'s parameters (patience in frames)."""

    position_tolerance_m: float
    angle_tolerance_rad: float
    patience: int
    joint_motion_m: float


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


def _row_dots(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row dot products of (..., D) arrays by the tracker's own einsum on (N, D) rows: the same
    summation order, so equal inputs give equal bits (needed where a test must be exact)."""
    d = a.shape[-1]
    flat = np.einsum("ij,ij->i", a.reshape(-1, d), b.reshape(-1, d))
    return np.asarray(flat.reshape(a.shape[:-1]))


def _unit_signal(signal: FloatArray) -> FloatArray:
    """[position, unit quaternion] (..., 7) of [position, quaternion] (..., 7): the
    quaternions normalised as the tracker does, q / sqrt(q . q) with its einsum (bitwise)."""
    out = np.empty_like(signal)
    out[..., :3] = signal[..., :3]
    quats = signal[..., 3:]
    with np.errstate(invalid="ignore", divide="ignore"):
        norms = np.sqrt(np.einsum("...i,...i->...", quats, quats))
        np.divide(quats, norms[..., None], out=out[..., 3:])
    return out


def attachment_history(
    seen: BoolArray,
    relative_signal: FloatArray,
    body_positions: FloatArray,
    body_a: IntArray,
    body_b: IntArray,
    times: FloatArray,
    settings: AttachmentSettingsFrames,
    margin: float = _MARGIN,
) -> AttachmentHistory:
    """The tracker fed frames 0..T-1 of pairs seen (Q, T) with relative poses (Q, T, 7)
    [position, quaternion] of bodies body_a / body_b (Q,) whose positions are (B, T, 3);
    raises `NearToleranceError` (see the module docstring)."""
    return _Run(
        seen, relative_signal, body_positions, body_a, body_b, times, settings, margin
    ).history()


class _Run:
    """The per-pair state of the batch tracker and its steps (see the module docstring)."""

    def __init__(
        self,
        seen: BoolArray,
        signal: FloatArray,
        body_positions: FloatArray,
        body_a: IntArray,
        body_b: IntArray,
        times: FloatArray,
        settings: AttachmentSettingsFrames,
        margin: float,
    ):
        self.seen, self.signal, self.times = seen, signal, times
        self.body_positions = body_positions
        self.body_a, self.body_b = np.asarray(body_a), np.asarray(body_b)
        self.n_pairs, self.n_frames = seen.shape
        q = self.n_pairs
        self.tolerance_sq = settings.position_tolerance_m**2
        self.cos_tolerance = float(np.cos(settings.angle_tolerance_rad / 2.0))
        self.patience = settings.patience
        self.motion_sq = settings.joint_motion_m**2
        self.margin = margin
        self.position_margin = margin * self.tolerance_sq
        self.motion_margin = margin * self.motion_sq
        # Per pair: next frame to process, run statistics, strikes, phase.
        self.next = np.zeros(q, dtype=np.int64)
        self.count = np.zeros(q, dtype=np.int64)
        self.sum_translation = np.zeros((q, 3))
        self.mean = np.tile([0.0, 0.0, 0.0, 1.0], (q, 1))
        self.strikes = np.zeros(q, dtype=np.int64)
        self.in_phase = np.zeros(q, dtype=bool)
        self.run_first = np.full(q, -1, dtype=np.int64)  # first frame of the current run
        self.start_a = np.zeros((q, 3))
        self.start_b = np.zeros((q, 3))
        self.phase_started = np.full(q, -1, dtype=np.int64)
        self.short = np.zeros(q, dtype=bool)  # had an event in its last window
        # Per frame: what the tracker recorded.
        shape = (q, self.n_frames)
        self.inside = np.zeros(shape, dtype=bool)
        self.flipped = np.zeros(shape, dtype=bool)  # inside, added as -q (q ~ -q)
        self.phase_change = np.zeros(shape, dtype=np.int8)  # +1 phase starts, -1 it ends
        self.phase_runs: list[list[tuple[int, int, int]]] = [[] for _ in range(q)]

    def history(self) -> AttachmentHistory:
        while np.any(self.next < self.n_frames):
            for short, width in ((True, _SHORT_WINDOW), (False, _LONG_WINDOW)):
                pairs = np.flatnonzero((self.next < self.n_frames) & (self.short == short))
                if pairs.size:
                    self._step(pairs, width)
        last = self.n_frames - 1
        for k in np.flatnonzero(self.in_phase):
            self.phase_runs[k].append((int(self.run_first[k]), int(self.phase_started[k]), last))
        in_phase = np.cumsum(self.phase_change, axis=1, dtype=np.int8) > 0
        intervals = [
            [
                (float(self.times[first]), self._last_inside_before(k, end + 1))
                for first, _, end in runs
            ]
            for k, runs in enumerate(self.phase_runs)
        ]
        first_phase = np.array(
            [float(self.times[runs[0][0]]) if runs else np.nan for runs in self.phase_runs]
        )
        return AttachmentHistory(
            in_phase=in_phase,
            established=self.phase_change > 0,
            updated=self.inside & in_phase,
            intervals=intervals,
            first_phase=first_phase,
            phase_runs=self.phase_runs,
            inside=self.inside,
            flipped=self.flipped,
            signal=self.signal,
        )

    def _last_inside_before(self, pair: int, stop: int) -> float:
        """The stamp of the pair's last inside frame before `stop` (the end of a phase)."""
        frames = np.flatnonzero(self.inside[pair, :stop])
        return float(self.times[frames[-1]])

    def _step(self, pairs: IntArray, width: int) -> None:
        """Advance `pairs` over one frozen stretch and the accumulating stretch after it."""
        n = pairs.size
        offsets = np.arange(width)
        frames = self.next[pairs][:, None] + offsets  # (n, W)
        in_range = frames < self.n_frames
        frames = np.minimum(frames, self.n_frames - 1)
        rows = pairs[:, None]
        started_at = self.next[pairs].copy()
        seen = self.seen[rows, frames] & in_range
        signal = _unit_signal(self.signal[rows, frames])  # (n, W, 7)
        np.copyto(signal, 0.0, where=~seen[..., None])  # what is not seen never enters
        count = self.count[pairs]

        # Frozen: the first frames against the run's statistics as they stand. A frozen
        # stretch ends within `patience` seen frames, so a few dozen frames are enough.
        frozen = min(width, _FROZEN_FRAMES)
        mean_position = self.sum_translation[pairs] / np.maximum(count, 1)[:, None]
        offset = signal[:, :frozen, :3] - mean_position[:, None, :]
        distance_sq = _row_dots(offset, offset)
        dots = np.einsum("nwd,nd->nw", signal[:, :frozen, 3:], self.mean[pairs])
        tested = seen[:, :frozen] & (count > 0)[:, None]
        outside, unsure = self._outside(tested, distance_sq, dots)
        strikes = self.strikes[pairs][:, None] + np.cumsum(outside, axis=1)
        broken = outside & (strikes >= self.patience)
        stops = (seen[:, :frozen] & ~outside) | broken
        stopped = stops.any(axis=1)
        stop = np.where(stopped, np.argmax(stops, axis=1), frozen)
        if (unsure & (offsets[:frozen] <= stop[:, None])).any():
            raise NearToleranceError
        breaking = stopped & broken[np.arange(n), np.minimum(stop, frozen - 1)]
        self.strikes[pairs] = np.where(stopped, 0, strikes[:, -1])
        self._break_runs(pairs[breaking], frames[breaking, stop[breaking]])
        # The accumulating stretch begins at the stop (an inside frame) or after a break; a
        # pair still frozen after the frames tested goes on from there next time.
        still_frozen = ~stopped
        self.next[pairs[still_frozen]] = np.minimum(
            frames[still_frozen, frozen - 1] + 1, self.n_frames
        )
        go = np.flatnonzero(stopped)
        if go.size:
            begin = np.where(breaking, stop + 1, stop)[go]
            self._accumulate(
                pairs[go],
                frames[go],
                in_range[go],
                seen[go] & (offsets >= begin[:, None]),
                signal[go],
                np.where(breaking, 0, count)[go],
            )
        self.short[pairs[still_frozen]] = False
        if np.any(self.next[pairs] <= started_at):
            raise NearToleranceError  # the two tests disagreed on a frame: never left to loop

    def _outside(
        self, tested: BoolArray, distance_sq: FloatArray, dots: FloatArray
    ) -> tuple[BoolArray, BoolArray]:
        """The tracker's tolerance test, and where it is too close to call (angle tests clear
        their tolerance by `margin`; positions are exact but checked the same way)."""
        far = distance_sq > self.tolerance_sq
        turned = np.abs(dots) < self.cos_tolerance
        close_position = np.abs(distance_sq - self.tolerance_sq) < self.position_margin
        close_angle = np.abs(np.abs(dots) - self.cos_tolerance) < self.margin
        unsure = tested & (close_position | (~far & close_angle))
        return tested & (far | turned), unsure

    def _break_runs(self, pairs: IntArray, frames: IntArray) -> None:
        """Runs broken at `frames` (patience outside frames in a row): a phase ends there."""
        for k, frame in zip(pairs.tolist(), frames.tolist(), strict=True):
            if self.in_phase[k]:
                self.phase_runs[k].append(
                    (int(self.run_first[k]), int(self.phase_started[k]), frame - 1)
                )
                self.phase_change[k, frame] = -1
        self.in_phase[pairs] = False
        self.count[pairs] = 0
        self.sum_translation[pairs] = 0.0
        self.strikes[pairs] = 0

    def _accumulate(
        self,
        pairs: IntArray,
        frames: IntArray,
        in_range: BoolArray,
        taken: BoolArray,
        signal: FloatArray,
        count: IntArray,
    ) -> None:
        """Every `taken` (seen) frame inside, from the first one on, until one is not."""
        n, width = frames.shape
        offsets = np.arange(width)
        positions, units = signal[..., :3], signal[..., 3:]
        fresh = count == 0
        # Count and translation sum before each frame: in-order sums (the first frame adds
        # to the run's sum exactly as the tracker's += does).
        taken_count = taken.astype(np.int64)
        counted = count[:, None] + np.cumsum(taken_count, axis=1)  # after each frame
        before = counted - taken_count
        start_sum = np.where(fresh[:, None], 0.0, self.sum_translation[pairs])
        added = np.where(taken[..., None], positions, 0.0)
        added[:, 0] += start_sum
        sums = np.cumsum(added, axis=1)  # after each frame
        offset = np.empty((n, width, 3))
        offset[:, 0] = positions[:, 0] - start_sum / np.maximum(count, 1)[:, None]
        offset[:, 1:] = positions[:, 1:] - sums[:, :-1] / np.maximum(before[:, 1:], 1)[..., None]
        distance_sq = _row_dots(offset, offset)
        sums_q, norms_q, dots, flips = self._running_means(
            pairs, units, taken, before, count, fresh
        )
        outside, unsure = self._outside(taken & (before > 0), distance_sq, dots)
        ended = outside.any(axis=1)
        end = np.where(ended, np.argmax(outside, axis=1), width)
        if (unsure & (offsets <= end[:, None])).any():
            raise NearToleranceError
        inside = taken & (offsets < end[:, None])
        if np.any(inside & ((dots < 0) != flips)):
            raise NearToleranceError  # a sample's side of q ~ -q is not certain
        rows = np.arange(n)
        pair_rows = np.broadcast_to(pairs[:, None], inside.shape)
        self.inside[pair_rows[inside], frames[inside]] = True
        flipped = inside & flips
        if flipped.any():
            self.flipped[pair_rows[flipped], frames[flipped]] = True
        any_inside = inside.any(axis=1)
        # A fresh run begins at its first inside frame (the tracker's restart of a pair
        # without a run), with the bodies' positions there as the start of the motion test.
        starting = fresh & any_inside
        if starting.any():
            ks = pairs[starting]
            at = frames[rows[starting], np.argmax(inside[starting], axis=1)]
            self.run_first[ks] = at
            self.start_a[ks] = self.body_positions[self.body_a[ks], at]
            self.start_b[ks] = self.body_positions[self.body_b[ks], at]
        last = np.maximum(end - 1, 0)  # the state after the frame before the event
        update = any_inside | fresh
        self.count[pairs] = np.where(update, counted[rows, last], self.count[pairs])
        self.sum_translation[pairs] = np.where(
            update[:, None], sums[rows, last], self.sum_translation[pairs]
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = sums_q[rows, last] / norms_q[rows, last][:, None]
        self.mean[pairs] = np.where(any_inside[:, None], mean, self.mean[pairs])
        self.strikes[pairs] = np.where(any_inside, 0, self.strikes[pairs])
        self._start_phases(pairs, frames, inside)
        self.next[pairs] = np.where(
            ended,
            frames[rows, np.minimum(end, width - 1)],
            np.where(in_range[:, -1], frames[:, -1] + 1, self.n_frames),
        )
        self.short[pairs] = ended

    def _running_means(
        self,
        pairs: IntArray,
        units: FloatArray,
        taken: BoolArray,
        before: IntArray,
        count: IntArray,
        fresh: BoolArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """If every taken frame is added: the sums V after each frame (n, W, 4) and their norms
        (the tracker's mean quaternion is V / |V|), the dot of each frame with the mean before
        it, and which frames are added flipped (q ~ -q). Weights: see the module docstring."""
        n, width = taken.shape
        mean = self.mean[pairs]
        # Side of each sample: that of the run's mean (a fresh run: of its first sample);
        # checked against the dots with the final means by the caller.
        first = units[np.arange(n), np.argmax(taken, axis=1)]
        reference = np.where(fresh[:, None], first, mean)
        signs = np.where(np.einsum("nwd,nd->nw", units, reference) < 0, -1.0, 1.0)
        start = np.where(fresh[:, None], 0.0, mean * count[:, None])
        start_norm = np.sqrt(np.einsum("nd,nd->n", start, start))
        weights = np.ones((n, width))
        has_run = before > 0
        for _ in range(_MEAN_PASSES):
            added = np.where(taken, weights * signs, 0.0)[..., None] * units  # unseen: zeros
            added[:, 0] += start
            sums = np.cumsum(added, axis=1)  # V after each frame
            norms = np.sqrt(np.einsum("nwd,nwd->nw", sums, sums))
            norms_before = np.concatenate([start_norm[:, None], norms[:, :-1]], axis=1)
            new = np.where(has_run, norms_before / np.maximum(before, 1), 1.0)
            converged = np.max(np.abs(new - weights), initial=0.0) < 1e-15
            weights = new
            if converged:
                break
        with np.errstate(invalid="ignore", divide="ignore"):
            dots = np.empty((n, width))
            dots[:, 0] = np.einsum("nd,nd->n", units[:, 0], start) / start_norm
            dots[:, 1:] = np.einsum("nwd,nwd->nw", units[:, 1:], sums[:, :-1]) / norms[:, :-1]
        # A run's first sample is added as it is (the tracker sets its dot to 1).
        dots = np.where(has_run, dots, 1.0)
        return sums, norms, dots, signs < 0

    def _start_phases(self, pairs: IntArray, frames: IntArray, inside: BoolArray) -> None:
        """A phase starts at the first inside frame with either body moved far enough."""
        waiting = inside & ~self.in_phase[pairs][:, None]
        rows = np.flatnonzero(waiting.any(axis=1))
        if not rows.size:
            return
        ks = pairs[rows]
        at = frames[rows]
        moved_a = self.body_positions[self.body_a[ks][:, None], at] - self.start_a[ks][:, None]
        moved_b = self.body_positions[self.body_b[ks][:, None], at] - self.start_b[ks][:, None]
        distance_a, distance_b = _row_dots(moved_a, moved_a), _row_dots(moved_b, moved_b)
        close = (np.abs(distance_a - self.motion_sq) < self.motion_margin) | (
            np.abs(distance_b - self.motion_sq) < self.motion_margin
        )
        if (close & waiting[rows]).any():
            raise NearToleranceError
        moved = waiting[rows] & ((distance_a > self.motion_sq) | (distance_b > self.motion_sq))
        for row in np.flatnonzero(moved.any(axis=1)).tolist():
            k, frame = int(ks[row]), int(at[row, np.argmax(moved[row])])
            self.in_phase[k] = True
            self.phase_started[k] = frame
            self.phase_change[k, frame] = 1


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
    frame of `needed`, added frame by frame in order as `ConstraintAccumulator.add_masked`
    does (a frame outside adds zeros), so the numbers are the tracker's."""
    carry = np.zeros(21)
    out = []
    at = 0
    start = first
    stop_all = needed[-1] + 1
    while start < stop_all and at < len(needed):
        stop = min(start + _SUM_CHUNK, stop_all)
        inside = history.inside[pair, start:stop]
        column = inside[:, None]
        signal = _unit_signal(history.signal[pair, start:stop])
        positions = np.where(column, signal[:, :3], 0.0)
        sign = np.where(history.flipped[pair, start:stop], -1.0, 1.0)[:, None]
        units = signal[:, 3:]
        quats = np.where(column, sign * units, 0.0)
        block = np.empty((stop - start + 1, 21))
        block[0] = carry
        block[1:, 0] = inside
        block[1:, 1:4] = positions
        block[1:, 4] = np.einsum("ij,ij->i", positions, positions)
        block[1:, 5:] = (quats[:, :, None] * quats[:, None, :]).reshape(-1, 16)
        running = np.cumsum(block, axis=0)
        while at < len(needed) and needed[at] < stop:
            out.append(running[needed[at] - start + 1].copy())
            at += 1
        carry = running[-1]
        start = stop
    return out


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
