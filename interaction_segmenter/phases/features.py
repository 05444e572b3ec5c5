"""Windowed motion features of body pairs (Baisero et al., IROS 2015, section III).

For a pair (A, B) at frame t, over the last `w` frames, each of these signals is summarised
by f = trace of its covariance (total variance) and g = |linear-regression slope| per
dimension (per second; the magnitude, so the direction of motion does not matter):

* the position and the sign-continuous quaternion of A and of B (their f and |g| summed),
* the relative pose of B in A's frame: p_rel = R_A^T (p_B - p_A), q_rel = q_A^-1 q_B.

That is 2 sources x (f_pos, f_quat, 3 |g_pos|, 4 |g_quat|) = 18 features per window length.
Several window lengths may be concatenated (multi-scale). A frame where A or B is missing
gets all-zero features, so it carries no evidence (its state potential vanishes).
Statistics use only the valid samples inside the window; fewer than two valid samples give
zero slope.

The computation is one compiled step per frame over all bodies and pairs
(`phases.feature_kernel`); this module drives it over a whole recording, chunk by chunk of
frames (`pair_feature_rows`, `batch_pair_features`), and `phases.streaming_features` drives it
once per frame live. Both run the same machine code from the same state, so a live run gives
the offline features bit for bit (tested).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.phases.feature_kernel import (
    FEATURES_PER_WINDOW,
    SIGNAL_DIMS,
    ZERO_NORM,
    FeatureState,
    IntArray,
    relative_step,
    unit_rows,
)

__all__ = [
    "FEATURES_PER_WINDOW",
    "IDENTITY",
    "REFRESH_EVERY",
    "SIGNAL_DIMS",
    "FeatureRows",
    "IntArray",
    "batch_pair_features",
    "feature_names",
    "orientation_columns",
    "pair_feature_rows",
    "relative_pose",
    "window_samples",
]

REFRESH_EVERY = 4096  # frames between exact recounts of the window sums (live and offline)
_CHUNK = 512  # frames per compiled call offline (its outputs stay a few MB)
_PAIR_BLOCK = 16  # pairs per yielded block (see `pair_feature_rows`)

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


# The relative source's orientation features in each window's 18 (rel var_quat, rel slope_qx
# ... slope_qw): zero for a pair with a position-only body (`phases.layout`).
_REL_ORIENTATION = (10, 14, 15, 16, 17)
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def orientation_columns(n_windows: int) -> IntArray:
    """The columns that need both bodies' orientation, over `n_windows` windows."""
    return np.asarray(
        [FEATURES_PER_WINDOW * w + c for w in range(n_windows) for c in _REL_ORIENTATION],
        dtype=np.int64,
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


def relative_pose(
    pos_a: FloatArray, quat_a: FloatArray, pos_b: FloatArray, quat_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Pose of B in A's frame for (N, 3) / (N, 4) arrays: (R_A^T (p_B - p_A), q_A^-1 q_B),
    by the feature step's own kernels (`relative_step`)."""
    n = len(pos_a)
    positions = np.ascontiguousarray(np.concatenate([pos_a, pos_b]), dtype=np.float64)
    quaternions = np.ascontiguousarray(np.concatenate([quat_a, quat_b]), dtype=np.float64)
    unit = np.empty_like(quaternions)
    out = np.empty((n, SIGNAL_DIMS))
    index = np.arange(n, dtype=np.int64)
    if unit_rows(quaternions, unit) or relative_step(positions, unit, index, index + n, out, 0):
        raise ValueError(ZERO_NORM)
    return out[:, :3], out[:, 3:]


@dataclass(frozen=True)
class FeatureRows:
    """Features of some pairs over some frames for one window, feature-major."""

    pairs: slice
    frames: slice
    window: int  # index into the windows
    values: FloatArray  # (18, pairs, frames), a view
    valid: BoolArray  # (pairs, frames) both bodies seen (elsewhere the features are zero)

    @property
    def columns(self) -> slice:
        """Their columns in the (P, T, K) layout of `batch_pair_features`."""
        return slice(FEATURES_PER_WINDOW * self.window, FEATURES_PER_WINDOW * (self.window + 1))


def _frame_major(values: np.ndarray, frames: slice, dtype: type) -> np.ndarray:
    """(B, T, ...) -> the frames' (L, B, ...), C-contiguous: what the live step is given."""
    return np.ascontiguousarray(np.moveaxis(values[:, frames], 1, 0), dtype=dtype)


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
    point: BoolArray | None = None,
) -> Iterator[FeatureRows]:
    """The features of `batch_pair_features`, chunk of frames by block of pairs: every
    (pair, frame, window) exactly once, feature-major.

    positions (B, T, 3), quaternions (B, T, 4) x y z w (either sign), valid (B, T); pair_a /
    pair_b index bodies; windows are lengths in frames; slopes are per second. Each block is
    small, so a caller that only needs, say, a weighted sum of the features never holds the
    whole (P, T, K) array: for 105 pairs of a 10-minute 120 Hz recording that is over a
    gigabyte. With `relative_out` (R, T, 7) and `relative_row` (P,) (the row of each pair
    there, -1: none), the pairs' relative signals (B's pose in A's frame, the quaternion
    sign-continuous) are kept too. `point` (B,): position-only bodies (their quaternion is
    taken as the identity; the orientation columns of their pairs are zero).
    """
    valid = np.asarray(valid, dtype=bool)
    state = FeatureState.empty(len(valid), pair_a, pair_b, windows)
    a, b = state.pair_a, state.pair_b
    point = None if point is None or not np.any(point) else np.asarray(point, dtype=bool)
    masked = np.zeros(0, np.int64) if point is None else np.flatnonzero(point[a] | point[b])
    free = orientation_columns(len(windows))[:, None]
    n_pairs, n_frames = a.size, valid.shape[-1]
    kept = None if relative_row is None else np.flatnonzero(np.asarray(relative_row) >= 0)
    for start in range(0, n_frames, _CHUNK):
        frames = slice(start, min(start + _CHUNK, n_frames))
        length = frames.stop - start
        out = np.empty((length, state.n_features, n_pairs))
        relative = np.empty((length, n_pairs, SIGNAL_DIMS))
        rotations = _frame_major(quaternions, frames, np.float64)
        if point is not None:
            rotations[:, point] = IDENTITY
        if state.frames(
            float(rate_hz),
            REFRESH_EVERY,
            _frame_major(positions, frames, np.float64),
            rotations,
            _frame_major(valid, frames, np.bool_),
            out,
            relative,
        ):
            raise ValueError(ZERO_NORM)
        if masked.size:
            out[:, free, masked] = 0.0
        if relative_out is not None and relative_row is not None and kept is not None:
            relative_out[relative_row[kept], frames] = np.moveaxis(relative[:, kept], 0, 1)
        pair_valid = valid[a, frames] & valid[b, frames]
        for lo in range(0, n_pairs, _PAIR_BLOCK):
            pairs = slice(lo, min(lo + _PAIR_BLOCK, n_pairs))
            for index in range(len(windows)):
                columns = slice(FEATURES_PER_WINDOW * index, FEATURES_PER_WINDOW * (index + 1))
                values = out[:, columns, pairs].transpose(1, 2, 0)
                yield FeatureRows(pairs, frames, index, values, pair_valid[pairs])


def batch_pair_features(
    positions: FloatArray,
    quaternions: FloatArray,
    valid: BoolArray,
    pair_a: Sequence[int] | IntArray,
    pair_b: Sequence[int] | IntArray,
    windows: Sequence[int],
    rate_hz: float,
    point: BoolArray | None = None,
) -> FloatArray:
    """Features (P, T, 18 * len(windows)) of every pair over a whole recording (the inputs
    of `pair_feature_rows`)."""
    n_frames = np.shape(valid)[-1]
    features = np.empty((len(pair_a), n_frames, FEATURES_PER_WINDOW * len(windows)))
    rows_of = pair_feature_rows(
        positions, quaternions, valid, pair_a, pair_b, windows, rate_hz, point=point
    )
    for rows in rows_of:
        features[rows.pairs, rows.frames, rows.columns] = np.moveaxis(rows.values, 0, -1)
    return features
