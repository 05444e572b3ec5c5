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
over all pairs, from cumulative sums) and `StreamingPairFeatures` (one frame at a time, O(1)
per frame from running sums over a ring buffer). Statistics use only the valid samples inside
the window; fewer than two valid samples give zero slope.

The running sums are kept around a per-stream reference value and in window-relative time, so
that variances of millimetre motion a metre away from the origin do not lose their digits to
cancellation, and they are recomputed exactly from the ring buffer now and then to stop
rounding drift over long live runs. These moment formulas are this project's own: no library
computes masked sliding-window regressions incrementally.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from interaction_segmenter.core.types import BoolArray, FloatArray

IntArray = NDArray[np.int64]

FEATURES_PER_WINDOW = 18
_SIGNAL_DIMS = 7  # 3 position + 4 quaternion components per signal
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


def _safe_quaternions(quaternions: FloatArray, valid: BoolArray) -> FloatArray:
    """Identity where a sample is missing, so Rotation never sees the readers' zero quaternions."""
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    return np.where(valid[..., None], quaternions, identity)


def relative_pose(
    pos_a: FloatArray, quat_a: FloatArray, pos_b: FloatArray, quat_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Pose of B in A's frame for (N, 3) / (N, 4) arrays: (R_A^T (p_B - p_A), q_A^-1 q_B)."""
    rot_a_inv = Rotation.from_quat(quat_a).inv()
    rel_pos = rot_a_inv.apply(pos_b - pos_a)
    rel_quat = (rot_a_inv * Rotation.from_quat(quat_b)).as_quat()
    return np.asarray(rel_pos, dtype=np.float64), np.asarray(rel_quat, dtype=np.float64)


def _assemble(
    body_var: FloatArray,
    body_slope: FloatArray,
    rel_var: FloatArray,
    rel_slope: FloatArray,
    pair_a: IntArray,
    pair_b: IntArray,
    pair_valid: BoolArray,
) -> FloatArray:
    """18 features per pair from per-dimension variances / slopes (leading axes: stream, ...)."""
    summed_var = body_var[pair_a] + body_var[pair_b]
    summed_slope = np.abs(body_slope[pair_a]) + np.abs(body_slope[pair_b])
    parts = []
    for var, slope in ((summed_var, summed_slope), (rel_var, np.abs(rel_slope))):
        parts.append(var[..., 0:3].sum(axis=-1, keepdims=True))
        parts.append(var[..., 3:7].sum(axis=-1, keepdims=True))
        parts.append(slope)
    features = np.concatenate(parts, axis=-1)
    return np.where(pair_valid[..., None], features, 0.0)


def _moments_to_stats(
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
    n = count[..., None]
    safe_n = np.maximum(n, 1.0)
    mean = sum_z / safe_n
    variance = np.maximum(sum_z2 / safe_n - mean * mean, 0.0)
    variance = np.where(n > 0, variance, 0.0)
    denominator = (count * sum_tau2 - sum_tau * sum_tau)[..., None]
    numerator = n * sum_tau_z - sum_tau[..., None] * sum_z
    usable = denominator > 0.5  # integer-valued: 0 unless two distinct valid frames
    slope = np.where(usable, numerator / np.where(usable, denominator, 1.0), 0.0) * rate_hz
    return variance, slope


def _window_sums(series: FloatArray, lead: int, window: int) -> FloatArray:
    """Sums over the last `window` frames along axis 1, for the frames from `lead` on."""
    padded = np.concatenate(
        [np.zeros((series.shape[0], 1, *series.shape[2:])), np.cumsum(series, axis=1)], axis=1
    )
    hi = np.arange(lead, series.shape[1]) + 1
    lo = np.maximum(hi - window, 0)
    return np.asarray(padded[:, hi] - padded[:, lo])


def _batch_window_stats(
    values: FloatArray, valid: BoolArray, window: int, rate_hz: float, chunk: int = 4096
) -> tuple[FloatArray, FloatArray]:
    """Masked sliding-window variance and slope of (S, T, D) signals over the last `window` frames.

    Cumulative sums run chunk by chunk, each chunk centred on its own mean, so the sums stay
    small and the window differences keep their digits.
    """
    n_streams, n_frames, n_dims = values.shape
    variance = np.zeros((n_streams, n_frames, n_dims))
    slope = np.zeros((n_streams, n_frames, n_dims))
    for start in range(0, n_frames, chunk):
        stop = min(start + chunk, n_frames)
        lead = min(window - 1, start)
        seg_valid = valid[:, start - lead : stop].astype(np.float64)
        seg_values = values[:, start - lead : stop]
        counts = seg_valid.sum(axis=1)
        reference = (seg_values * seg_valid[..., None]).sum(axis=1) / np.maximum(counts, 1.0)[
            :, None
        ]
        z = (seg_values - reference[:, None, :]) * seg_valid[..., None]
        k = np.arange(seg_valid.shape[1], dtype=np.float64)

        count = _window_sums(seg_valid, lead, window)
        sum_k = _window_sums(seg_valid * k, lead, window)
        sum_k2 = _window_sums(seg_valid * k * k, lead, window)
        sum_z = _window_sums(z, lead, window)
        sum_z2 = _window_sums(z * z, lead, window)
        sum_kz = _window_sums(z * k[None, :, None], lead, window)
        # Window-relative time tau = k - end keeps the regression sums small and exact.
        end = np.arange(lead, seg_valid.shape[1], dtype=np.float64)[None, :]
        sum_tau = sum_k - end * count
        sum_tau2 = sum_k2 - 2.0 * end * sum_k + end * end * count
        sum_tau_z = sum_kz - end[..., None] * sum_z
        var, slp = _moments_to_stats(count, sum_tau, sum_tau2, sum_z, sum_z2, sum_tau_z, rate_hz)
        variance[:, start:stop] = var
        slope[:, start:stop] = slp
    return variance, slope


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
    body_quat = sign_continuous(_safe_quaternions(quaternions, valid), valid)
    body_signal = np.concatenate([positions, body_quat], axis=-1)
    pair_valid = valid[pair_a] & valid[pair_b]
    n_pairs, n_frames = pair_valid.shape
    rel_pos, rel_quat = relative_pose(
        positions[pair_a].reshape(-1, 3),
        body_quat[pair_a].reshape(-1, 4),
        positions[pair_b].reshape(-1, 3),
        body_quat[pair_b].reshape(-1, 4),
    )
    rel_quat = sign_continuous(rel_quat.reshape(n_pairs, n_frames, 4), pair_valid)
    rel_signal = np.concatenate([rel_pos.reshape(n_pairs, n_frames, 3), rel_quat], axis=-1)
    return body_signal, rel_signal, pair_valid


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
    a = np.asarray(pair_a, dtype=np.int64)
    b = np.asarray(pair_b, dtype=np.int64)
    body_signal, rel_signal, pair_valid = pair_signals(positions, quaternions, valid, a, b)
    blocks = []
    for window in windows:
        body_var, body_slope = _batch_window_stats(body_signal, valid, window, rate_hz)
        rel_var, rel_slope = _batch_window_stats(rel_signal, pair_valid, window, rate_hz)
        blocks.append(_assemble(body_var, body_slope, rel_var, rel_slope, a, b, pair_valid))
    return np.concatenate(blocks, axis=-1)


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


class _RunningWindowMoments:
    """Masked moments of (S, D) signals over the last `window` frames, updated in O(S D)."""

    def __init__(self, n_streams: int, n_dims: int, window: int, refresh_every: int = 4096):
        self.window = window
        self.refresh_every = max(refresh_every, window)
        self.buffer = np.zeros((window, n_streams, n_dims))  # centred values z = x - reference
        self.buffer_valid = np.zeros((window, n_streams), dtype=bool)
        self.head = 0  # slot of the oldest sample, overwritten next
        self.reference = np.zeros((n_streams, n_dims))
        self.has_reference = np.zeros(n_streams, dtype=bool)
        self.count = np.zeros(n_streams)
        self.sum_tau = np.zeros(n_streams)
        self.sum_tau2 = np.zeros(n_streams)
        self.sum_z = np.zeros((n_streams, n_dims))
        self.sum_z2 = np.zeros((n_streams, n_dims))
        self.sum_tau_z = np.zeros((n_streams, n_dims))
        self.frames_since_refresh = 0

    def push(self, values: FloatArray, valid: BoolArray) -> None:
        new_reference = valid & ~self.has_reference
        self.reference[new_reference] = values[new_reference]
        self.has_reference |= valid
        z = np.where(valid[:, None], values - self.reference, 0.0)
        m_new = valid.astype(np.float64)
        m_old = self.buffer_valid[self.head].astype(np.float64)
        z_old = self.buffer[self.head]
        w = float(self.window)
        # Every sample ages by one frame (tau -> tau - 1) ...
        self.sum_tau_z -= self.sum_z
        self.sum_tau2 += -2.0 * self.sum_tau + self.count
        self.sum_tau -= self.count
        # ... the oldest leaves at tau = -w ...
        self.count -= m_old
        self.sum_tau += m_old * w
        self.sum_tau2 -= m_old * w * w
        self.sum_z -= m_old[:, None] * z_old
        self.sum_z2 -= m_old[:, None] * z_old * z_old
        self.sum_tau_z += (m_old * w)[:, None] * z_old
        # ... and the new one enters at tau = 0.
        self.count += m_new
        self.sum_z += z
        self.sum_z2 += z * z
        self.buffer[self.head] = z
        self.buffer_valid[self.head] = valid
        self.head = (self.head + 1) % self.window
        self.frames_since_refresh += 1
        if self.frames_since_refresh >= self.refresh_every:
            self._refresh()

    def _refresh(self) -> None:
        """Recompute every sum from the buffer (re-centred), discarding accumulated rounding."""
        self.frames_since_refresh = 0
        order = (self.head + np.arange(self.window)) % self.window  # oldest first
        z = self.buffer[order]
        mask = self.buffer_valid[order].astype(np.float64)
        count = mask.sum(axis=0)
        shift = (z * mask[..., None]).sum(axis=0) / np.maximum(count, 1.0)[:, None]
        z = (z - shift) * mask[..., None]
        self.buffer[order] = z
        self.reference += shift
        tau = np.arange(-self.window + 1, 1, dtype=np.float64)
        self.count = count
        self.sum_tau = tau @ mask
        self.sum_tau2 = (tau * tau) @ mask
        self.sum_z = z.sum(axis=0)
        self.sum_z2 = (z * z).sum(axis=0)
        self.sum_tau_z = np.einsum("t,tsd->sd", tau, z)

    def stats(self, rate_hz: float) -> tuple[FloatArray, FloatArray]:
        return _moments_to_stats(
            self.count,
            self.sum_tau,
            self.sum_tau2,
            self.sum_z,
            self.sum_z2,
            self.sum_tau_z,
            rate_hz,
        )


@dataclass
class _SignState:
    last: FloatArray
    seen: BoolArray

    def apply(self, quaternions: FloatArray, valid: BoolArray) -> FloatArray:
        dots = np.einsum("si,si->s", quaternions, self.last)
        flip = valid & self.seen & (dots < 0)
        out = np.where(flip[:, None], -quaternions, quaternions)
        self.last = np.where(valid[:, None], out, self.last)
        self.seen |= valid
        return out


class StreamingPairFeatures:
    """The same features as `batch_pair_features`, one frame at a time (O(1) per frame)."""

    def __init__(
        self,
        n_bodies: int,
        pair_a: Sequence[int] | IntArray,
        pair_b: Sequence[int] | IntArray,
        windows: Sequence[int],
        rate_hz: float,
        refresh_every: int = 4096,
    ):
        self.pair_a = np.asarray(pair_a, dtype=np.int64)
        self.pair_b = np.asarray(pair_b, dtype=np.int64)
        self.n_bodies = n_bodies
        self.rate_hz = rate_hz
        n_pairs = len(self.pair_a)
        self.body_sign = _SignState(np.zeros((n_bodies, 4)), np.zeros(n_bodies, dtype=bool))
        self.rel_sign = _SignState(np.zeros((n_pairs, 4)), np.zeros(n_pairs, dtype=bool))
        self.body_moments = [
            _RunningWindowMoments(n_bodies, _SIGNAL_DIMS, w, refresh_every) for w in windows
        ]
        self.rel_moments = [
            _RunningWindowMoments(n_pairs, _SIGNAL_DIMS, w, refresh_every) for w in windows
        ]
        # The newest frame's relative poses (constraint extraction reuses them).
        self.last_relative_positions = np.zeros((n_pairs, 3))
        self.last_relative_quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (n_pairs, 1))
        self.last_pair_valid = np.zeros(n_pairs, dtype=bool)

    @property
    def n_features(self) -> int:
        return FEATURES_PER_WINDOW * len(self.body_moments)

    def update(
        self, positions: FloatArray, quaternions: FloatArray, valid: BoolArray
    ) -> FloatArray:
        """Add one frame (positions (B, 3), quaternions (B, 4), valid (B,)); features (P, K)."""
        valid = np.asarray(valid, dtype=bool)
        body_quat = self.body_sign.apply(_safe_quaternions(quaternions, valid), valid)
        pair_valid = valid[self.pair_a] & valid[self.pair_b]
        rel_pos, rel_quat = relative_pose(
            positions[self.pair_a],
            body_quat[self.pair_a],
            positions[self.pair_b],
            body_quat[self.pair_b],
        )
        rel_quat = self.rel_sign.apply(rel_quat, pair_valid)
        self.last_relative_positions = rel_pos
        self.last_relative_quaternions = rel_quat
        self.last_pair_valid = pair_valid
        body_signal = np.concatenate([positions, body_quat], axis=-1)
        rel_signal = np.concatenate([rel_pos, rel_quat], axis=-1)
        blocks = []
        for body_moments, rel_moments in zip(self.body_moments, self.rel_moments, strict=True):
            body_moments.push(body_signal, valid)
            rel_moments.push(rel_signal, pair_valid)
            body_var, body_slope = body_moments.stats(self.rate_hz)
            rel_var, rel_slope = rel_moments.stats(self.rate_hz)
            blocks.append(
                _assemble(
                    body_var, body_slope, rel_var, rel_slope, self.pair_a, self.pair_b, pair_valid
                )
            )
        return np.concatenate(blocks, axis=-1)
