"""The feature stage's one implementation: a compiled step over all bodies and pairs of one
frame, with its state in plain arrays (`FeatureState`).

The live tracker calls `feature_step` once per frame (`phases.streaming_features`); the offline
analysis runs the same step in a compiled loop over the frames of a chunk (`feature_frames`,
`phases.features`). Both therefore give the same bits. What the step does, per frame:

1. bodies: the quaternion (identity where the body is missing) made sign-continuous
   (`_sign_step`), and its unit quaternion;
2. pairs: B's pose in A's frame from those (`relative_step`), sign-continuous too;
3. every stream (bodies, then pairs; 7 dimensions each) enters the window moments of each
   window length (`_moments_step`: running masked sums over a ring of the last w frames,
   kept around a per-stream reference value and in window-relative time, recomputed exactly
   from the ring every `refresh_every` frames so that rounding does not drift);
4. the 18 features of each pair and window from its bodies' and its own statistics
   (`_features_step`), zero where a body is missing.

The moment formulas are this project's own: no library computes masked sliding-window
regressions incrementally. The next stage, the CRF's unary score of a frame's pairs, is
`phases.score_kernel`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, FloatArray

IntArray = NDArray[np.int64]

FEATURES_PER_WINDOW = 18
SIGNAL_DIMS = 7  # 3 position + 4 quaternion components per signal
ZERO_NORM = "Found zero norm quaternions in `quat`."  # scipy's words for the same input


@dataclass
class FeatureState:
    """Everything the feature step carries from frame to frame, as plain arrays.

    Streams are the B bodies, then the P pairs (S = B + P); W window lengths, the longest
    `ring` frames. The field order is the step's argument order.
    """

    pair_a: IntArray  # (P,) body index of A
    pair_b: IntArray  # (P,) body index of B
    windows: IntArray  # (W,) window lengths in frames
    clock: IntArray  # (W, 2): the ring slot written next, frames since the exact recount
    sign_last: FloatArray  # (S, 4) the last valid raw quaternion of each stream
    sign: FloatArray  # (S,) the sign applied to it
    sign_seen: BoolArray  # (S,) a valid sample has been seen
    signal: FloatArray  # (S, 7) this frame's signals: [position, sign-continuous quaternion]
    stream_valid: BoolArray  # (S,) this frame's validity (pairs: both bodies seen)
    unit: FloatArray  # (B, 4) this frame's unit body quaternions
    ring: FloatArray  # (W, ring, S, 7) centred values z = x - reference of the last frames
    ring_valid: BoolArray  # (W, ring, S)
    reference: FloatArray  # (W, S, 7)
    has_reference: BoolArray  # (W, S)
    count: FloatArray  # (W, S) valid samples in the window
    sum_tau: FloatArray  # (W, S) sums over them of tau (window-relative frame, 0 = now) ...
    sum_tau2: FloatArray  # (W, S) ... tau^2 ...
    sum_z: FloatArray  # (W, S, 7) ... z ...
    sum_z2: FloatArray  # (W, S, 7) ... z^2 ...
    sum_tau_z: FloatArray  # (W, S, 7) ... and tau z
    variance: FloatArray  # (S, 7) scratch: one window's variances ...
    slope: FloatArray  # (S, 7) ... and regression slopes (per second)

    @classmethod
    def empty(
        cls,
        n_bodies: int,
        pair_a: Sequence[int] | IntArray,
        pair_b: Sequence[int] | IntArray,
        windows: Sequence[int],
    ) -> FeatureState:
        a = np.ascontiguousarray(pair_a, dtype=np.int64)
        b = np.ascontiguousarray(pair_b, dtype=np.int64)
        if a.shape != b.shape or a.ndim != 1:
            raise ValueError("pair_a and pair_b must be 1-D and of one length")
        if a.size and (min(a.min(), b.min()) < 0 or max(a.max(), b.max()) >= n_bodies):
            raise ValueError(f"pair indices must index the {n_bodies} bodies")
        lengths = np.asarray(windows, dtype=np.int64)
        if lengths.ndim != 1 or lengths.size == 0 or lengths.min() < 1:
            raise ValueError(f"window lengths must be positive frame counts, got {windows}")
        n_windows, ring, streams = lengths.size, int(lengths.max()), n_bodies + a.size
        sums = (n_windows, streams, SIGNAL_DIMS)
        return cls(
            pair_a=a,
            pair_b=b,
            windows=lengths,
            clock=np.zeros((n_windows, 2), dtype=np.int64),
            sign_last=np.zeros((streams, 4)),
            sign=np.ones(streams),
            sign_seen=np.zeros(streams, dtype=bool),
            signal=np.zeros((streams, SIGNAL_DIMS)),
            stream_valid=np.zeros(streams, dtype=bool),
            unit=np.zeros((n_bodies, 4)),
            ring=np.zeros((n_windows, ring, streams, SIGNAL_DIMS)),
            ring_valid=np.zeros((n_windows, ring, streams), dtype=bool),
            reference=np.zeros(sums),
            has_reference=np.zeros((n_windows, streams), dtype=bool),
            count=np.zeros((n_windows, streams)),
            sum_tau=np.zeros((n_windows, streams)),
            sum_tau2=np.zeros((n_windows, streams)),
            sum_z=np.zeros(sums),
            sum_z2=np.zeros(sums),
            sum_tau_z=np.zeros(sums),
            variance=np.zeros((streams, SIGNAL_DIMS)),
            slope=np.zeros((streams, SIGNAL_DIMS)),
        )

    @functools.cached_property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The fields in order: the state argument of `feature_step` / `feature_frames` (the
        arrays are only ever changed in place)."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def step(self, rate: float, refresh_every: int, *frame: np.ndarray) -> bool:
        """`feature_step` of one frame (positions, quaternions, valid, out) on this state."""
        step: Callable[..., bool] = feature_step
        return step(self.arrays, rate, refresh_every, *frame)

    def frames(self, rate: float, refresh_every: int, *frames: np.ndarray) -> bool:
        """`feature_frames` of a chunk (positions, quaternions, valid, out, relative)."""
        loop: Callable[..., bool] = feature_frames
        return loop(self.arrays, rate, refresh_every, *frames)

    @property
    def n_bodies(self) -> int:
        return self.unit.shape[0]

    @property
    def n_features(self) -> int:
        return FEATURES_PER_WINDOW * self.windows.size


# ------------------------------------------------------------------ scalar formulas


@compiled
def _variance(count: float, sum_z: float, sum_z2: float) -> float:
    """Variance of a window's valid samples from their count and sums (0 for none)."""
    if not count > 0:
        return 0.0
    mean = sum_z / count
    return max(sum_z2 / count - mean * mean, 0.0)


