"""Windowed motion features of body pairs (Baisero et al., IROS 2015, section III).

For a pair (A, B) at frame t, over the last `w` frames, each of these signals is summarised
by f = trace of its covariance (total variance) and g = |linear-regression slope| per
dimension (per second; the magnitude, so the direction of motion does not matter):

* the position and the sign-continuous quaternion of A and of B (their f and |g| summed),
* the relative pose of B in A's frame: p_rel = R_A^T (p_B - p_A), q_rel = q_A^-1 q_B.

That is 2 sources x (f_pos, f_quat, 3 |g_pos|, 4 |g_quat|) = 18 features per window length.
Several window lengths may be concatenated (multi-scale). A frame where A or B is missing
gets all-zero features, so it carries no evidence (its state potential vanishes).

Two implementations agree to rounding: `batch_pair_features` (a whole recording, in
cache-sized blocks of pairs, from cumulative sums, in compiled loops) and
`StreamingPairFeatures` (one frame at a time, O(1) per frame from running sums over a ring
buffer; `phases.streaming_features`).
Statistics use only the valid samples inside the window; fewer than two valid samples give
zero slope.

The running sums are kept around a per-stream reference value and in window-relative time, so
that variances of millimetre motion a metre away from the origin do not lose their digits to
cancellation, and they are recomputed exactly from the ring buffer now and then to stop
rounding drift over long live runs. These moment formulas are this project's own: no library
computes masked sliding-window regressions incrementally.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, FloatArray

IntArray = NDArray[np.int64]

FEATURES_PER_WINDOW = 18
SIGNAL_DIMS = 7  # 3 position + 4 quaternion components per signal
_SOURCE_NAMES = ("sum", "rel")
_PER_SOURCE = (
    "var_pos",
    "var_quat",
    "slope_px",
    "slope_py",
    "slope_pz",
    "slope_qx",
    "slope_qy",
    "slope_qz",
    "slope_qw",
)


def feature_names(windows_s: Sequence[float]) -> tuple[str, ...]:
    """Names of the feature columns, window by window (e.g. 'w0.25_rel_var_pos')."""
    return tuple(
        f"w{window:g}_{source}_{name}"
        for window in windows_s
        for source in _SOURCE_NAMES
        for name in _PER_SOURCE
    )


def window_samples(windows_s: Sequence[float], rate_hz: float) -> tuple[int, ...]:
    """Window lengths in frames at this frame rate (models store seconds, so they carry over)."""
    if rate_hz <= 0:
        raise ValueError(f"frame rate must be positive, got {rate_hz}")
    samples = tuple(max(2, round(window * rate_hz)) for window in windows_s)
    if not samples:
        raise ValueError("at least one window length is needed")
    return samples


def sign_continuous(quaternions: FloatArray, valid: BoolArray) -> FloatArray:
    """Flip quaternions (..., T, 4) so consecutive valid samples have a non-negative dot product.

    q and -q are the same rotation; trackers deliver either. A flip propagates: each valid
    sample is compared with the previous valid one *after* its own flip (cumulative product
    of the pairwise signs), exactly as the streaming code does sample by sample.
    """
    n_frames = quaternions.shape[-2]
    frame_index = np.arange(n_frames)
    last_valid = np.where(valid, frame_index, -1)
    last_valid = np.maximum.accumulate(last_valid, axis=-1)
    previous = np.concatenate([np.full((*valid.shape[:-1], 1), -1), last_valid[..., :-1]], axis=-1)
    has_previous = valid & (previous >= 0)
    previous_q = np.take_along_axis(quaternions, np.maximum(previous, 0)[..., None], axis=-2)
    dots = np.einsum("...i,...i->...", quaternions, previous_q)
    signs = np.where(has_previous & (dots < 0), -1.0, 1.0)
    return quaternions * np.cumprod(signs, axis=-1)[..., None]


def safe_quaternions(quaternions: FloatArray, valid: BoolArray) -> FloatArray:
    """Identity where a sample is missing, so no rotation is made of the readers' zeros."""
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    return np.where(valid[..., None], quaternions, identity)


