"""The live side: progress along the reference demonstration, and the segment it is in.

`ProgressTracker` is open-end DTW run one query frame at a time: D_t[j] = c_t(j) +
min(D_{t-1}[j], D_{t-1}[j-1], ..., D_{t-1}[j-max_skip]), with c_t(j) the squared distance of the
current alignment features to reference frame j. Every path has exactly one step per query
frame, so the cumulative costs of all reference frames are comparable and the best one is the
current progress. Staying on j (a pause) and skipping up to ``max_skip`` frames (an execution up
to that many times faster than the reference) are both allowed. The reported progress never goes
back (monotone) and moves at most ``max_skip`` frames per step, as a path can: one frame whose
costs favour a far reference frame cannot carry it there at once. With ``cost_cap`` each
feature's squared difference is capped (a truncated cost): one frame can then shift the
cumulative costs by at most ``cost_cap`` per feature. `match_cost` is the local cost at the
current progress per feature (how well the present looks like the reference there): the
runtime's confidence. `track` is the batch function: the same class over a whole array.

`SegmentSchedule` maps reference time to the segment it lies in. The stiffness itself goes
through `control.guard.SetpointGuard` (clamps, ramps, the safe fallback).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.guard import Limits  # noqa: F401 (its former home)
from interaction_segmenter.control.segmentation import ALL_AXES, Segment

FloatArray = NDArray[np.float64]


class ProgressTracker:
    def __init__(
        self,
        reference: FloatArray,
        max_skip: int = 3,
        start_slack: int = 5,
        cost_cap: float | None = None,
    ) -> None:
        if reference.ndim != 2 or len(reference) < 2:
            raise ValueError("reference features must be (T >= 2, F)")
        if cost_cap is not None and not cost_cap > 0:
            raise ValueError("cost_cap must be > 0")
        self.reference = np.asarray(reference, dtype=np.float64)
        self.max_skip = max(1, int(max_skip))
        self.start_slack = max(1, int(start_slack))
        self.cost_cap = cost_cap
        self.reset()

    def reset(self) -> None:
        self._cost: FloatArray | None = None
        self._started = False
        self.progress = 0
        self.match_cost = 0.0

    def step(self, features: FloatArray) -> int:
        """Advance by one query frame; returns the progress index (monotone)."""
        row = np.asarray(features, dtype=np.float64)
        if not np.isfinite(row).all():
            return self.progress  # a bad frame is skipped, not learned from
        squared = (self.reference - row) ** 2
        if self.cost_cap is not None:
            squared = np.minimum(squared, self.cost_cap)
        local = squared.sum(axis=1)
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
        target = int(np.argmin(cost))
        if self._started:
            target = min(target, self.progress + self.max_skip)
        self._started = True
        self.progress = max(self.progress, target)
        self.match_cost = float(local[self.progress]) / self.reference.shape[1]
        return self.progress


def track(
    reference: FloatArray, query: FloatArray, max_skip: int = 3, cost_cap: float | None = None
) -> NDArray[np.intp]:
    """Batch: the progress index after every query row."""
    tracker = ProgressTracker(reference, max_skip, cost_cap=cost_cap)
    return np.asarray([tracker.step(row) for row in query], dtype=np.intp)


class SegmentSchedule:
    def __init__(self, segments: list[Segment]) -> None:
        if not segments:
            raise ValueError("no segments")
        self.segments = segments
        self._ends = np.array([s.t_end for s in segments[:-1]])

    def index(self, reference_time: float) -> int:
        return int(np.searchsorted(self._ends, reference_time, side="right"))

    def stiffness(self, index: int) -> FloatArray:
        """(6,) the segment's stiffness [x y z rx ry rz] in its reference frame."""
        segment = self.segments[index]
        return np.array([segment.stiffness[a] for a in ALL_AXES], dtype=np.float64)