@compiled
def _slope(
    count: float, sum_tau: float, sum_tau2: float, sum_z: float, sum_tau_z: float, rate: float
) -> float:
    """Least-squares slope per second of z over tau (frames); 0 unless two distinct frames."""
    denominator = count * sum_tau2 - sum_tau * sum_tau
    if not denominator > 0.5:  # integer-valued: 0 unless two distinct valid frames
        return 0.0
    return (count * sum_tau_z - sum_tau * sum_z) / denominator * rate


# ------------------------------------------------------------------ the stages of a frame


@compiled
def _sign_step(
    signal: FloatArray,
    valid: BoolArray,
    last: FloatArray,
    sign: FloatArray,
    seen: BoolArray,
    first: int,
    stop: int,
) -> None:
    """Make the quaternions signal[first:stop, 3:7] sign-continuous, in place: a valid
    sample's dot product with the previous valid raw sample decides a flip, and the flips
    multiply up; a missing sample takes the current sign too (its values never count)."""
    for i in range(first, stop):
        if valid[i]:
            dot = 0.0
            for c in range(4):
                dot += signal[i, 3 + c] * last[i, c]
            if seen[i] and dot < 0:
                sign[i] = -sign[i]
            seen[i] = True
            for c in range(4):
                last[i, c] = signal[i, 3 + c]
        for c in range(4):
            signal[i, 3 + c] *= sign[i]


