"""Piecewise minimum-jerk trajectories through keyframe poses, evaluated at any times.

Between consecutive keyframes the pose follows a minimum-jerk time scaling (it stops at
every keyframe, like a human point-to-point movement). Implemented as ordinary linear /
slerp interpolation in a warped time, so scipy's `Slerp` does the rotation part in bulk.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from interaction_segmenter.sim.motion import FloatArray, minimum_jerk


class KeyframeTrajectory:
    def __init__(self, times: FloatArray, positions: FloatArray, rotations: Rotation) -> None:
        if len(times) < 2 or np.any(np.diff(times) <= 0):
            raise ValueError("keyframe times must be at least two and strictly increasing")
        self.times = np.asarray(times, dtype=np.float64)
        self.positions = np.asarray(positions, dtype=np.float64)
        self.rotations = rotations
        self._slerp = Slerp(self.times, rotations)

    def _warped(self, t: FloatArray) -> FloatArray:
        clipped = np.clip(t, self.times[0], self.times[-1])
        segment = np.clip(
            np.searchsorted(self.times, clipped, side="right") - 1, 0, len(self.times) - 2
        )
        start, end = self.times[segment], self.times[segment + 1]
        return np.asarray(start + minimum_jerk((clipped - start) / (end - start)) * (end - start))

    def positions_at(self, t: FloatArray) -> FloatArray:
        warped = self._warped(t)
        return np.stack([np.interp(warped, self.times, self.positions[:, d]) for d in range(3)], 1)

    def rotations_at(self, t: FloatArray) -> Rotation:
        return self._slerp(self._warped(t))
