"""The live side: progress along the reference demonstration, and the stiffness setpoints.

`ProgressTracker` is open-end DTW run one query frame at a time: D_t[j] = c_t(j) +
min(D_{t-1}[j], D_{t-1}[j-1], ..., D_{t-1}[j-max_skip]), with c_t(j) the squared distance of the
current alignment features to reference frame j. Every path has exactly one step per query
frame, so the cumulative costs of all reference frames are comparable and the best one is the
current progress. Staying on j (a pause) and skipping up to ``max_skip`` frames (an execution up
to that many times faster than the reference) are both allowed; the reported progress never goes
back (monotone). `track` is the batch function: the same class over a whole array.

`StiffnessScheduler` turns progress into setpoints: the stiffness of the current segment, or a
safe stiffness while the inputs are stale; rate-limited per axis (ramps across segment changes)
and clamped. It never returns NaN and never leaves the clamps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.segmentation import ALL_AXES, Segment

FloatArray = NDArray[np.float64]


class ProgressTracker:
    def __init__(self, reference: FloatArray, max_skip: int = 3, start_slack: int = 5) -> None:
        if reference.ndim != 2 or len(reference) < 2:
            raise ValueError("reference features must be (T >= 2, F)")
        self.reference = np.asarray(reference, dtype=np.float64)
        self.max_skip = max(1, int(max_skip))
        self.start_slack = max(1, int(start_slack))
        self.reset()

    def reset(self) -> None:
        self._cost: FloatArray | None = None
        self.progress = 0

    def step(self, features: FloatArray) -> int:
        """Advance by one query frame; returns the progress index (monotone)."""
        row = np.asarray(features, dtype=np.float64)
        if not np.isfinite(row).all():
            return self.progress  # a bad frame is skipped, not learned from
        local = ((self.reference - row) ** 2).sum(axis=1)
        if self._cost is None:
            cost = np.full(len(local), np.inf)
            cost[: self.start_slack] = local[: self.start_slack]
        else:
            previous = self._cost
            best = previous.copy()
            for skip in range(1, self.max_skip + 1):
                best[skip:] = np.minimum(best[skip:], previous[:-skip])
            cost = local + best
        cost -= cost.min()  # only differences matter; keeps the numbers small
        self._cost = cost
        self.progress = max(self.progress, int(np.argmin(cost)))
        return self.progress


def track(reference: FloatArray, query: FloatArray, max_skip: int = 3) -> NDArray[np.intp]:
    """Batch: the progress index after every query row."""
    tracker = ProgressTracker(reference, max_skip)
    return np.asarray([tracker.step(row) for row in query], dtype=np.intp)


@dataclass(frozen=True)
class Limits:
    k_min: tuple[float, float]  # translational N/m, rotational Nm/rad
    k_max: tuple[float, float]
    max_rate: tuple[float, float]  # per second
    safe: tuple[float, float]  # stiffness while inputs are stale

    def __post_init__(self) -> None:
        for i in range(2):
            if not 0.0 <= self.k_min[i] <= self.k_max[i]:
                raise ValueError("need 0 <= k_min <= k_max")
            if not self.max_rate[i] > 0.0:
                raise ValueError("max_rate must be > 0")
            if not self.k_min[i] <= self.safe[i] <= self.k_max[i]:
                raise ValueError("the safe stiffness must lie within [k_min, k_max]")

    def per_axis(self, pair: tuple[float, float]) -> FloatArray:
        return np.array([pair[0]] * 3 + [pair[1]] * 3, dtype=np.float64)


@dataclass
class Setpoint:
    stiffness: FloatArray  # (6,)
    segment_index: int
    segment: Segment
    stale: bool


class StiffnessScheduler:
    def __init__(self, segments: list[Segment], limits: Limits) -> None:
        if not segments:
            raise ValueError("no segments")
        self.segments = segments
        self.limits = limits
        self._ends = np.array([s.t_end for s in segments[:-1]])
        self._low = limits.per_axis(limits.k_min)
        self._high = limits.per_axis(limits.k_max)
        self._rate = limits.per_axis(limits.max_rate)
        self._safe = limits.per_axis(limits.safe)
        self.current = self._safe.copy()
        self._last_time: float | None = None

    def segment_index(self, reference_time: float) -> int:
        return int(np.searchsorted(self._ends, reference_time, side="right"))

    def update(self, now: float, reference_time: float, stale: bool) -> Setpoint:
        index = self.segment_index(reference_time)
        segment = self.segments[index]
        if stale:
            target = self._safe
        else:
            target = np.array([segment.stiffness[a] for a in ALL_AXES], dtype=np.float64)
            target = np.where(np.isfinite(target), target, self._safe)
        dt = 0.0 if self._last_time is None else max(0.0, now - self._last_time)
        self._last_time = now
        step = np.clip(target - self.current, -self._rate * dt, self._rate * dt)
        self.current = np.clip(self.current + step, self._low, self._high)
        return Setpoint(self.current.copy(), index, segment, stale)