@compiled
def unit_rows(quaternions: FloatArray, out: FloatArray) -> bool:
    """Quaternions (N, 4) scaled to unit norm into out, as scipy's Rotation.from_quat does;
    True if one had norm 0."""
    zero_norm = False
    for s in range(quaternions.shape[0]):
        x, y, z, w = quaternions[s, 0], quaternions[s, 1], quaternions[s, 2], quaternions[s, 3]
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        if norm == 0.0:
            zero_norm = True
        for c in range(4):
            out[s, c] = quaternions[s, c] / norm
    return zero_norm


@compiled
def relative_step(
    positions: FloatArray,
    unit: FloatArray,
    a: IntArray,
    b: IntArray,
    out: FloatArray,
    first: int,
) -> bool:
    """Pose of B in A's frame, [R_A^T (p_B - p_A), q_A^-1 q_B], of the pairs (a, b) of body
    positions (B, 3) and unit quaternions (B, 4) into out[first + k]; True if a relative
    quaternion had norm 0.

    scipy's Rotation formulas in its order of operations (R_A^T the matrix of the conjugate,
    each row's products summed as (0 + 2) + 1 as numpy's einsum does; the composition a
    Hamilton product, renormalised), so the numbers equal Rotation's (tested)."""
    zero_norm = False
    for k in range(a.size):
        i, j = a[k], b[k]
        x, y, z, w = -unit[i, 0], -unit[i, 1], -unit[i, 2], unit[i, 3]
        xx, yy, zz, ww = x * x, y * y, z * z, w * w
        xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
        d0 = positions[j, 0] - positions[i, 0]
        d1 = positions[j, 1] - positions[i, 1]
        d2 = positions[j, 2] - positions[i, 2]
        row = out[first + k]
        row[0] = ((xx - yy - zz + ww) * d0 + 2 * (xz + yw) * d2) + 2 * (xy - zw) * d1
        row[1] = (2 * (xy + zw) * d0 + 2 * (yz - xw) * d2) + (-xx + yy - zz + ww) * d1
        row[2] = (2 * (xz - yw) * d0 + (-xx - yy + zz + ww) * d2) + 2 * (yz + xw) * d1
        bx, by, bz, bw = unit[j, 0], unit[j, 1], unit[j, 2], unit[j, 3]
        q0 = w * bx + bw * x + (y * bz - z * by)
        q1 = w * by + bw * y + (z * bx - x * bz)
        q2 = w * bz + bw * z + (x * by - y * bx)
        q3 = w * bw - x * bx - y * by - z * bz
        norm = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        if norm == 0.0:
            zero_norm = True
        row[3], row[4], row[5], row[6] = q0 / norm, q1 / norm, q2 / norm, q3 / norm
    return zero_norm


@compiled
def _recount(
    ring: FloatArray,
    ring_valid: BoolArray,
    head: int,
    window: int,
    reference: FloatArray,
    sums: tuple[FloatArray, ...],
) -> None:
    """One window's sums recomputed from its ring, every stream re-centred on the mean of its
    valid samples there: the running sums' rounding is discarded."""
    count, sum_tau, sum_tau2, sum_z, sum_z2, sum_tau_z = sums
    for s in range(ring.shape[1]):
        n = 0.0
        for age in range(window):
            if ring_valid[(head + age) % window, s]:
                n += 1.0
        count[s] = n
        tau_sum = tau2_sum = 0.0
        for age in range(window):  # oldest first: tau = -(window - 1) .. 0
            if ring_valid[(head + age) % window, s]:
                tau = float(age - window + 1)
                tau_sum += tau
                tau2_sum += tau * tau
        sum_tau[s], sum_tau2[s] = tau_sum, tau2_sum
        for d in range(ring.shape[2]):
            total = 0.0
            for age in range(window):
                slot = (head + age) % window
                if ring_valid[slot, s]:
                    total += ring[slot, s, d]
            shift = total / max(n, 1.0)
            reference[s, d] += shift
            z_sum = z2_sum = tau_z_sum = 0.0
            for age in range(window):
                slot = (head + age) % window
                z = ring[slot, s, d] - shift if ring_valid[slot, s] else 0.0
                ring[slot, s, d] = z
                z_sum += z
                z2_sum += z * z
                tau_z_sum += float(age - window + 1) * z
            sum_z[s, d], sum_z2[s, d], sum_tau_z[s, d] = z_sum, z2_sum, tau_z_sum


