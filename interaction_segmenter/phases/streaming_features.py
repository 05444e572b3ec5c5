"""Windowed pair features one frame at a time (the live tracker's), O(1) per frame.

`StreamingPairFeatures` computes what `phases.features.batch_pair_features` computes for a whole
recording, to rounding (tested), from running masked moments over a ring buffer of the last
`w` frames. The sums are kept around a per-stream reference value and in window-relative time
and recomputed exactly from the ring now and then, so long live runs do not drift; the
definitions of the features are those of `phases.features`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.phases.features import (
    FEATURES_PER_WINDOW,
    SIGNAL_DIMS,
    IntArray,
    assemble_features,
    moments_to_stats,
    relative_pose,
    safe_quaternions,
)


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
        variance, slope = moments_to_stats(  # dimensions first
            self.count,
            self.sum_tau,
            self.sum_tau2,
            self.sum_z.T,
            self.sum_z2.T,
            self.sum_tau_z.T,
            rate_hz,
        )
        return variance.T, slope.T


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
            _RunningWindowMoments(n_bodies, SIGNAL_DIMS, w, refresh_every) for w in windows
        ]
        self.rel_moments = [
            _RunningWindowMoments(n_pairs, SIGNAL_DIMS, w, refresh_every) for w in windows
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
        body_quat = self.body_sign.apply(safe_quaternions(quaternions, valid), valid)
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
                assemble_features(
                    body_var, body_slope, rel_var, rel_slope, self.pair_a, self.pair_b, pair_valid
                )
            )
        return np.concatenate(blocks, axis=-1)
