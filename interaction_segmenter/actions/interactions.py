"""Lateral interactions of the CLM learned from labelled frames (prototypic basis interactions).

For two frames t, t' with scaled features m_t, m_t' the *proximity vector* is
d_tt' = ((m_t1 - m_t'1)^2, ..., (m_tD - m_t'D)^2). A feature without evidence in either frame
contributes the median of that column over the training pairs (a neutral value).

Learning (one or more labelled sequences; pairs only within a sequence, t < t' by symmetry,
chunked so that N = 1500 frames, 1.1 M pairs, never needs more than one chunk of memory):

1. K prototypes by k-means in proximity space (scikit-learn `KMeans`, k-means++ seeding;
   docs/clm.md has the measurement against `scipy.cluster.vq.kmeans2`). At most ``max_kmeans_pairs``
   pairs (a seeded random subset) are clustered; every pair is then assigned to its cell.
2. Basis g^j(d) = 1 when d falls in the Voronoi cell of prototype j (nearest prototype,
   `scipy.spatial.cKDTree`).
3. With per-frame target label vectors y_t (one-hot for a partition), the label scatter of cell
   j is F^_j = sum over pairs in the cell of (y_t - y_t')(y_t - y_t')^T. Half its trace counts
   the pairs with different labels (c-_j), the pair count minus that the pairs with the same
   label (c+_j); c_j = c+_j - lambda c-_j.
4. lambda bounds: the interactions of same-label pairs are positive on average
   (c^T c+ > 0) and those of different-label pairs negative (c^T c- < 0) exactly when
   (c+ . c-)/(c- . c-) < lambda < (c+ . c+)/(c+ . c-). (Written with numerator and denominator
   swapped in the issue's notation; by Cauchy-Schwarz this is the non-empty order.)
5. ``binary``: f_j = +1 where the normalised coefficient (1 + c_j / max|c|) / 2 exceeds 0.5,
   else -1 (``binary01``: the paper's 1, else 0); ``continuous``: f_j = c_j / max|c|.

On a new sequence f_tt' = f_j of the prototype nearest to d_tt' (`interaction_matrix`, chunked);
f_tt = 0 (no self-interaction).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
InteractionKind = Literal["binary", "continuous", "binary01"]

PAIR_CHUNK = 200_000  # pairs per chunk: 200k x D=9 doubles = 14 MB


def pair_chunks(n: int, chunk: int = PAIR_CHUNK) -> Iterator[tuple[IntArray, IntArray]]:
    """All pairs (i, j), i < j, of n frames, in chunks of about ``chunk`` pairs (row blocks)."""
    start = 0
    while start < n - 1:
        count = 0
        stop = start
        while stop < n - 1 and (count == 0 or count + (n - 1 - stop) <= chunk):
            count += n - 1 - stop
            stop += 1
        rows: IntArray = np.arange(start, stop, dtype=np.intp)
        lengths = n - 1 - rows
        i = np.repeat(rows, lengths)
        offsets = np.arange(len(i)) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        j = i + 1 + offsets
        yield i.astype(np.intp), j.astype(np.intp)
        start = stop


def proximity(
    scaled: FloatArray, evidence: NDArray[np.bool_], i: IntArray, j: IntArray, neutral: FloatArray
) -> FloatArray:
    d = (scaled[i] - scaled[j]) ** 2
    missing = ~(evidence[i] & evidence[j])
    if missing.any():
        d[missing] = np.broadcast_to(neutral, d.shape)[missing]
    return d


@dataclass
class LabelledSequence:
    scaled: FloatArray  # (N, D) scaled features
    evidence: NDArray[np.bool_]  # (N, D)
    targets: FloatArray  # (N, L) one-hot (or soft) label vectors


def neutral_proximity(
    sequences: Sequence[LabelledSequence], rng: np.random.Generator
) -> FloatArray:
    """Per column median of the proximity over (a sample of) the training pairs with evidence."""
    samples = []
    for seq in sequences:
        n = len(seq.scaled)
        i = rng.integers(0, n, 20_000)
        j = rng.integers(0, n, 20_000)
        keep = i != j
        d = (seq.scaled[i[keep]] - seq.scaled[j[keep]]) ** 2
        d[~(seq.evidence[i[keep]] & seq.evidence[j[keep]])] = np.nan
        samples.append(d)
    stacked = np.concatenate(samples)
    median = np.nanmedian(np.where(np.isnan(stacked).all(axis=0), 0.0, stacked), axis=0)
    return np.nan_to_num(np.asarray(median, dtype=float))


def sample_pairs(
    sequences: Sequence[LabelledSequence],
    neutral: FloatArray,
    max_pairs: int,
    rng: np.random.Generator,
) -> FloatArray:
    """Proximity vectors of at most ``max_pairs`` pairs (all when fewer), seeded."""
    totals = [len(s.scaled) * (len(s.scaled) - 1) // 2 for s in sequences]
    share = min(1.0, max_pairs / max(1, sum(totals)))
    picked = []
    for seq in sequences:
        for i, j in pair_chunks(len(seq.scaled)):
            if share < 1.0:
                keep = rng.random(len(i)) < share
                i, j = i[keep], j[keep]
            picked.append(proximity(seq.scaled, seq.evidence, i, j, neutral))
    return np.concatenate(picked)


def fit_prototypes(pairs: FloatArray, k: int, seed: int) -> FloatArray:
    """K prototypes in proximity space (scikit-learn k-means, k-means++ seeding, one run).

    scikit-learn rather than `scipy.cluster.vq.kmeans2`: on the same 40 k proximity vectors
    and K = 220 it takes about 0.3x kmeans2's time at a slightly lower inertia
    (test/bench/test_bench_clm.py; docs/clm.md).
    """
    if len(pairs) < k:
        raise ValueError(f"{len(pairs)} frame pairs cannot make {k} prototypes")
    kmeans = KMeans(n_clusters=k, n_init=1, init="k-means++", random_state=seed, max_iter=100)
    kmeans.fit(pairs)
    return np.asarray(kmeans.cluster_centers_, dtype=float)


@dataclass
class CellStatistics:
    """Per prototype cell: pair count and label scatter F^_j (K, L, L)."""

    counts: FloatArray  # (K,)
    scatter: FloatArray  # (K, L, L)

    @property
    def different(self) -> FloatArray:  # c-
        return 0.5 * np.trace(self.scatter, axis1=1, axis2=2)

    @property
    def same(self) -> FloatArray:  # c+
        return self.counts - self.different


def label_pair_weights(sequences: Sequence[LabelledSequence]) -> FloatArray:
    """(L, L) weight of a frame pair by its two labels: every label pair weighs the same.

    1 / (number of training pairs with these two labels), times the number of pairs over the
    number of label pairs present (so that the weights sum to the pair count, as unweighted).
    """
    n_labels = sequences[0].targets.shape[1]
    n = np.zeros(n_labels)
    pairs = np.zeros((n_labels, n_labels))
    for seq in sequences:
        counts = seq.targets.sum(axis=0)
        n += counts
        within = np.outer(counts, counts)
        within[np.diag_indices(n_labels)] = counts * (counts - 1) / 2
        pairs += within
    upper = np.triu(pairs)
    present = upper > 0
    weights = np.zeros((n_labels, n_labels))
    weights[present] = upper.sum() / present.sum() / upper[present]
    return np.maximum(weights, weights.T)


def cell_statistics(
    sequences: Sequence[LabelledSequence],
    prototypes: FloatArray,
    neutral: FloatArray,
    balanced: bool = False,
) -> CellStatistics:
    """Counts and label scatters per cell; ``balanced``: pairs weighted by `label_pair_weights`.

    Unweighted, the most frequent label's pairs (an idle empty hand) dominate both c+ and c-,
    and the lambda bounds then keep only *that* label apart from the others: with four objects
    the pairs of two carries are a few per cent of all pairs, and the cells they share with
    same-label pairs end up positive (docs/clm.md). Balanced, every label pair has the same say.
    """
    k = len(prototypes)
    n_labels = sequences[0].targets.shape[1]
    weights = label_pair_weights(sequences) if balanced else np.ones((n_labels, n_labels))
    tree = cKDTree(prototypes)
    counts = np.zeros(k)
    scatter = np.zeros((k, n_labels, n_labels))
    for seq in sequences:
        label = np.argmax(seq.targets, axis=1)
        for i, j in pair_chunks(len(seq.scaled)):
            _, cell = tree.query(proximity(seq.scaled, seq.evidence, i, j, neutral))
            w = weights[label[i], label[j]]
            counts += np.bincount(cell, weights=w, minlength=k)
            delta = seq.targets[i] - seq.targets[j]
            outer = delta[:, :, None] * delta[:, None, :] * w[:, None, None]
            np.add.at(scatter, cell, outer)
    return CellStatistics(counts, scatter)


def lambda_bounds(same: FloatArray, different: FloatArray) -> tuple[float, float]:
    """(c+.c-)/(c-.c-) < lambda < (c+.c+)/(c+.c-) (see the module docstring)."""
    cross = float(same @ different)
    low = cross / float(different @ different) if different.any() else 0.0
    high = float(same @ same) / cross if cross > 0 else np.inf
    return low, high


def coefficients(stats: CellStatistics, lam: float) -> FloatArray:
    return stats.same - lam * stats.different


def interaction_values(c: FloatArray, kind: InteractionKind) -> FloatArray:
    """Per prototype interaction value f_j from the coefficients."""
    top = float(np.max(np.abs(c)))
    normalised = c / top if top > 0 else c
    if kind == "binary":
        return np.where((1.0 + normalised) / 2.0 > 0.5, 1.0, -1.0)
    if kind == "binary01":  # the paper's threshold to {1, 0} (docs/clm.md: why not the default)
        return np.where((1.0 + normalised) / 2.0 > 0.5, 1.0, 0.0)
    if kind == "continuous":
        return normalised
    raise ValueError(f"interactions must be 'binary', 'binary01' or 'continuous', not {kind!r}")


@dataclass
class LateralInteractions:
    """Prototypes with their interaction values: f(d) = values[nearest prototype]."""

    prototypes: FloatArray  # (K, D)
    values: FloatArray  # (K,)
    neutral: FloatArray  # (D,)

    def __post_init__(self) -> None:
        self._tree = cKDTree(self.prototypes)

    def between(
        self,
        scaled_a: FloatArray,
        evidence_a: NDArray[np.bool_],
        scaled_b: FloatArray,
        evidence_b: NDArray[np.bool_],
    ) -> FloatArray:
        """f between every row of a and every row of b: (len(a), len(b)), chunked by rows."""
        out = np.empty((len(scaled_a), len(scaled_b)))
        rows = max(1, PAIR_CHUNK // max(1, len(scaled_b)))
        for start in range(0, len(scaled_a), rows):
            a = scaled_a[start : start + rows]
            d = (a[:, None, :] - scaled_b[None, :, :]) ** 2
            missing = ~(evidence_a[start : start + rows, None, :] & evidence_b[None, :, :])
            if missing.any():
                d[missing] = np.broadcast_to(self.neutral, d.shape)[missing]
            _, cell = self._tree.query(d.reshape(-1, d.shape[-1]))
            out[start : start + rows] = self.values[cell].reshape(len(a), len(scaled_b))
        return out

    def cells(self, scaled: FloatArray, evidence: NDArray[np.bool_]) -> IntArray:
        """N x N prototype index of every pair (diagonal -1): f = values[cells] for any values."""
        n = len(scaled)
        out = np.full((n, n), -1, dtype=np.intp)
        for i, j in pair_chunks(n):
            _, cell = self._tree.query(proximity(scaled, evidence, i, j, self.neutral))
            out[i, j] = cell
            out[j, i] = cell
        return out

    def matrix(self, scaled: FloatArray, evidence: NDArray[np.bool_]) -> FloatArray:
        """Symmetric N x N interaction matrix of one sequence (zero diagonal), chunked pairs."""
        n = len(scaled)
        f = np.zeros((n, n))
        for i, j in pair_chunks(n):
            _, cell = self._tree.query(proximity(scaled, evidence, i, j, self.neutral))
            v = self.values[cell]
            f[i, j] = v
            f[j, i] = v
        return f
