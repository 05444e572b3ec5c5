"""Train a CLM action segmenter on labelled glove sequences and segment new ones.

``train(sequences, settings) -> ClmModel``: feature scaling, neutral proximities, prototypes,
cell statistics, lambda bounds, coefficients and interaction values, anchor frames per label.
``segment(model, features) -> Segmentation``: interaction matrix, CLM dynamics (asynchronous
column updates), layer names through the anchors, segments with confidence.
`StreamingSegmenter` is the live form (`actions.node`): a sliding window of the last
``window`` frames, re-solved every ``every`` new frames, warm-started from the previous
assignment; the window's interaction matrix is shifted, only the new rows are computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from interaction_segmenter.actions.dynamics import (
    ClmResult,
    energy,
    greedy_init,
    one_hot,
    solve_async,
    solve_blocked,
)
from interaction_segmenter.actions.features import ActionFeatures, FeatureScaling, SequenceNorm
from interaction_segmenter.actions.interactions import (
    CellStatistics,
    InteractionKind,
    LabelledSequence,
    LateralInteractions,
    cell_statistics,
    coefficients,
    fit_prototypes,
    interaction_values,
    lambda_bounds,
    neutral_proximity,
    sample_pairs,
)
from interaction_segmenter.actions.layers import (
    Segment,
    name_layers_by_prototypes,
    segments,
    support_margin,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
EMPTY = "empty"
Solver = Literal["async", "blocked"]


@dataclass(frozen=True)
class ClmSettings:
    prototypes: int = 220
    lam: float | None = None  # None: `lam_position` between the bounds
    lam_position: float = 0.05  # 0 = lower bound, 1 = upper bound
    interactions: InteractionKind = "continuous"
    extra_layers: int = 0  # layers beyond the number of labels (may stay empty)
    seed: int = 0
    max_kmeans_pairs: int = 40_000
    anchors_per_label: int = 40
    solver: Solver = "async"
    index_weight: float = 0.0  # weight of the frame-index proximity (docs/clm.md)
    per_sequence: bool = True  # features in each sequence's own units (`SequenceNorm`)
    anchor_weight: float = 1.0  # clamped training anchors as a bias per layer (`anchor_bias`)
    # Weight of the joint-sum columns f0, f1; None: sqrt(motion columns / 2), so that the two
    # weigh as much as all speeds and dot products together (docs/clm.md).
    joint_weight: float | None = None
    # Weight of the hand-object distance columns (ours; 0: the paper's columns alone).
    distance_weight: float = 1.0
    # Every label pair weighs the same in the cell statistics (`cell_statistics`; ours).
    balanced_pairs: bool = False


@dataclass
class ClmModel:
    feature_names: tuple[str, ...]
    labels: tuple[str, ...]  # sorted training labels
    scaling: FeatureScaling
    neutral: FloatArray
    prototypes: FloatArray
    same: FloatArray  # c+
    different: FloatArray  # c-
    lam: float
    lam_bounds: tuple[float, float]
    interactions: InteractionKind
    n_layers: int
    anchors: FloatArray  # (A, D) scaled features, frame index neutral
    anchor_labels: tuple[str, ...]
    seed: int = 0
    solver: Solver = "async"
    training: dict[str, object] = field(default_factory=dict)
    anchor_weight: float = 0.0

    @property
    def values(self) -> FloatArray:
        return interaction_values(coefficients(self.stats, self.lam), self.interactions)

    @property
    def stats(self) -> CellStatistics:
        # Only c+ and c- are kept; a scatter whose half trace is c- reproduces them.
        scatter = np.zeros((len(self.same), 1, 1))
        scatter[:, 0, 0] = 2.0 * self.different
        return CellStatistics(self.same + self.different, scatter)

    def lateral(self) -> LateralInteractions:
        return LateralInteractions(self.prototypes, self.values, self.neutral)

    def with_lambda(self, lam: float, kind: InteractionKind | None = None) -> ClmModel:
        return replace(self, lam=lam, interactions=kind or self.interactions)


def frame_labels(labels: Sequence[str]) -> list[str]:
    return [label if label else EMPTY for label in labels]


def _targets(labels: Sequence[str], names: Sequence[str]) -> FloatArray:
    y = np.zeros((len(labels), len(names)))
    y[np.arange(len(labels)), [names.index(label) for label in labels]] = 1.0
    return y


def train(
    sequences: Sequence[tuple[ActionFeatures, Sequence[str]]], settings: ClmSettings
) -> ClmModel:
    if not sequences:
        raise ValueError("training needs at least one labelled sequence")
    names = sequences[0][0].names
    for features, labels in sequences:
        if features.names != names:
            raise ValueError("training sequences have different features (objects)")
        if len(labels) != features.n_frames:
            raise ValueError("one label per glove frame is needed")
    labels_all = sorted({label for _, labels in sequences for label in frame_labels(labels)})
    scaling = FeatureScaling.fit(
        [f for f, _ in sequences],
        settings.index_weight,
        settings.per_sequence,
        settings.joint_weight,
        settings.distance_weight,
    )
    rng = np.random.default_rng(settings.seed)
    labelled = [
        LabelledSequence(scaling.apply(f), f.evidence, _targets(frame_labels(lab), labels_all))
        for f, lab in sequences
    ]
    neutral = neutral_proximity(labelled, rng)
    pairs = sample_pairs(labelled, neutral, settings.max_kmeans_pairs, rng)
    prototypes = fit_prototypes(pairs, settings.prototypes, settings.seed)
    stats = cell_statistics(labelled, prototypes, neutral, settings.balanced_pairs)
    low, high = lambda_bounds(stats.same, stats.different)
    lam = settings.lam
    if lam is None:
        lam = low + settings.lam_position * (high - low) if np.isfinite(high) else 2 * low
    # Anchors: a seeded subset of each label's frames; their frame index is not compared.
    scaled = np.concatenate([s.scaled for s in labelled])
    evidence = np.concatenate([s.evidence for s in labelled])
    flat_labels = [label for _, lab in sequences for label in frame_labels(lab)]
    anchors, anchor_labels = [], []
    for name in labels_all:
        rows = np.flatnonzero(np.array(flat_labels) == name)
        take = rng.choice(rows, min(len(rows), settings.anchors_per_label), replace=False)
        for row in np.sort(take):
            a = scaled[row].copy()
            a[~evidence[row]] = np.nan
            anchors.append(a)
            anchor_labels.append(name)
    return ClmModel(
        feature_names=names,
        labels=tuple(labels_all),
        scaling=scaling,
        neutral=neutral,
        prototypes=prototypes,
        same=stats.same,
        different=stats.different,
        lam=float(lam),
        lam_bounds=(float(low), float(high)),
        interactions=settings.interactions,
        n_layers=len(labels_all) + settings.extra_layers,
        anchors=np.array(anchors),
        anchor_labels=tuple(anchor_labels),
        seed=settings.seed,
        solver=settings.solver,
        training={"frames": int(sum(f.n_frames for f, _ in sequences))},
        anchor_weight=settings.anchor_weight,
    )


@dataclass
class Segmentation:
    times: FloatArray
    winners: IntArray
    layer_names: list[str]
    margin: FloatArray
    segments: list[Segment]
    result: ClmResult

    @property
    def labels(self) -> list[str]:
        return [self.layer_names[w] for w in self.winners]


def scaled_features(model: ClmModel, features: ActionFeatures) -> FloatArray:
    if features.names != model.feature_names:
        raise ValueError(
            f"the model was trained on features {list(model.feature_names)}, these are "
            f"{list(features.names)} (another set of objects?)"
        )
    return model.scaling.apply(features)


def anchor_affinity(
    model: ClmModel, lateral: LateralInteractions, scaled: FloatArray, evidence: NDArray[np.bool_]
) -> FloatArray:
    anchors = np.nan_to_num(model.anchors)
    anchor_evidence = ~np.isnan(model.anchors)
    anchor_evidence[:, -1] = False  # frame indices of two recordings do not compare
    return lateral.between(scaled, evidence, anchors, anchor_evidence)


def anchor_bias(model: ClmModel, affinity: FloatArray) -> FloatArray | None:
    """The support of the training anchors, clamped in their label's layer, per frame and layer.

    Layer a < len(labels) stands for ``model.labels[a]``; its bias at frame t is
    ``anchor_weight`` x N / L x the mean learned interaction between t and that label's
    anchors: as if the label's training frames were a layer of N / L frames of this sequence,
    weighted. None when ``anchor_weight`` is 0 (the plain CLM).
    """
    if model.anchor_weight <= 0:
        return None
    n = len(affinity)
    bias = np.zeros((n, model.n_layers))
    anchor_labels = np.array(model.anchor_labels)
    for layer, label in enumerate(model.labels[: model.n_layers]):
        mine = anchor_labels == label
        if mine.any():
            bias[:, layer] = affinity[:, mine].mean(axis=1)
    return bias * (model.anchor_weight * n / model.n_layers)


def solve(
    model: ClmModel,
    f: FloatArray,
    init: IntArray | None = None,
    restarts: int = 8,
    bias: FloatArray | None = None,
) -> ClmResult:
    solver = solve_blocked if model.solver == "blocked" else solve_async
    return solver(f, model.n_layers, seed=model.seed, init=init, restarts=restarts, bias=bias)


def relabel_like(winners: IntArray, previous: IntArray, n_layers: int) -> IntArray:
    """``winners`` with layer ids permuted to agree most with ``previous`` (-1: no previous)."""
    known = previous >= 0
    if not known.any():
        return winners
    overlap = np.zeros((n_layers, n_layers))
    np.add.at(overlap, (winners[known], previous[known]), 1.0)
    rows, cols = linear_sum_assignment(-overlap)
    mapping = np.arange(n_layers)
    mapping[rows] = cols
    return mapping[winners]


def finish(
    model: ClmModel, times: FloatArray, result: ClmResult, affinity: FloatArray
) -> Segmentation:
    names = name_layers_by_prototypes(result.winners, affinity, model.anchor_labels, model.n_layers)
    margin = support_margin(result.support, result.winners)
    return Segmentation(
        times, result.winners, names, margin, segments(result.winners, names, margin), result
    )


def segment(model: ClmModel, features: ActionFeatures) -> Segmentation:
    lateral = model.lateral()
    scaled = scaled_features(model, features)
    f = lateral.matrix(scaled, features.evidence)
    affinity = anchor_affinity(model, lateral, scaled, features.evidence)
    result = solve(model, f, bias=anchor_bias(model, affinity))
    return finish(model, features.times, result, affinity)


class StreamingSegmenter:
    """Sliding-window CLM: ``push(block)`` adds feature rows, re-solves every ``every`` frames.

    Frame indices inside the window are counted from the window's first frame, as in the
    batch run of the same window (`ActionFeatures.window`). ``push`` returns the new
    `Segmentation` of the window when it was re-solved, else None.

    Each update solves twice: warm (the previous winners, new frames greedy) and cold from a
    greedy start in reversed time order (frames arriving in time order make the warm start a
    time-ordered greedy start, which alone can stick in a local optimum); the state of larger
    E wins, its layer ids permuted to agree with the previous window. The first window is
    solved from ``restarts`` greedy starts.
    ``solve_now(final=True)`` uses the offline number of restarts, so the last window of a
    recording shorter than the window is solved as `segment` solves it.
    """

    def __init__(
        self, model: ClmModel, window: int = 400, every: int = 10, restarts: int = 2
    ) -> None:
        if window < 2 or every < 1:
            raise ValueError("window must be >= 2 frames and every >= 1")
        self.model = model
        self.window = window
        self.every = every
        self.restarts = restarts
        self._lateral = model.lateral()
        d = len(model.feature_names)
        self._times = np.zeros(0)
        self._values = np.zeros((0, d))  # raw features, absolute frame index
        self._evidence = np.zeros((0, d), dtype=bool)
        self._f = np.zeros((0, 0))
        self._affinity = np.zeros((0, len(model.anchor_labels)))
        self._winners = np.zeros(0, dtype=np.intp)
        self._pending = 0
        self._norm: SequenceNorm | None = None  # the window's units once it was full
        self._norm_used: SequenceNorm | None = None
        self.first_frame = 0  # absolute index of the window's first frame
        self.last: Segmentation | None = None

    def push(self, block: ActionFeatures) -> Segmentation | None:
        if block.n_frames == 0:
            return None
        self._times = np.concatenate([self._times, block.times])
        self._values = np.concatenate([self._values, block.values])
        self._evidence = np.concatenate([self._evidence, block.evidence])
        self._pending += block.n_frames
        if self._pending < self.every:
            return None
        return self.solve_now()

    def solve_now(self, final: bool = False) -> Segmentation | None:
        n_total = len(self._times)
        if n_total == 0:
            return None
        old = len(self._f)
        drop = max(0, n_total - self.window)
        kept_old = max(0, old - drop)
        # Shift the cached matrix and winners by the frames that left the window.
        f_old = self._f[old - kept_old :, old - kept_old :]
        affinity_old = self._affinity[old - kept_old :]
        winners_old = self._winners[old - kept_old :]
        self._times = self._times[drop:]
        self._values = self._values[drop:]
        self._evidence = self._evidence[drop:]
        self.first_frame += drop
        n = len(self._times)
        values = self._values.copy()
        values[:, -1] -= values[0, -1]  # frame index from the window start
        window = ActionFeatures(self._times, values, self._evidence, self.model.feature_names)
        norm = self._norm
        if self.model.scaling.per_sequence and norm is None:
            # The training data's units until the window is full once (a few seconds of idle
            # hand say nothing about the glove), then the window's own, kept so that cached
            # rows stay valid; the last solve of a shorter recording measures its own units,
            # as `segment` does. A change of units makes every row new.
            norm = self.model.scaling.prior
            if n >= self.window or final:
                norm = SequenceNorm.of(window)
            if n >= self.window:
                self._norm = norm
            if norm != self._norm_used:
                kept_old = 0
                f_old, affinity_old = f_old[:0, :0], affinity_old[:0]
            self._norm_used = norm
        scaled = self.model.scaling.apply(window, norm)
        new = slice(kept_old, n)
        f = np.zeros((n, n))
        f[:kept_old, :kept_old] = f_old
        if n > kept_old:
            rows = self._lateral.between(scaled[new], self._evidence[new], scaled, self._evidence)
            rows[np.arange(n - kept_old), np.arange(kept_old, n)] = 0.0
            f[new, :] = rows
            f[:, new] = rows.T
        affinity = np.concatenate(
            [
                affinity_old,
                anchor_affinity(self.model, self._lateral, scaled[new], self._evidence[new]),
            ]
        )
        known = len(winners_old)
        init = np.concatenate([winners_old, np.full(n - known, -1, dtype=np.intp)])
        bias = anchor_bias(self.model, affinity)
        layers = self.model.n_layers
        if final or not known:
            cold = solve(self.model, f, restarts=8 if final else self.restarts, bias=bias)
        else:  # the reversed greedy start: the one the time-ordered warm start is not
            reversed_start = greedy_init(f, layers, np.arange(n)[::-1], bias)
            cold = solve(self.model, f, init=reversed_start, bias=bias)
        result = cold
        if known:
            # Candidates in order of preference on equal E: warm, the cold state with its layer
            # ids permuted to agree with the previous window (equal E without anchors; with
            # anchors E decides whether the permutation is worth its bias), the cold state.
            warm = solve(self.model, f, init=init, bias=bias)
            winners = relabel_like(cold.winners, init, layers)
            support = f @ one_hot(winners, layers) + (0.0 if bias is None else bias)
            relabelled = ClmResult(
                winners, one_hot(winners, layers), cold.iterations, True, support, bias
            )
            result = max((warm, relabelled, cold), key=lambda c: energy(c.support, c.winners, bias))
        self._f, self._affinity, self._winners = f, affinity, result.winners
        self._pending = 0
        self.last = finish(self.model, self._times.copy(), result, affinity)
        return self.last
