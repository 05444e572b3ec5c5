"""Multi-dimensional dynamic time warping with a Sakoe-Chiba band, and what hangs off it.

The implementation is dtaidistance's C kernel (``dtw_ndim``, squared Euclidean inner distance):
``test/bench/test_bench_control.py`` compares it with tslearn and with the vectorised numpy
version here (`dtw_path_numpy`, kept as the readable reference and the benchmark's baseline).
dtaidistance and tslearn were about as fast, 20-70x the numpy version; dtaidistance needs no
JIT compilation (tslearn's numba costs 10-17 s on a process's first call) (docs/control.md).
Both use the same band, dtaidistance's: cell (i, j) is allowed when
``i - w - max(0, n - m) < j < i + w + max(0, m - n)`` (w = the window in frames).

Warping paths are kept: `warp_onto_reference` averages a demonstration's frames matched to each
reference frame, and `reference_to_demo_time` maps a time on the reference clock back to the
demonstration's own clock.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def band_frames(n_reference: int, band: float) -> int:
    """The band as a window in frames: a fraction of the reference length, at least 2 (the
    difference in length is added by the band's definition, see the module docstring)."""
    return max(2, round(band * n_reference))


def dtw_path(a: FloatArray, b: FloatArray, window: int) -> tuple[float, IntArray]:
    """Optimal warping path (L, 2) of rows of `a` onto rows of `b` and its cost (sum of squared
    distances along the path)."""
    from dtaidistance import dtw_ndim

    a64 = np.ascontiguousarray(a, dtype=np.float64)
    b64 = np.ascontiguousarray(b, dtype=np.float64)
    path = np.asarray(dtw_ndim.warping_path(a64, b64, window=window, use_c=True), dtype=np.intp)
    cost = float(((a64[path[:, 0]] - b64[path[:, 1]]) ** 2).sum())
    return cost, path


def dtw_distance(a: FloatArray, b: FloatArray, window: int) -> float:
    """sqrt of the optimal path cost (dtaidistance's convention), without the path."""
    from dtaidistance import dtw_ndim

    a64 = np.ascontiguousarray(a, dtype=np.float64)
    b64 = np.ascontiguousarray(b, dtype=np.float64)
    return float(dtw_ndim.distance(a64, b64, window=window, use_c=True))


def dtw_path_numpy(a: FloatArray, b: FloatArray, window: int) -> tuple[float, IntArray]:
    """The same DTW in numpy: the cumulative cost is filled one anti-diagonal at a time (every
    cell of an anti-diagonal depends only on the two before it), then backtracked."""
    n, m = len(a), len(b)
    cost = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2) if n * m <= 4_000_000 else None
    i_index = np.arange(n)
    low = i_index - window - max(0, n - m) + 1  # allowed j per row: low <= j < high
    high = i_index + window + max(0, m - n)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for diagonal in range(n + m - 1):
        i = np.arange(max(0, diagonal - m + 1), min(n, diagonal + 1))
        j = diagonal - i
        inside = (j >= low[i]) & (j < high[i])
        i, j = i[inside], j[inside]
        if len(i) == 0:
            continue
        local = cost[i, j] if cost is not None else ((a[i] - b[j]) ** 2).sum(axis=1)
        best = np.minimum(np.minimum(acc[i, j], acc[i, j + 1]), acc[i + 1, j])
        acc[i + 1, j + 1] = local + best
    path = [(n - 1, m - 1)]
    row, col = n, m
    while (row, col) != (1, 1):
        steps = ((row - 1, col - 1), (row - 1, col), (row, col - 1))
        row, col = min(steps, key=lambda s: float(acc[s]))
        path.append((row - 1, col - 1))
    return float(acc[n, m]), np.asarray(path[::-1], dtype=np.intp)


def medoid(features: Sequence[FloatArray], band: float) -> tuple[int, FloatArray]:
    """Index of the demonstration with the least summed DTW distance to the others, and the
    (D, D) distance matrix."""
    n = len(features)
    distances = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            window = band_frames(max(len(features[i]), len(features[j])), band)
            distances[i, j] = distances[j, i] = dtw_distance(features[i], features[j], window)
    return int(np.argmin(distances.sum(axis=1))), distances


def warp_onto_reference(values: FloatArray, path: IntArray, n_reference: int) -> FloatArray:
    """(n_reference, ...) mean of the demonstration's rows matched to each reference frame;
    `path` has columns (reference index, demo index) and covers every reference frame."""
    flat = values.reshape(len(values), -1)
    sums = np.zeros((n_reference, flat.shape[1]))
    np.add.at(sums, path[:, 0], flat[path[:, 1]])
    counts = np.bincount(path[:, 0], minlength=n_reference).astype(np.float64)
    return np.asarray((sums / counts[:, None]).reshape((n_reference, *values.shape[1:])))


def reference_to_demo_index(path: IntArray, n_reference: int) -> FloatArray:
    """(n_reference,) mean demo frame index matched to each reference frame (non-decreasing)."""
    sums = np.bincount(path[:, 0], weights=path[:, 1].astype(np.float64), minlength=n_reference)
    counts = np.bincount(path[:, 0], minlength=n_reference)
    return np.asarray(sums / counts)


def reference_to_demo_time(
    t_reference: float | FloatArray,
    path: IntArray,
    reference_times: FloatArray,
    demo_times: FloatArray,
) -> FloatArray:
    """Times on the reference clock mapped onto the demonstration's own clock."""
    index = reference_to_demo_index(path, len(reference_times))
    demo_index = np.interp(t_reference, reference_times, index)
    return np.asarray(np.interp(demo_index, np.arange(len(demo_times)), demo_times))