@compiled
def _moments_step(
    signal: FloatArray,
    valid: BoolArray,
    window: int,
    clock: IntArray,
    refresh_every: int,
    ring: FloatArray,
    ring_valid: BoolArray,
    reference: FloatArray,
    has_reference: BoolArray,
    sums: tuple[FloatArray, ...],
) -> None:
    """One window's masked moments after this frame's signals (S, 7) enter: every sample ages
    by one frame (tau -> tau - 1), the oldest leaves at tau = -window, the new one enters at
    tau = 0. `sums` are the window's count, sum_tau, sum_tau2, sum_z, sum_z2 and sum_tau_z
    (`FeatureState`). The frame counts are integers, exact in floating point."""
    count, sum_tau, sum_tau2, sum_z, sum_z2, sum_tau_z = sums
    head = clock[0]
    w = float(window)
    for s in range(signal.shape[0]):
        new = valid[s]
        old = ring_valid[head, s]
        if new and not has_reference[s]:
            for d in range(signal.shape[1]):
                reference[s, d] = signal[s, d]
            has_reference[s] = True
        n = count[s]
        sum_tau2[s] += -2.0 * sum_tau[s] + n
        sum_tau[s] -= n
        if old:
            count[s] -= 1.0
            sum_tau[s] += w
            sum_tau2[s] -= w * w
        if new:
            count[s] += 1.0
        for d in range(signal.shape[1]):
            sum_tau_z[s, d] -= sum_z[s, d]
            if old:
                z_old = ring[head, s, d]
                sum_z[s, d] -= z_old
                sum_z2[s, d] -= z_old * z_old
                sum_tau_z[s, d] += w * z_old
            z = signal[s, d] - reference[s, d] if new else 0.0
            sum_z[s, d] += z
            sum_z2[s, d] += z * z
            ring[head, s, d] = z
        ring_valid[head, s] = new
    clock[0] = (head + 1) % window
    clock[1] += 1
    if clock[1] >= max(refresh_every, window):
        clock[1] = 0
        _recount(ring, ring_valid, clock[0], window, reference, sums)


@compiled
def _stats_step(
    sums: tuple[FloatArray, ...], rate: float, variance: FloatArray, slope: FloatArray
) -> None:
    """Each stream's per-dimension variance and |slope| (per second) over its window, from
    its `sums` (as `_moments_step`'s)."""
    count, sum_tau, sum_tau2, sum_z, sum_z2, sum_tau_z = sums
    for s in range(variance.shape[0]):
        n, tau, tau2 = count[s], sum_tau[s], sum_tau2[s]
        for d in range(variance.shape[1]):
            variance[s, d] = _variance(n, sum_z[s, d], sum_z2[s, d])
            slope[s, d] = abs(_slope(n, tau, tau2, sum_z[s, d], sum_tau_z[s, d], rate))


