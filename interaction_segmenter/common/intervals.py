"""Per-frame flags <-> time intervals [t_first, t_last] (phases, labels, segments)."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray


def states_to_intervals(times: FloatArray, states: BoolArray) -> list[tuple[float, float]]:
    """Maximal runs of True as [time of first frame, time of last frame] intervals."""
    flags = np.asarray(states, dtype=bool)
    if flags.size == 0:
        return []
    edges = np.diff(np.concatenate([[False], flags, [False]]).astype(np.int8))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    return [(float(times[a]), float(times[b])) for a, b in zip(starts, stops, strict=True)]


def intervals_to_states(times: FloatArray, intervals: list[tuple[float, float]]) -> BoolArray:
    """Per-frame flags: True where t0 <= time <= t1 for some interval."""
    flags = np.zeros(len(times), dtype=bool)
    for t0, t1 in intervals:
        flags |= (times >= t0) & (times <= t1)
    return flags
