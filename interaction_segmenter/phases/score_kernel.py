"""The CRF's unary score of a frame's pairs, w . transform(features / scale): one compiled
step (`score_step`), called once per frame live (`InteractionModel.frame_score`) and in a
compiled loop over the frames offline (`score_rows`, `InteractionModel.feature_score`), so
both give the same bits; `transform_values` applies the same transform to whole arrays for
training (`InteractionModel.prepare`).
"""

from __future__ import annotations

import numpy as np

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import FloatArray


@compiled
def _transformed(value: float, sqrt: bool) -> float:
    """The CRF's input transform of a scaled feature: sqrt(1 + |x|) - 1 when `sqrt` (it
    compresses the heavy tail of variances and speeds and is smooth at 0), else x."""
    if sqrt:
        return np.sqrt(abs(value) + 1.0) - 1.0
    return value


@compiled
def score_step(
    features: FloatArray,
    scale: FloatArray,
    weights: FloatArray,
    sqrt: bool,
    window_columns: int,
    part: FloatArray,
    out: FloatArray,
) -> None:
    """out (n,) = the CRF's unary score w . transform(features / scale) of a frame's pairs,
    features (K, n) (feature-major: the loop over pairs runs over contiguous memory): each
    window's `window_columns` (18) columns summed in order (into `part` (n,)), the windows'
    sums added, as the offline scoring adds them window by window."""
    n_pairs = features.shape[1]
    out[:] = 0.0
    for lo in range(0, features.shape[0], window_columns):
        part[:] = 0.0
        for k in range(lo, min(lo + window_columns, features.shape[0])):
            for i in range(n_pairs):
                part[i] += _transformed(features[k, i] / scale[k], sqrt) * weights[k]
        for i in range(n_pairs):
            out[i] += part[i]


@compiled
def score_rows(
    rows: FloatArray,
    scale: FloatArray,
    weights: FloatArray,
    sqrt: bool,
    window_columns: int,
    out: FloatArray,
) -> None:
    """`score_step` over the frames of feature-major rows (K, n, L) into out (n, L); each
    frame's features are copied to a C-contiguous (K, n) first, as the live step is given
    them, so the step runs as the same machine code (and its loop over pairs vectorises)."""
    frame = np.empty((rows.shape[0], rows.shape[1]))
    part, score = np.empty(rows.shape[1]), np.empty(rows.shape[1])
    for t in range(rows.shape[2]):
        for k in range(rows.shape[0]):
            for i in range(rows.shape[1]):
                frame[k, i] = rows[k, i, t]
        score_step(frame, scale, weights, sqrt, window_columns, part, score)
        for i in range(rows.shape[1]):
            out[i, t] = score[i]


@compiled
def transform_values(values: FloatArray, scale: FloatArray, sqrt: bool, out: FloatArray) -> None:
    """out (N, K) = transform(values / scale) elementwise (`_transformed`), for the CRF's
    training on whole feature arrays."""
    for i in range(values.shape[0]):
        for k in range(values.shape[1]):
            out[i, k] = _transformed(values[i, k] / scale[k], sqrt)