def _unit_quaternions(quaternions: FloatArray) -> FloatArray:
    """Quaternions (..., 4) scaled to unit norm, as scipy's Rotation.from_quat does."""
    quaternions = np.asarray(quaternions, dtype=np.float64)
    x, y, z, w = (quaternions[..., i] for i in range(4))
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    if np.any(norm == 0.0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return quaternions / norm[..., None]


def _relative_rows(
    offset: Sequence[FloatArray], unit_a: Sequence[FloatArray], unit_b: Sequence[FloatArray]
) -> list[FloatArray]:
    """The 7 components [R_A^T offset, q_A^-1 q_B] from the components of offset = p_B - p_A
    and of the unit quaternions (arrays of any one shape).

    Plain numpy on the components instead of scipy's Rotation: on the 1.5 million pair
    samples of a 2-minute, 105-pair recording, Rotation's from_quat / inv / apply / compose,
    each copying and re-normalising whole arrays, took over a second (composing alone 0.7 s);
    these array operations take a tenth of that. The formulas are scipy's, in its order of
    operations — R_A^T is the matrix of the conjugate quaternion, the composition a Hamilton
    product that is renormalised — so the numbers equal Rotation's (bitwise, with numpy 2.4 /
    scipy 1.17; the tests allow rounding).
    """
    x, y, z, w = unit_a
    x, y, z = -x, -y, -z  # q_A^-1: the conjugate of a unit quaternion
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    d0, d1, d2 = offset
    # Rows of the rotation matrix of q_A^-1; each product summed as (0 + 2) + 1, numpy's
    # einsum order that scipy's Rotation.apply inherits.
    p0 = ((xx - yy - zz + ww) * d0 + 2 * (xz + yw) * d2) + 2 * (xy - zw) * d1
    p1 = (2 * (xy + zw) * d0 + 2 * (yz - xw) * d2) + (-xx + yy - zz + ww) * d1
    p2 = (2 * (xz - yw) * d0 + (-xx - yy + zz + ww) * d2) + 2 * (yz + xw) * d1
    bx, by, bz, bw = unit_b
    q0 = w * bx + bw * x + (y * bz - z * by)
    q1 = w * by + bw * y + (z * bx - x * bz)
    q2 = w * bz + bw * z + (x * by - y * bx)
    q3 = w * bw - x * bx - y * by - z * bz
    norm = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)  # as `_unit_quaternions`
    if np.any(norm == 0.0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return [p0, p1, p2, q0 / norm, q1 / norm, q2 / norm, q3 / norm]


@compiled
def _relative_block(
    positions: FloatArray, unit: FloatArray, a: IntArray, b: IntArray, out: FloatArray
) -> bool:
    """`_relative_rows` of the pairs (a, b) of body positions (3, B, L) and unit quaternions
    (4, B, L) into out (7, n, L), frame by frame with the same expressions (so the same bits)
    and without its some sixty temporary arrays; True if a relative quaternion had norm 0."""
    zero_norm = False
    for k in range(a.size):
        for t in range(out.shape[2]):
            x, y, z, w = -unit[0, a[k], t], -unit[1, a[k], t], -unit[2, a[k], t], unit[3, a[k], t]
            xx, yy, zz, ww = x * x, y * y, z * z, w * w
            xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
            d0 = positions[0, b[k], t] - positions[0, a[k], t]
            d1 = positions[1, b[k], t] - positions[1, a[k], t]
            d2 = positions[2, b[k], t] - positions[2, a[k], t]
            out[0, k, t] = ((xx - yy - zz + ww) * d0 + 2 * (xz + yw) * d2) + 2 * (xy - zw) * d1
            out[1, k, t] = (2 * (xy + zw) * d0 + 2 * (yz - xw) * d2) + (-xx + yy - zz + ww) * d1
            out[2, k, t] = (2 * (xz - yw) * d0 + (-xx - yy + zz + ww) * d2) + 2 * (yz + xw) * d1
            bx, by, bz, bw = unit[0, b[k], t], unit[1, b[k], t], unit[2, b[k], t], unit[3, b[k], t]
            q0 = w * bx + bw * x + (y * bz - z * by)
            q1 = w * by + bw * y + (z * bx - x * bz)
            q2 = w * bz + bw * z + (x * by - y * bx)
            q3 = w * bw - x * bx - y * by - z * bz
            norm = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            if norm == 0.0:
                zero_norm = True
            out[3, k, t], out[4, k, t], out[5, k, t] = q0 / norm, q1 / norm, q2 / norm
            out[6, k, t] = q3 / norm
    return zero_norm


def _relative_pose_of_units(
    offset: FloatArray, unit_a: FloatArray, unit_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(R_A^T offset, q_A^-1 q_B) for unit quaternions, offset = p_B - p_A; leading axes any."""
    rows = _relative_rows(
        [offset[..., i] for i in range(3)],
        [unit_a[..., i] for i in range(4)],
        [unit_b[..., i] for i in range(4)],
    )
    return np.stack(rows[:3], axis=-1), np.stack(rows[3:], axis=-1)


def relative_pose(
    pos_a: FloatArray, quat_a: FloatArray, pos_b: FloatArray, quat_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Pose of B in A's frame for (N, 3) / (N, 4) arrays: (R_A^T (p_B - p_A), q_A^-1 q_B)."""
    return _relative_pose_of_units(
        np.asarray(pos_b - pos_a, dtype=np.float64),
        _unit_quaternions(quat_a),
        _unit_quaternions(quat_b),
    )


def _source_columns(var: FloatArray, abs_slope: FloatArray, out: FloatArray) -> None:
    """The 9 features of one source (f_pos, f_quat, 7 |g|) into out (..., 9)."""
    out[..., 0] = var[..., 0] + var[..., 1] + var[..., 2]
    out[..., 1] = var[..., 3] + var[..., 4] + var[..., 5] + var[..., 6]
    out[..., 2:] = abs_slope


def assemble_features(
    body_var: FloatArray,
    body_slope: FloatArray,
    rel_var: FloatArray,
    rel_slope: FloatArray,
    pair_a: IntArray,
    pair_b: IntArray,
    pair_valid: BoolArray,
    out: FloatArray | None = None,
) -> FloatArray:
    """18 features per pair from per-dimension variances / slopes (leading axes: stream, ...).

    Written into `out` (pair_valid's shape + (18,)) when given, else into a new array.
    """
    features = np.empty((*pair_valid.shape, FEATURES_PER_WINDOW)) if out is None else out
    summed_var = body_var[pair_a] + body_var[pair_b]
    summed_slope = np.abs(body_slope[pair_a]) + np.abs(body_slope[pair_b])
    _source_columns(summed_var, summed_slope, features[..., :9])
    _source_columns(rel_var, np.abs(rel_slope), features[..., 9:])
    features[~pair_valid] = 0.0
    return features


def moments_to_stats(
    count: FloatArray,
    sum_tau: FloatArray,
    sum_tau2: FloatArray,
    sum_z: FloatArray,
    sum_z2: FloatArray,
    sum_tau_z: FloatArray,
    rate_hz: float,
) -> tuple[FloatArray, FloatArray]:
    """Per-dimension variance and regression slope (per second) from masked window moments.

    Dimensions first: count / sum_tau / sum_tau2 have some shape S, the others (D, *S).
    """
    # In place where possible, and masks applied by trailing index (no broadcast over D).
    safe_n = np.maximum(count, 1.0)
    mean = sum_z / safe_n
    variance = sum_z2 / safe_n
    variance -= np.square(mean, out=mean)
    np.maximum(variance, 0.0, out=variance)
    empty = ~(count > 0)
    if empty.any():
        variance[:, empty] = 0.0
    denominator = count * sum_tau2 - sum_tau * sum_tau
    unusable = ~(denominator > 0.5)  # integer-valued: 0 unless two distinct valid frames
    slope = count * sum_tau_z
    slope -= sum_tau * sum_z
    if unusable.any():
        slope /= np.where(unusable, 1.0, denominator)
        slope[:, unusable] = 0.0
    else:
        slope /= denominator
    slope *= rate_hz
    return variance, slope


# ------------------------------------------------------------------------------ offline
#
# A whole recording is processed feature-major ("dimensions first": a D-dimensional signal of n
# streams over L frames is a (D, n, L) array, so every per-dimension operation runs over
# contiguous memory), in blocks of `_PAIR_BLOCK` pairs and chunks of `_CHUNK` frames: each
# array then has some 100 KB and the working set stays in the processor's cache instead of
# tens of full-recording arrays streaming through main memory. What a frame needs from the
# past is carried from chunk to chunk: the last sample of the sign continuity and the window's
# earlier frames. Each chunk's sums are centred on its own mean, so that they stay small and
# window differences keep their digits. Every number is computed by the same operations in
# the same order as the earlier stream-major implementation (the centring mean added in frame
# order, the same chunks), so the features are the same bits; the layout only makes each
# operation run over contiguous memory.
#
# The inner work of a block (relative poses, sign continuity, window statistics, the 18
# features) runs in loops compiled by numba (`common.compiled`), written with the same
# expressions in the same order as the numpy passes they replaced (the features were checked
# bit for bit against those when they were replaced): a few passes over each row instead of
# some two hundred numpy passes, each a temporary array. On the analyze benchmark the
# features of 105 pairs x 72 000 frames went from 5.5-7 s to 1.2-1.7 s of CPU (profiled).

_CHUNK = 4096  # frames per chunk of cumulative sums (each chunk centred on its mean)
_PAIR_BLOCK = 4  # pairs per block


def _frame_chunks(n_frames: int, chunk: int) -> list[tuple[int, int]]:
    return [(start, min(start + chunk, n_frames)) for start in range(0, n_frames, chunk)]


def _window_rows(
    values: FloatArray, valid: BoolArray, window: int, first: int, rate_hz: float
) -> tuple[FloatArray, FloatArray]:
    """Variance and slope (D, n, L - first) over the last `window` frames, of the frames
    first..L-1 of a segment of signals (D, n, L) / valid (n, L) that starts `first` frames
    (at most window - 1; fewer at the start of the recording) before them."""
    dims, n, length = values.shape
    variance = np.empty((dims, n, length - first))
    slope = np.empty((dims, n, length - first))
    _window_stats(values, valid, window, first, float(rate_hz), variance, slope)
    return variance, slope


@compiled
def _window_stats(
    values: FloatArray,
    valid: BoolArray,
    window: int,
    first: int,
    rate_hz: float,
    variance: FloatArray,
    slope: FloatArray,
) -> None:
    """`_window_rows` into variance / slope, row by row: three passes over each row (the
    centring mean, the running sums, the window statistics) instead of some forty numpy
    passes over a block, compiled (`common.compiled`).

    The arithmetic is that of the sums it computes, in order: the centring mean of a row's
    valid samples added in frame order; cumulative sums of z = (value - mean) * valid, z k and
    z^2 (k the frame index in the segment) and of the valid flags, k and k^2; window sums as
    differences of those (the frames before `window` frames have passed: the sums so far);
    window-relative time tau = k - end, which keeps the regression sums small and exact; then
    `moments_to_stats`' formulas.
    """
    dims, n, length = values.shape
    reach = max(first, window)  # frames whose window starts inside the segment
    total_count = np.empty(length)
    total_k = np.empty(length)
    total_k2 = np.empty(length)
    total_z = np.empty(length)
    total_kz = np.empty(length)
    total_z2 = np.empty(length)
    count = np.empty(length - first)
    sum_tau = np.empty(length - first)
    sum_tau2 = np.empty(length - first)
    for i in range(n):
        running_count = running_k = running_k2 = 0.0
        for t in range(length):
            flag = 1.0 if valid[i, t] else 0.0
            flag_k = flag * t
            running_count += flag
            running_k += flag_k
            running_k2 += flag_k * t
            total_count[t], total_k[t], total_k2[t] = running_count, running_k, running_k2
        for j in range(length - first):
            t = first + j
            if t < reach:
                count[j], sum_k, sum_k2 = total_count[t], total_k[t], total_k2[t]
            else:
                count[j] = total_count[t] - total_count[t - window]
                sum_k = total_k[t] - total_k[t - window]
                sum_k2 = total_k2[t] - total_k2[t - window]
            end = float(t)
            sum_tau[j] = sum_k - end * count[j]
            sum_tau2[j] = sum_k2 - 2.0 * end * sum_k + end * end * count[j]
        for d in range(dims):
            masked_sum = 0.0
            for t in range(length):
                masked_sum += values[d, i, t] * (1.0 if valid[i, t] else 0.0)
            reference = masked_sum / max(running_count, 1.0)
            running_z = running_kz = running_z2 = 0.0
            for t in range(length):
                z = (values[d, i, t] - reference) * (1.0 if valid[i, t] else 0.0)
                running_z += z
                running_kz += z * t
                running_z2 += z * z
                total_z[t], total_kz[t], total_z2[t] = running_z, running_kz, running_z2
            for j in range(length - first):
                t = first + j
                if t < reach:
                    sum_z, sum_kz, sum_z2 = total_z[t], total_kz[t], total_z2[t]
                else:
                    sum_z = total_z[t] - total_z[t - window]
                    sum_kz = total_kz[t] - total_kz[t - window]
                    sum_z2 = total_z2[t] - total_z2[t - window]
                n_frames = count[j]
                safe_n = max(n_frames, 1.0)
                mean = sum_z / safe_n
                spread = sum_z2 / safe_n - mean * mean
                variance[d, i, j] = max(spread, 0.0) if n_frames > 0 else 0.0
                sum_tau_z = sum_kz - float(t) * sum_z
                denominator = n_frames * sum_tau2[j] - sum_tau[j] * sum_tau[j]
                if denominator > 0.5:  # integer-valued: 0 unless two distinct valid frames
                    numerator = n_frames * sum_tau_z - sum_tau[j] * sum_z
                    slope[d, i, j] = numerator / denominator * rate_hz
                else:
                    slope[d, i, j] = 0.0


class _SignCarry:
    """`sign_continuous` chunk by chunk: the last valid raw sample of each stream and the
    sign that was applied to it."""

    def __init__(self, n_streams: int):
        self.last = np.zeros((4, n_streams))
        self.sign = np.ones(n_streams)
        self.seen = np.zeros(n_streams, dtype=bool)

    def apply(self, quaternions: FloatArray, valid: BoolArray) -> None:
        """Flip quaternions (4, n, L) in place so that consecutive valid samples, across
        chunks too, have a non-negative dot product (see `sign_continuous`)."""
        _carry_signs(quaternions, valid, self.last, self.sign, self.seen)


@compiled
def _carry_signs(
    quaternions: FloatArray,
    valid: BoolArray,
    last: FloatArray,
    sign: FloatArray,
    seen: BoolArray,
) -> None:
    """`_SignCarry.apply` stream by stream: each valid sample's dot product with the previous
    valid raw sample (the carried one at a chunk's start) decides a flip, and the flips
    multiply up (`sign_continuous`); `last`, `sign` and `seen` carry over to the next chunk."""
    for i in range(valid.shape[0]):
        for t in range(valid.shape[1]):
            if valid[i, t]:
                dot = 0.0
                for c in range(4):
                    dot += quaternions[c, i, t] * last[c, i]
                if seen[i] and dot < 0:
                    sign[i] = -sign[i]
                seen[i] = True
                for c in range(4):
                    last[c, i] = quaternions[c, i, t]
            for c in range(4):  # missing samples too (their values never count)
                quaternions[c, i, t] *= sign[i]


class _Lead:
    """The last `keep` frames of a chunked signal (D, n, L) and its validity, to go in front of
    the next chunk (the windows reaching back into the previous one)."""

    def __init__(self, dims: int, n_streams: int, keep: int):
        self.keep = keep
        self.signal = np.zeros((dims, n_streams, 0))
        self.valid = np.zeros((n_streams, 0), dtype=bool)

    def segment(
        self, rows: Sequence[FloatArray], valid: BoolArray
    ) -> tuple[FloatArray, BoolArray, int]:
        """This chunk's rows (D arrays (n, L)) after the carried frames: (D, n, lead + L),
        its validity, and lead; what the next chunk needs is kept."""
        lead = self.signal.shape[-1]
        segment = np.empty((len(rows), valid.shape[0], lead + valid.shape[-1]))
        segment[..., :lead] = self.signal
        for i, row in enumerate(rows):
            segment[i, :, lead:] = row
        segment_valid = np.concatenate([self.valid, valid], axis=-1)
        keep = min(self.keep, segment.shape[-1])
        self.signal = segment[..., segment.shape[-1] - keep :]
        self.valid = segment_valid[:, segment.shape[-1] - keep :]
        return segment, segment_valid, lead


class _BodyChunks:
    """Body signals chunk by chunk: positions (3, B, L), sign-continuous quaternions over the
    whole recording, their unit quaternions for the bodies of pairs, and the window
    statistics of each body (a pair's summed features add those of its two bodies)."""

    def __init__(self, n_bodies: int, bodies: IntArray, lead: int):
        self.bodies = bodies
        self.signs = _SignCarry(n_bodies)
        self.lead = _Lead(SIGNAL_DIMS, n_bodies, lead)

    def chunk(
        self, positions: FloatArray, quaternions: FloatArray, valid: BoolArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray, int]:
        """positions (B, L, 3), quaternions (B, L, 4), valid (B, L) of the chunk -> its
        positions (3, B, L), unit quaternions (4, B, L), and the body signal segment (7, B,
        lead + L) with its validity and lead."""
        quats = np.moveaxis(safe_quaternions(quaternions, valid), -1, 0).copy()  # (4, B, L)
        self.signs.apply(quats, valid)
        rows = [*np.moveaxis(positions, -1, 0), *quats]
        segment, segment_valid, lead = self.lead.segment(rows, valid)
        unit = np.zeros(quats.shape)
        # Unit quaternions once per body (of a pair), not once per pair (`_unit_quaternions`).
        x, y, z, w = (quats[i][self.bodies] for i in range(4))
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        if np.any(norm == 0.0):
            raise ValueError("Found zero norm quaternions in `quat`.")
        unit[:, self.bodies] = quats[:, self.bodies] / norm
        return segment[:3, :, lead:], unit, segment, segment_valid, lead


@dataclass(frozen=True)
class FeatureRows:
    """Features of some pairs over some frames for one window, feature-major."""

    pairs: slice
    frames: slice
    window: int  # index into the windows
    values: FloatArray  # (18, pairs, frames)
    valid: BoolArray  # (pairs, frames) both bodies seen (elsewhere the features are zero)

    @property
    def columns(self) -> slice:
        """Their columns in the (P, T, K) layout of `batch_pair_features`."""
        return slice(FEATURES_PER_WINDOW * self.window, FEATURES_PER_WINDOW * (self.window + 1))


class _RelativeChunks:
    """Relative signals of a block of pairs chunk by chunk (7, n, L), sign-continuous over the
    whole recording, with each chunk's `lead` earlier frames in front of it."""

    def __init__(self, a: IntArray, b: IntArray, lead: int):
        self.a, self.b = a, b
        self.signs = _SignCarry(len(a))
        self.lead = _Lead(SIGNAL_DIMS, len(a), lead)

    def chunk(
        self, positions: FloatArray, unit: FloatArray, valid: BoolArray
    ) -> tuple[FloatArray, BoolArray, int]:
        """The chunk (body positions (3, B, L), unit quaternions (4, B, L), valid (B, L))
        after up to `lead` earlier frames: signals (7, n, lead + L), valid, lead."""
        a, b = self.a, self.b
        rows = np.empty((SIGNAL_DIMS, a.size, valid.shape[1]))
        if _relative_block(positions, unit, a, b, rows):
            raise ValueError("Found zero norm quaternions in `quat`.")
        pair_valid = valid[a] & valid[b]
        segment, segment_valid, lead = self.lead.segment(list(rows), pair_valid)
        self.signs.apply(segment[3:, :, lead:], pair_valid)
        return segment, segment_valid, lead


def _body_stats(
    segment: FloatArray, valid: BoolArray, lead: int, windows: Sequence[int], rate_hz: float
) -> list[tuple[FloatArray, FloatArray]]:
    """Per window, the variance and |slope| (7, B, L) of each body's signal dimension over
    the chunk that follows `lead` frames of the segment."""
    out = []
    for window in windows:
        first = min(window - 1, lead)
        var, slope = _window_rows(
            segment[..., lead - first :], valid[:, lead - first :], window, first, rate_hz
        )
        out.append((var, np.abs(slope, out=slope)))
    return out


def pair_feature_rows(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: Sequence[int] | IntArray,
    pair_b: Sequence[int] | IntArray,
    windows: Sequence[int],
    rate_hz: float,
    relative_out: FloatArray | None = None,
    relative_row: IntArray | None = None,
) -> Iterator[FeatureRows]:
    """The features of `batch_pair_features`, chunk of frames by block of pairs: every
    (pair, frame, window) exactly once, feature-major.

    Each block is small, so a caller that only needs, say, a weighted sum of the features
    never holds the whole (P, T, K) array: for 105 pairs of a 10-minute 120 Hz recording that
    is over a gigabyte. With `relative_out` (R, T, 7) and `relative_row` (P,) (the row of each
    pair there, -1: none), the pairs' relative signals (as `pair_signals`) are kept too.
    """
    a = np.asarray(pair_a, dtype=np.int64)
    b = np.asarray(pair_b, dtype=np.int64)
    n_pairs, n_frames = len(a), np.shape(valid)[-1]
    lead = max(windows) - 1
    bodies = _BodyChunks(len(valid), np.unique(np.concatenate([a, b])), lead)
    blocks = [
        (
            slice(lo, min(lo + _PAIR_BLOCK, n_pairs)),
            a[lo : lo + _PAIR_BLOCK],
            b[lo : lo + _PAIR_BLOCK],
        )
        for lo in range(0, n_pairs, _PAIR_BLOCK)
    ]
    relative = [_RelativeChunks(block_a, block_b, lead) for _, block_a, block_b in blocks]
    for start, stop in _frame_chunks(n_frames, _CHUNK):
        frames = slice(start, stop)
        chunk_valid = valid[:, frames]
        body_positions, unit, body_segment, body_valid, body_lead = bodies.chunk(
            positions[:, frames], quaternions[:, frames], chunk_valid
        )
        body_stats = _body_stats(body_segment, body_valid, body_lead, windows, rate_hz)
        for (pairs, block_a, block_b), chunks in zip(blocks, relative, strict=True):
            segment, segment_valid, have = chunks.chunk(body_positions, unit, chunk_valid)
            pair_valid = segment_valid[:, have:]
            kept = None if relative_row is None else relative_row[pairs]
            if relative_out is not None and kept is not None and np.any(kept >= 0):
                rows = np.flatnonzero(kept >= 0)
                relative_out[kept[rows], frames] = np.moveaxis(segment[:, rows, have:], 0, -1)
            for index, window in enumerate(windows):
                first = min(window - 1, have)
                var, slope = _window_rows(
                    segment[..., have - first :],
                    segment_valid[:, have - first :],
                    window,
                    first,
                    rate_hz,
                )
                values = np.empty((FEATURES_PER_WINDOW, block_a.size, stop - start))
                variance, abs_slope = body_stats[index]
                _pair_feature_values(
                    variance, abs_slope, block_a, block_b, var, slope, pair_valid, values
                )
                yield FeatureRows(pairs, frames, index, values, pair_valid)


@compiled
def _pair_feature_values(
    body_variance: FloatArray,
    body_abs_slope: FloatArray,
    a: IntArray,
    b: IntArray,
    variance: FloatArray,
    slope: FloatArray,
    pair_valid: BoolArray,
    out: FloatArray,
) -> None:
    """The 18 features (18, n, L) of pairs (a, b) from their bodies' statistics (7, B, L) and
    their relative signals' (7, n, L): the summed source (A's and B's variances and |slopes|
    added), then the relative one (`_source_columns`' sums, in its order); zero where a body
    is missing."""
    # Row by row (a few arrays at a time in the inner loop: touching all 18 output rows and
    # 28 input rows at every frame thrashes the TLB, 10x slower here).
    length = out.shape[2]
    for k in range(a.size):
        for t in range(length):
            out[0, k, t] = (
                (body_variance[0, a[k], t] + body_variance[0, b[k], t])
                + (body_variance[1, a[k], t] + body_variance[1, b[k], t])
            ) + (body_variance[2, a[k], t] + body_variance[2, b[k], t])
        for t in range(length):
            out[1, k, t] = body_variance[3, a[k], t] + body_variance[3, b[k], t]
        for d in range(4, 7):
            for t in range(length):
                out[1, k, t] += body_variance[d, a[k], t] + body_variance[d, b[k], t]
        for d in range(7):
            for t in range(length):
                out[2 + d, k, t] = body_abs_slope[d, a[k], t] + body_abs_slope[d, b[k], t]
        for t in range(length):
            out[9, k, t] = variance[0, k, t] + variance[1, k, t] + variance[2, k, t]
            out[10, k, t] = variance[3, k, t] + variance[4, k, t] + variance[5, k, t]
            out[10, k, t] += variance[6, k, t]
        for d in range(7):
            for t in range(length):
                out[11 + d, k, t] = abs(slope[d, k, t])
        for t in range(length):
            if not pair_valid[k, t]:
                for f in range(out.shape[0]):
                    out[f, k, t] = 0.0


def pair_signals(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: IntArray,
    pair_b: IntArray,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Body signals (B, T, 7) and relative signals (P, T, 7) with the pair validity (P, T).

    Signals are [position, sign-continuous quaternion]; relative ones are B's pose in A's frame.
    """
    a = np.asarray(pair_a, dtype=np.int64)
    b = np.asarray(pair_b, dtype=np.int64)
    n_frames = np.shape(valid)[-1]
    bodies = _BodyChunks(len(valid), np.unique(np.concatenate([a, b])), 0)
    relative = _RelativeChunks(a, b, 0)
    body_signal = np.empty((len(valid), n_frames, SIGNAL_DIMS))
    rel_signal = np.empty((len(a), n_frames, SIGNAL_DIMS))
    for start, stop in _frame_chunks(n_frames, _CHUNK):
        frames = slice(start, stop)
        body_positions, unit, body_segment, _, _ = bodies.chunk(
            positions[:, frames], quaternions[:, frames], valid[:, frames]
        )
        body_signal[:, frames] = np.moveaxis(body_segment, 0, -1)
        segment, _, _ = relative.chunk(body_positions, unit, valid[:, frames])
        rel_signal[:, frames] = np.moveaxis(segment, 0, -1)
    return body_signal, rel_signal, valid[a] & valid[b]


def batch_pair_features(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: Sequence[int] | IntArray,
    pair_b: Sequence[int] | IntArray,
    windows: Sequence[int],
    rate_hz: float,
) -> FloatArray:
    """Features (P, T, 18 * len(windows)) of every pair over a whole recording.

    positions (B, T, 3), quaternions (B, T, 4) x y z w (either sign), valid (B, T);
    pair_a / pair_b index bodies; windows are lengths in frames; slopes are per second.
    """
    n_frames = np.shape(valid)[-1]
    features = np.empty((len(pair_a), n_frames, FEATURES_PER_WINDOW * len(windows)))
    for rows in pair_feature_rows(positions, quaternions, valid, pair_a, pair_b, windows, rate_hz):
        features[rows.pairs, rows.frames, rows.columns] = np.moveaxis(rows.values, 0, -1)
    return features


def forward_window_features(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: Sequence[int] | IntArray,
    pair_b: Sequence[int] | IntArray,
    rate_hz: float,
) -> FloatArray:
    """Features (P, T, 18) over the forward-looking window [t, end of the recording].

    Offline only (it needs the future): two parts attached at t stay attached, so the spread
    of their relative pose from t to the end is near zero exactly from the attachment on —
    a sharp cue for object-object constraints that the causal window cannot give.
    """
    n_frames = positions.shape[1]
    reverse = slice(None, None, -1)
    flipped = batch_pair_features(
        positions[:, reverse],
        quaternions[:, reverse],
        valid[:, reverse],
        pair_a,
        pair_b,
        [max(n_frames, 2)],
        rate_hz,
    )
    # Reversing time flips the sign of the slopes; only their magnitudes are features.
    return np.ascontiguousarray(flipped[:, reverse])
