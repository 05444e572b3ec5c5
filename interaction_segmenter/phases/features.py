"""Windowed motion features of body pairs (Baisero et al., IROS 2015, section III).

For a pair (A, B) at frame t, over the last `w` frames, each of these signals is summarised
by f = trace of its covariance (total variance) and g = |linear-regression slope| per
dimension (per second; the magnitude, so the direction of motion does not matter):

* the position and the sign-continuous quaternion of A and of B (their f and |g| summed),
* the relative pose of B in A's frame: p_rel = R_A^T (p_B - p_A), q_rel = q_A^-1 q_B.

That is 2 sources x (f_pos, f_quat, 3 |g_pos|, 4 |g_quat|) = 18 features per window length.
Several window lengths may be concatenated (multi-scale). A frame where A or B is missing
gets all-zero features, so it carries no evidence (its state potential vanishes).

Two implementations agree to rounding: `batch_pair_features` (a whole recording, vectorised
over cache-sized blocks of pairs, from cumulative sums) and `StreamingPairFeatures` (one frame
at a time, O(1) per frame from running sums over a ring buffer; `phases.streaming_features`).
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


# The offline functions below process a recording in blocks of streams (bodies or pairs) and,
# for the window statistics, of frames: each temporary then has about this many bytes and
# stays in the processor's cache, instead of tens of full-recording arrays streaming through
# main memory. Blocks change no number: every statistic is per stream and per frame chunk.
_BLOCK_BYTES = 1 << 20


def _stream_blocks(n_streams: int, bytes_per_stream: int) -> list[slice]:
    size = max(1, _BLOCK_BYTES // max(bytes_per_stream, 1))
    return [slice(lo, min(lo + size, n_streams)) for lo in range(0, n_streams, size)]


def _unit_quaternions(quaternions: FloatArray) -> FloatArray:
    """Quaternions (..., 4) scaled to unit norm, as scipy's Rotation.from_quat does."""
    quaternions = np.asarray(quaternions, dtype=np.float64)
    x, y, z, w = (quaternions[..., i] for i in range(4))
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    if np.any(norm == 0.0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    return quaternions / norm[..., None]


def _relative_pose_of_units(
    offset: FloatArray, unit_a: FloatArray, unit_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(R_A^T offset, q_A^-1 q_B) for unit quaternions, offset = p_B - p_A; leading axes any.

    Plain numpy on the components instead of scipy's Rotation: on the 1.5 million pair
    samples of a 2-minute, 105-pair recording, Rotation's from_quat / inv / apply / compose,
    each copying and re-normalising whole arrays, took over a second (composing alone 0.7 s);
    these array operations on cache-sized blocks take a tenth of that. The formulas are
    scipy's, in its order of operations — R_A^T is the matrix of the conjugate quaternion,
    the composition a Hamilton product that is renormalised — so the numbers equal
    Rotation's (bitwise, with numpy 2.4 / scipy 1.17; the tests allow rounding).
    """
    x, y, z, w = (unit_a[..., i] for i in range(4))
    x, y, z = -x, -y, -z  # q_A^-1: the conjugate of a unit quaternion
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    d0, d1, d2 = offset[..., 0], offset[..., 1], offset[..., 2]
    # Rows of the rotation matrix of q_A^-1; each product summed as (0 + 2) + 1, numpy's
    # einsum order that scipy's Rotation.apply inherits.
    rel_pos = np.empty((*offset.shape[:-1], 3))
    rel_pos[..., 0] = ((xx - yy - zz + ww) * d0 + 2 * (xz + yw) * d2) + 2 * (xy - zw) * d1
    rel_pos[..., 1] = (2 * (xy + zw) * d0 + 2 * (yz - xw) * d2) + (-xx + yy - zz + ww) * d1
    rel_pos[..., 2] = (2 * (xz - yw) * d0 + (-xx - yy + zz + ww) * d2) + 2 * (yz + xw) * d1
    bx, by, bz, bw = (unit_b[..., i] for i in range(4))
    rel_quat = np.empty((*unit_a.shape[:-1], 4))
    rel_quat[..., 0] = w * bx + bw * x + (y * bz - z * by)
    rel_quat[..., 1] = w * by + bw * y + (z * bx - x * bz)
    rel_quat[..., 2] = w * bz + bw * z + (x * by - y * bx)
    rel_quat[..., 3] = w * bw - x * bx - y * by - z * bz
    return rel_pos, _unit_quaternions(rel_quat)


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

    count / sum_tau / sum_tau2 have the shape of the leading axes; the others add a last axis.
    """
    # In place where possible, and masks applied by leading index (no broadcast over D).
    n = count[..., None]
    safe_n = np.maximum(n, 1.0)
    mean = sum_z / safe_n
    variance = sum_z2 / safe_n
    variance -= np.square(mean, out=mean)
    np.maximum(variance, 0.0, out=variance)
    variance[~(count > 0)] = 0.0
    denominator = count * sum_tau2 - sum_tau * sum_tau
    unusable = ~(denominator > 0.5)  # integer-valued: 0 unless two distinct valid frames
    slope = n * sum_tau_z
    slope -= sum_tau[..., None] * sum_z
    slope /= np.where(unusable, 1.0, denominator)[..., None]
    slope[unusable] = 0.0
    slope *= rate_hz
    return variance, slope


def _window_sums(series: FloatArray, lead: int, window: int) -> FloatArray:
    """Sums over the last `window` frames along axis 1, for the frames from `lead` on."""
    total = np.cumsum(series, axis=1)
    n_frames = series.shape[1]
    n_full = max(n_frames - window, 0)  # frames with a whole window before them (no lead)
    sums = np.empty((series.shape[0], n_frames - lead, *series.shape[2:]))
    split = n_frames - lead - n_full
    sums[:, :split] = total[:, lead : n_frames - n_full]
    np.subtract(total[:, n_frames - n_full :], total[:, :n_full], out=sums[:, split:])
    return sums


def _chunk_stats(
    values: FloatArray, valid: BoolArray, window: int, rate_hz: float, start: int, stop: int
) -> tuple[FloatArray, FloatArray]:
    """Variance and slope (S, stop - start, D) of frames start..stop-1 of (S, T, D) signals.

    The chunk's cumulative sums start `lead` frames earlier (its first windows) and are
    centred on the chunk's mean, so the sums stay small and window differences keep digits.
    """
    lead = min(window - 1, start)
    seg_valid = valid[:, start - lead : stop].astype(np.float64)
    seg_values = values[:, start - lead : stop]
    mask = seg_valid[..., None]
    counts = seg_valid.sum(axis=1)
    reference = (seg_values * mask).sum(axis=1) / np.maximum(counts, 1.0)[:, None]
    z = seg_values - reference[:, None, :]
    z *= mask
    k = np.arange(seg_valid.shape[1], dtype=np.float64)
    valid_k = seg_valid * k
    count = _window_sums(seg_valid, lead, window)
    sum_k = _window_sums(valid_k, lead, window)
    sum_k2 = _window_sums(valid_k * k, lead, window)
    sum_z = _window_sums(z, lead, window)
    sum_kz = _window_sums(z * k[None, :, None], lead, window)
    sum_z2 = _window_sums(np.square(z, out=z), lead, window)
    # Window-relative time tau = k - end keeps the regression sums small and exact.
    end = np.arange(lead, seg_valid.shape[1], dtype=np.float64)[None, :]
    sum_tau = sum_k - end * count
    sum_tau2 = sum_k2 - 2.0 * end * sum_k + end * end * count
    sum_tau_z = sum_kz
    sum_tau_z -= end[..., None] * sum_z
    return moments_to_stats(count, sum_tau, sum_tau2, sum_z, sum_z2, sum_tau_z, rate_hz)


def _frame_chunks(n_frames: int, chunk: int) -> list[tuple[int, int]]:
    return [(start, min(start + chunk, n_frames)) for start in range(0, n_frames, chunk)]


def _chunk_bytes(window: int, chunk: int, n_dims: int) -> int:
    """Bytes of one stream's (frames, dims) temporary in `_chunk_stats`."""
    return (chunk + window) * n_dims * 8


_CHUNK = 4096  # frames per chunk of cumulative sums (each chunk centred on its mean)


def _batch_window_stats(
    values: FloatArray, valid: BoolArray, window: int, rate_hz: float, chunk: int = _CHUNK
) -> tuple[FloatArray, FloatArray]:
    """Masked sliding-window variance and slope of (S, T, D) signals over the last `window` frames.

    Cumulative sums run chunk by chunk, each chunk centred on its own mean, so the sums stay
    small and the window differences keep their digits.
    """
    n_streams, n_frames, n_dims = values.shape
    variance = np.empty((n_streams, n_frames, n_dims))
    slope = np.empty((n_streams, n_frames, n_dims))
    for streams in _stream_blocks(n_streams, _chunk_bytes(window, chunk, n_dims)):
        for start, stop in _frame_chunks(n_frames, chunk):
            var, slp = _chunk_stats(values[streams], valid[streams], window, rate_hz, start, stop)
            variance[streams, start:stop] = var
            slope[streams, start:stop] = slp
    return variance, slope


def _body_signals(
    positions: FloatArray, quaternions: FloatArray, valid: BoolArray, bodies: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Body signals (B, T, 7) [position, sign-continuous quaternion] and, for `bodies`, their
    unit quaternions (B, T, 4; zeros elsewhere)."""
    body_quat = sign_continuous(safe_quaternions(quaternions, valid), valid)
    body_signal = np.concatenate([positions, body_quat], axis=-1)
    # Unit quaternions once per body (of a pair), not once per pair.
    unit = np.zeros_like(body_quat)
    unit[bodies] = _unit_quaternions(body_quat[bodies])
    return body_signal, unit


def _relative_signals(
    positions: FloatArray, unit: FloatArray, a: IntArray, b: IntArray, pair_valid: BoolArray
) -> FloatArray:
    """Relative signals (P, T, 7) of B in A's frame, sign-continuous, for pairs (a, b)."""
    n_frames = pair_valid.shape[-1]
    out = np.empty((len(a), n_frames, SIGNAL_DIMS))
    # The pose is per frame: computed over cache-sized runs of frames (a pose takes some forty
    # array operations); only the sign continuity needs the whole recording at once.
    run = max(1, _BLOCK_BYTES // (8 * 4 * max(len(a), 1)))
    for start in range(0, n_frames, run):
        frames = slice(start, start + run)
        out[:, frames, :3], out[:, frames, 3:] = _relative_pose_of_units(
            positions[b, frames] - positions[a, frames], unit[a, frames], unit[b, frames]
        )
    out[..., 3:] = sign_continuous(out[..., 3:], pair_valid)
    return out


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
    body_signal, unit = _body_signals(
        positions, quaternions, valid, np.unique(np.concatenate([pair_a, pair_b]))
    )
    pair_valid = valid[pair_a] & valid[pair_b]
    n_pairs, n_frames = pair_valid.shape
    rel_signal = np.empty((n_pairs, n_frames, SIGNAL_DIMS))
    for pairs in _stream_blocks(n_pairs, n_frames * SIGNAL_DIMS * 8):
        rel_signal[pairs] = _relative_signals(
            positions, unit, pair_a[pairs], pair_b[pairs], pair_valid[pairs]
        )
    return body_signal, rel_signal, pair_valid


@dataclass(frozen=True)
class FeatureBlock:
    """Features of some pairs over some frames, for some of the columns (one window)."""

    pairs: slice
    frames: slice
    columns: slice
    values: FloatArray  # (pairs, frames, 18)


def pair_feature_blocks(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: Sequence[int] | IntArray,
    pair_b: Sequence[int] | IntArray,
    windows: Sequence[int],
    rate_hz: float,
) -> Iterator[FeatureBlock]:
    """`batch_pair_features` block by block: every (pair, frame, column) exactly once.

    Each block is small (about `_BLOCK_BYTES` per temporary), so a caller that only needs,
    say, a weighted sum of the features never holds the whole (P, T, K) array: for 105 pairs
    of a 10-minute 120 Hz recording that is over a gigabyte.
    """
    a = np.asarray(pair_a, dtype=np.int64)
    b = np.asarray(pair_b, dtype=np.int64)
    body_signal, unit = _body_signals(
        positions, quaternions, valid, np.unique(np.concatenate([a, b]))
    )
    pair_valid = valid[a] & valid[b]
    n_pairs, n_frames = pair_valid.shape
    body_stats = [
        _batch_window_stats(body_signal, valid, window, rate_hz, _CHUNK) for window in windows
    ]
    block_bytes = max(_chunk_bytes(window, _CHUNK, SIGNAL_DIMS) for window in windows)
    for pairs in _stream_blocks(n_pairs, block_bytes):
        rel_signal = _relative_signals(positions, unit, a[pairs], b[pairs], pair_valid[pairs])
        for index, (window, (body_var, body_slope)) in enumerate(
            zip(windows, body_stats, strict=True)
        ):
            columns = slice(FEATURES_PER_WINDOW * index, FEATURES_PER_WINDOW * (index + 1))
            for start, stop in _frame_chunks(n_frames, _CHUNK):
                frames = slice(start, stop)
                rel_var, rel_slope = _chunk_stats(
                    rel_signal, pair_valid[pairs], window, rate_hz, start, stop
                )
                values = assemble_features(
                    body_var[:, frames],
                    body_slope[:, frames],
                    rel_var,
                    rel_slope,
                    a[pairs],
                    b[pairs],
                    pair_valid[pairs, frames],
                )
                yield FeatureBlock(pairs, frames, columns, values)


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
    for block in pair_feature_blocks(
        positions, quaternions, valid, pair_a, pair_b, windows, rate_hz
    ):
        features[block.pairs, block.frames, block.columns] = block.values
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
