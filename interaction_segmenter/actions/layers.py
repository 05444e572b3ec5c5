"""Segments from the winning layers, layer names, and scoring after the optimal permutation.

Layer ids of a CLM run are arbitrary. Two ways to name them:

* `name_layers_by_prototypes` (no labels needed; what `segment` and the node use): the model
  keeps anchor frames of every training label; a layer gets the label whose anchors it
  interacts with most strongly through the learned interactions (mean f between the layer's
  frames and the anchors, the frame-index column set to its neutral value since indices of two
  recordings do not compare). Several layers may get the same label.
* `assign_layers_to_labels` (labels given): the one-to-one layer -> label assignment with the
  most agreeing frames (`scipy.optimize.linear_sum_assignment`); surplus layers stay unnamed.
  `permutation_accuracy` is the share of frames whose layer is mapped to their label by it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

IntArray = NDArray[np.intp]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Segment:
    start: int  # first frame (inclusive)
    end: int  # last frame (inclusive)
    layer: int
    label: str
    confidence: float


def runs(winners: IntArray) -> list[tuple[int, int, int]]:
    """(start, end inclusive, layer) of every run of one layer."""
    if len(winners) == 0:
        return []
    edges = np.flatnonzero(np.diff(winners)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(winners) - 1]])
    return [(int(s), int(e), int(winners[s])) for s, e in zip(starts, ends, strict=True)]


def support_margin(support: FloatArray, winners: IntArray) -> FloatArray:
    """Per frame in [0, 1]: how far the winner's lateral support leads the runner-up's."""
    if support.shape[1] < 2:
        return np.ones(len(winners))
    win = support[np.arange(len(winners)), winners]
    others = support.copy()
    others[np.arange(len(winners)), winners] = -np.inf
    second = others.max(axis=1)
    scale = np.maximum(np.abs(win) + np.abs(second), 1e-12)
    return np.clip((win - second) / scale, 0.0, 1.0)


def segments(winners: IntArray, names: Sequence[str], margin: FloatArray) -> list[Segment]:
    return [
        Segment(s, e, layer, names[layer], float(margin[s : e + 1].mean()))
        for s, e, layer in runs(winners)
    ]


def assign_layers_to_labels(
    winners: IntArray, labels: Sequence[str], n_layers: int
) -> dict[int, str]:
    names = sorted(set(labels))
    index = {name: i for i, name in enumerate(names)}
    agree = np.zeros((n_layers, len(names)))
    label_ids = np.array([index[label] for label in labels], dtype=np.intp)
    np.add.at(agree, (np.asarray(winners, dtype=np.intp), label_ids), 1.0)
    rows, cols = linear_sum_assignment(-agree)
    return {int(r): names[c] for r, c in zip(rows, cols, strict=True) if agree[r, c] > 0}


def permutation_accuracy(winners: IntArray, labels: Sequence[str], n_layers: int) -> float:
    mapping = assign_layers_to_labels(winners, labels, n_layers)
    hits = sum(mapping.get(int(w)) == label for w, label in zip(winners, labels, strict=True))
    return hits / max(1, len(labels))


def label_accuracy(predicted: Sequence[str], labels: Sequence[str]) -> float:
    return float(np.mean([p == t for p, t in zip(predicted, labels, strict=True)]))


def best_permutation_accuracy(predicted: Sequence[int], labels: Sequence[str]) -> float:
    """The same for any integer group ids (FFNN classes, HMM states)."""
    groups = np.asarray(predicted, dtype=np.intp)
    return permutation_accuracy(groups, labels, int(groups.max()) + 1 if len(groups) else 0)


def name_layers_by_prototypes(
    winners: IntArray, affinity: FloatArray, anchor_labels: Sequence[str], n_layers: int
) -> list[str]:
    """Names per layer from ``affinity`` (N, A): f between each frame and each anchor frame."""
    names = sorted(set(anchor_labels))
    anchor = np.array([names.index(a) for a in anchor_labels])
    result = [""] * n_layers
    for layer in range(n_layers):
        frames = winners == layer
        if not frames.any():
            continue
        mean = affinity[frames].mean(axis=0)
        scores = [mean[anchor == i].mean() for i in range(len(names))]
        result[layer] = names[int(np.argmax(scores))]
    return result
