"""Scores of the CLM and its peers on labelled sequences (the accuracy test, `sweep-clm`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.baselines import ffnn_labels, hmm_states, train_ffnn
from interaction_segmenter.actions.features import ActionFeatures
from interaction_segmenter.actions.layers import (
    best_permutation_accuracy,
    label_accuracy,
    permutation_accuracy,
)

Labelled = tuple[ActionFeatures, Sequence[str]]


@dataclass
class Scores:
    """Accuracy per sequence after the optimal label permutation (FFNN: its own labels)."""

    clm_train: float
    clm_new: list[float]
    ffnn_train: float
    ffnn_new: list[float]
    hmm_new: list[float]


def clm_accuracy(model: clm.ClmModel, features: ActionFeatures, labels: Sequence[str]) -> float:
    segmentation = clm.segment(model, features)
    return permutation_accuracy(segmentation.winners, clm.frame_labels(labels), model.n_layers)


def score(
    train: Labelled,
    new: Sequence[Labelled],
    settings: clm.ClmSettings,
    *,
    peers: bool = True,
    model: clm.ClmModel | None = None,
) -> Scores:
    model = model or clm.train([train], settings)
    clm_new = [clm_accuracy(model, f, lab) for f, lab in new]
    train_labels = clm.frame_labels(train[1])
    if not peers:
        return Scores(clm_accuracy(model, *train), clm_new, np.nan, [], [])
    network = train_ffnn(model.scaling.apply(train[0]), train_labels, settings.seed)
    ffnn_train = label_accuracy(ffnn_labels(network, model.scaling.apply(train[0])), train_labels)
    ffnn_new = [
        label_accuracy(ffnn_labels(network, model.scaling.apply(f)), clm.frame_labels(lab))
        for f, lab in new
    ]
    hmm_new = [
        best_permutation_accuracy(
            hmm_states(model.scaling.apply(f), len(model.labels), settings.seed).tolist(),
            clm.frame_labels(lab),
        )
        for f, lab in new
    ]
    return Scores(clm_accuracy(model, *train), clm_new, ffnn_train, ffnn_new, hmm_new)
