"""The paper's experiments: accuracy over lambda x K (Fig. 5) and CLM vs FFNN tables (I/II).

`sweep_run` trains one model per K on a training sequence (k-means seeded by ``seed``) and
scores, for ``n_lambdas`` equally spaced lambdas strictly inside the model's bounds and both
interaction kinds, the accuracy after the optimal permutation on the training and on the new
sequence. The interaction matrices are built once per model and sequence (prototype index per
pair; f = values[index]), since lambda changes only the prototype values. `table_run` scores
the default settings: binary CLM, continuous CLM and the FFNN (accuracy after the optimal
one-to-one layer -> label permutation; FFNN: its own labels), and the continuous CLM with one
surplus layer by the labels its layers are named with.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.baselines import ffnn_labels, train_ffnn
from interaction_segmenter.actions.dynamics import solve_async
from interaction_segmenter.actions.evaluation import Labelled, clm_accuracy
from interaction_segmenter.actions.interactions import coefficients, interaction_values
from interaction_segmenter.actions.layers import label_accuracy, permutation_accuracy


@dataclass(frozen=True)
class SweepPoint:
    run: int
    k: int
    kind: str
    lam_position: float  # 0 = lower bound, 1 = upper bound
    lam: float
    train_accuracy: float
    new_accuracy: float


def _accuracy(
    model: clm.ClmModel, cells: np.ndarray, values: np.ndarray, labels: list[str]
) -> float:
    f = np.where(cells >= 0, values[np.maximum(cells, 0)], 0.0)
    result = solve_async(f, model.n_layers, seed=model.seed)
    return permutation_accuracy(result.winners, labels, model.n_layers)


def sweep_run(
    run: int,
    train: Labelled,
    new: Labelled,
    ks: Sequence[int],
    n_lambdas: int,
    settings: clm.ClmSettings,
) -> list[SweepPoint]:
    points = []
    for k in ks:
        model = clm.train([train], replace(settings, prototypes=k, seed=run))
        lateral = model.lateral()
        sequences = []
        for features, labels in (train, new):
            scaled = clm.scaled_features(model, features)
            sequences.append((lateral.cells(scaled, features.evidence), clm.frame_labels(labels)))
        low, high = model.lam_bounds
        positions = (np.arange(n_lambdas) + 0.5) / n_lambdas  # strictly inside the bounds
        for kind in ("binary", "continuous"):
            for position in positions:
                lam = low + position * (high - low)
                values = interaction_values(coefficients(model.stats, lam), kind)
                accuracies = [_accuracy(model, cells, values, lab) for cells, lab in sequences]
                points.append(SweepPoint(run, k, kind, float(position), float(lam), *accuracies))
    return points


@dataclass(frozen=True)
class TableRow:
    run: int
    clm_binary: tuple[float, float]  # (training sequence, new sequence)
    clm_continuous: tuple[float, float]
    ffnn: tuple[float, float]  # our training protocol (`baselines.train_ffnn`)
    # Continuous CLM with one surplus layer, scored by the labels its layers are named with
    # through the prototypes (what `segment` writes; several layers may share a label).
    clm_surplus_named: tuple[float, float] = (float("nan"), float("nan"))
    clm_binary01: tuple[float, float] = (float("nan"), float("nan"))  # the paper's {1, 0}
    ffnn_paper: tuple[float, float] = (float("nan"), float("nan"))  # 10 000 episodes
    clm_plain: tuple[float, float] = (float("nan"), float("nan"))  # no anchors, global units


def table_run(run: int, train: Labelled, new: Labelled, settings: clm.ClmSettings) -> TableRow:
    results = {}
    model = clm.train([train], replace(settings, seed=run))  # one set of prototypes
    for kind in ("binary", "binary01", "continuous"):
        variant = model.with_lambda(model.lam, kind)
        results[kind] = (clm_accuracy(variant, *train), clm_accuracy(variant, *new))
    plain = clm.train([train], replace(settings, seed=run, per_sequence=False, anchor_weight=0.0))
    results["plain"] = (clm_accuracy(plain, *train), clm_accuracy(plain, *new))
    scaled_train = model.scaling.apply(train[0])
    scaled_new = model.scaling.apply(new[0])
    ffnn_results = {}
    for protocol in ("ours", "paper"):
        network = train_ffnn(scaled_train, clm.frame_labels(train[1]), run, protocol)
        ffnn_results[protocol] = (
            label_accuracy(ffnn_labels(network, scaled_train), clm.frame_labels(train[1])),
            label_accuracy(ffnn_labels(network, scaled_new), clm.frame_labels(new[1])),
        )
    ffnn = ffnn_results["ours"]
    surplus = replace(model.with_lambda(model.lam, "continuous"), n_layers=model.n_layers + 1)
    named = tuple(
        label_accuracy(clm.segment(surplus, features).labels, clm.frame_labels(labels))
        for features, labels in (train, new)
    )
    return TableRow(
        run,
        results["binary"],
        results["continuous"],
        ffnn,
        (named[0], named[1]),
        results["binary01"],
        ffnn_results["paper"],
        results["plain"],
    )