@compiled
def _features_step(
    variance: FloatArray,
    abs_slope: FloatArray,
    a: IntArray,
    b: IntArray,
    stream_valid: BoolArray,
    out: FloatArray,
    column: int,
) -> None:
    """One window's 18 features of each pair k into out[column:column + 18, k]: the summed
    source (f_pos, f_quat, 7 |g| of A plus those of B), then the relative one (of the pair's
    stream, after the B bodies); zero where a body is missing."""
    n_bodies = variance.shape[0] - a.size
    for k in range(a.size):
        if not stream_valid[n_bodies + k]:
            for f in range(FEATURES_PER_WINDOW):
                out[column + f, k] = 0.0
            continue
        i, j, r = a[k], b[k], n_bodies + k
        out[column, k] = ((variance[i, 0] + variance[j, 0]) + (variance[i, 1] + variance[j, 1])) + (
            variance[i, 2] + variance[j, 2]
        )
        quat = variance[i, 3] + variance[j, 3]
        for d in range(4, 7):
            quat += variance[i, d] + variance[j, d]
        out[column + 1, k] = quat
        for d in range(7):
            out[column + 2 + d, k] = abs_slope[i, d] + abs_slope[j, d]
        out[column + 9, k] = variance[r, 0] + variance[r, 1] + variance[r, 2]
        out[column + 10, k] = variance[r, 3] + variance[r, 4] + variance[r, 5] + variance[r, 6]
        for d in range(7):
            out[column + 11 + d, k] = abs_slope[r, d]


# ------------------------------------------------------------------ one frame, and a loop


@compiled
def feature_step(
    state: tuple[np.ndarray, ...],
    rate: float,
    refresh_every: int,
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    out: FloatArray,
) -> bool:
    """One frame (positions (B, 3), quaternions (B, 4) x y z w of either sign and any norm,
    valid (B,)) through every stage: the features (18 W, P) into out, the frame's signals in
    `signal`. `state` is `FeatureState.arrays`. True if a valid body's quaternion, or a
    relative one, had norm 0 (the caller raises)."""
    (
        pair_a, pair_b, windows, clock, sign_last, sign, sign_seen, signal, stream_valid, unit,
        ring, ring_valid, reference, has_reference, count, sum_tau, sum_tau2, sum_z, sum_z2,
        sum_tau_z, variance, slope,
    ) = state  # fmt: skip
    n_bodies = unit.shape[0]
    for s in range(n_bodies):
        stream_valid[s] = valid[s]
        for c in range(3):
            signal[s, c] = positions[s, c]
        for c in range(4):  # identity where missing: no rotation made of the readers' zeros
            signal[s, 3 + c] = quaternions[s, c] if valid[s] else (1.0 if c == 3 else 0.0)
    _sign_step(signal, stream_valid, sign_last, sign, sign_seen, 0, n_bodies)
    zero_norm = unit_rows(signal[:n_bodies, 3:], unit)
    if relative_step(positions, unit, pair_a, pair_b, signal, n_bodies):
        zero_norm = True
    for k in range(pair_a.size):
        stream_valid[n_bodies + k] = valid[pair_a[k]] and valid[pair_b[k]]
    _sign_step(signal, stream_valid, sign_last, sign, sign_seen, n_bodies, signal.shape[0])
    for v in range(windows.size):
        sums = (count[v], sum_tau[v], sum_tau2[v], sum_z[v], sum_z2[v], sum_tau_z[v])
        _moments_step(
            signal, stream_valid, windows[v], clock[v], refresh_every, ring[v], ring_valid[v],
            reference[v], has_reference[v], sums,
        )  # fmt: skip
        _stats_step(sums, rate, variance, slope)
        _features_step(variance, slope, pair_a, pair_b, stream_valid, out, FEATURES_PER_WINDOW * v)
    return zero_norm


@compiled
def feature_frames(
    state: tuple[np.ndarray, ...],
    rate: float,
    refresh_every: int,
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    out: FloatArray,
    relative: FloatArray,
) -> bool:
    """`feature_step` over the frames of positions (L, B, 3), quaternions (L, B, 4), valid
    (L, B): features into out (L, 18 W, P), the pairs' relative signals into relative
    (L, P, 7). The frames' arrays are C-contiguous, as the live step's are, so the step runs
    as the same machine code. True if some frame's step was (see `feature_step`)."""
    zero_norm = False
    signal, n_bodies = state[7], state[9].shape[0]  # `FeatureState.signal`, `.unit`
    for t in range(valid.shape[0]):
        if feature_step(state, rate, refresh_every, positions[t], quaternions[t], valid[t], out[t]):
            zero_norm = True
        relative[t] = signal[n_bodies:]
    return zero_norm
