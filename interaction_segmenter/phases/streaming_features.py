"""Windowed pair features one frame at a time (the live tracker's), O(1) per frame.

`StreamingPairFeatures` calls the feature stage's one compiled step (`phases.feature_kernel`)
once per frame: the same machine code, from the same state, as the offline loop of
`phases.features.batch_pair_features`, so a live run gives the offline features bit for bit
(tested). Its construction compiles the step (or loads it from numba's cache) first, so a node
that builds its tracker before it subscribes never delays its first frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.phases.feature_kernel import (
    SIGNAL_DIMS,
    ZERO_NORM,
    FeatureState,
    IntArray,
)
from interaction_segmenter.phases.features import (
    FEATURES_PER_WINDOW,
    IDENTITY,
    REFRESH_EVERY,
    orientation_columns,
)
from interaction_segmenter.phases.score_kernel import score_step

_warm = False


def warm_up() -> None:
    """Compile, or load from numba's cache, the live feature and score steps (a tiny frame
    through each), so that the first real frame does not wait for it. Idempotent."""
    global _warm
    if _warm:
        return
    features = StreamingPairFeatures(2, [0], [1], [2], 1.0, warm=False)
    raw = features.update(np.zeros((2, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), np.ones(2, bool))
    scale, weights = np.ones(FEATURES_PER_WINDOW), np.zeros(FEATURES_PER_WINDOW)
    score = np.empty(1)
    score_step(np.ascontiguousarray(raw.T), scale, weights, True, FEATURES_PER_WINDOW, score, score)
    _warm = True


class StreamingPairFeatures:
    """The same features as `batch_pair_features`, one frame at a time (O(1) per frame)."""

    def __init__(
        self,
        n_bodies: int,
        pair_a: Sequence[int] | IntArray,
        pair_b: Sequence[int] | IntArray,
        windows: Sequence[int],
        rate_hz: float,
        refresh_every: int = REFRESH_EVERY,
        warm: bool = True,
        point: BoolArray | None = None,
    ):
        """`point` (B,): position-only bodies, as in `pair_feature_rows`."""
        if warm:
            warm_up()
        self.state = FeatureState.empty(n_bodies, pair_a, pair_b, windows)
        self.pair_a, self.pair_b = self.state.pair_a, self.state.pair_b
        self.point = None if point is None or not np.any(point) else np.asarray(point, bool)
        self._masked = (
            np.zeros(0, np.int64)
            if self.point is None
            else np.flatnonzero(self.point[self.pair_a] | self.point[self.pair_b])
        )
        self._free = orientation_columns(len(windows))[:, None]
        self.n_bodies = n_bodies
        self.rate_hz = float(rate_hz)
        self.refresh_every = int(refresh_every)
        # The newest frame's relative poses and pair validity (constraint extraction reuses
        # them): views of the step's state, rewritten by every update.
        pairs = self.state.signal[n_bodies:]
        self.last_relative_positions: FloatArray = pairs[:, :3]
        self.last_relative_quaternions: FloatArray = pairs[:, 3:SIGNAL_DIMS]
        self.last_pair_valid: BoolArray = self.state.stream_valid[n_bodies:]

    @property
    def n_features(self) -> int:
        return self.state.n_features

    def update(
        self, positions: FloatArray, quaternions: FloatArray, valid: BoolArray
    ) -> FloatArray:
        """Add one frame (positions (B, 3), quaternions (B, 4), valid (B,)); features (P, K)."""
        shape = (self.n_bodies,)
        positions = np.ascontiguousarray(positions, dtype=np.float64)
        quaternions = np.ascontiguousarray(quaternions, dtype=np.float64)
        valid = np.ascontiguousarray(valid, dtype=bool)
        if positions.shape != (*shape, 3) or quaternions.shape != (*shape, 4):
            raise ValueError(
                f"a frame is positions ({shape[0]}, 3) and quaternions ({shape[0]}, 4)"
            )
        if valid.shape != shape:
            raise ValueError(f"a frame's valid flags are ({shape[0]},)")
        if self.point is not None:
            quaternions = quaternions.copy()  # the caller's frame stays as it was
            quaternions[self.point] = IDENTITY
        out = np.empty((self.n_features, self.pair_a.size))  # the step writes feature-major
        if self.state.step(self.rate_hz, self.refresh_every, positions, quaternions, valid, out):
            raise ValueError(ZERO_NORM)
        if self._masked.size:
            out[self._free, self._masked] = 0.0
        return out.T
