"""Learned interactions against independent truth: brute force, closed forms, counts."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.actions.interactions import (
    CellStatistics,
    LabelledSequence,
    LateralInteractions,
    cell_statistics,
    coefficients,
    interaction_values,
    lambda_bounds,
    pair_chunks,
    proximity,
)


def small_sequence(seed: int, n: int = 23, d: int = 3, labels: int = 3) -> LabelledSequence:
    rng = np.random.default_rng(seed)
    scaled = rng.normal(size=(n, d))
    evidence = rng.random((n, d)) > 0.1
    targets = np.eye(labels)[rng.integers(0, labels, n)]
    return LabelledSequence(scaled, evidence, targets)


def test_pair_chunks_cover_every_pair_once() -> None:
    for n, chunk in [(1, 5), (2, 1), (7, 3), (40, 100), (41, 7)]:
        pairs = [
            p for i, j in pair_chunks(n, chunk) for p in zip(i.tolist(), j.tolist(), strict=False)
        ]
        assert sorted(pairs) == [(i, j) for i in range(n) for j in range(i + 1, n)]


def test_scatter_matches_brute_force_and_counts_on_a_partition() -> None:
    seq = small_sequence(0)
    neutral = np.array([0.5, 0.7, 0.2])
    prototypes = np.random.default_rng(1).random((5, 3)) * 2
    stats = cell_statistics([seq], prototypes, neutral)
    # Brute force: every pair, nearest prototype by a full distance scan.
    n, k, labels = len(seq.scaled), len(prototypes), seq.targets.shape[1]
    scatter = np.zeros((k, labels, labels))
    counts = np.zeros(k)
    same = np.zeros(k)
    different = np.zeros(k)
    for i in range(n):
        for j in range(i + 1, n):
            d = np.where(
                seq.evidence[i] & seq.evidence[j], (seq.scaled[i] - seq.scaled[j]) ** 2, neutral
            )
            cell = int(np.argmin(((prototypes - d) ** 2).sum(axis=1)))
            delta = seq.targets[i] - seq.targets[j]
            scatter[cell] += np.outer(delta, delta)
            counts[cell] += 1
            if np.argmax(seq.targets[i]) == np.argmax(seq.targets[j]):
                same[cell] += 1
            else:
                different[cell] += 1
    np.testing.assert_allclose(stats.scatter, scatter)
    np.testing.assert_allclose(stats.counts, counts)
    # c_j from the scatter equals same - lambda different counted on the partition.
    np.testing.assert_allclose(stats.same, same)
    np.testing.assert_allclose(stats.different, different)
    for lam in (0.3, 1.0, 2.5):
        np.testing.assert_allclose(coefficients(stats, lam), same - lam * different)


def test_balanced_statistics_give_every_label_pair_the_same_total_weight() -> None:
    """Two sequences, labels of very different frequency: counted by brute force over every
    pair, each label pair's weights sum to the same total, and the cells get those weights."""
    rng = np.random.default_rng(3)
    seqs = []
    for n in (30, 17):
        labels = rng.choice(3, n, p=[0.7, 0.2, 0.1])
        labels[:3] = [0, 1, 2]  # every label in every sequence
        seqs.append(
            LabelledSequence(rng.normal(size=(n, 2)), np.ones((n, 2), bool), np.eye(3)[labels])
        )
    prototypes = rng.random((4, 2)) * 2
    neutral = np.zeros(2)
    stats = cell_statistics(seqs, prototypes, neutral, balanced=True)
    pairs = []  # (label a <= label b, cell)
    for seq in seqs:
        lab = np.argmax(seq.targets, axis=1)
        for i in range(len(lab)):
            for j in range(i + 1, len(lab)):
                d = (seq.scaled[i] - seq.scaled[j]) ** 2
                cell = int(np.argmin(((prototypes - d) ** 2).sum(axis=1)))
                pairs.append((min(lab[i], lab[j]), max(lab[i], lab[j]), cell))
    kinds = {(a, b) for a, b, _ in pairs}
    count = {kind: sum((a, b) == kind for a, b, _ in pairs) for kind in kinds}
    same, different = np.zeros(4), np.zeros(4)
    for a, b, cell in pairs:  # weight: pairs / label pairs / pairs of this label pair
        w = len(pairs) / len(kinds) / count[(a, b)]
        (same if a == b else different)[cell] += w
    np.testing.assert_allclose(stats.same, same)
    np.testing.assert_allclose(stats.different, different)
    np.testing.assert_allclose(stats.counts.sum(), len(pairs))  # as many as unweighted


def test_lambda_bounds_make_same_pairs_positive_and_different_pairs_negative() -> None:
    rng = np.random.default_rng(3)
    same, different = rng.random(30) * 50, rng.random(30) * 80
    low, high = lambda_bounds(same, different)
    assert low < high
    stats = CellStatistics(same + different, np.zeros((30, 1, 1)))
    stats.scatter[:, 0, 0] = 2 * different
    for lam in np.linspace(low, high, 7)[1:-1]:
        c = coefficients(stats, lam)
        assert c @ same > 0 and c @ different < 0
    for lam in (low * 0.9, high * 1.1):  # outside: one of the two fails
        c = coefficients(stats, lam)
        assert not (c @ same > 0 and c @ different < 0)


def test_binary_is_the_sign_of_continuous() -> None:
    c = np.array([-4.0, -0.5, 0.0, 0.25, 3.0, 8.0])
    continuous = interaction_values(c, "continuous")
    np.testing.assert_allclose(continuous, c / 8.0)
    binary = interaction_values(c, "binary")
    np.testing.assert_array_equal(binary, np.where(continuous > 0, 1.0, -1.0))
    with pytest.raises(ValueError):
        interaction_values(c, "fuzzy")  # type: ignore[arg-type]


def test_interaction_matrix_is_symmetric_and_equals_pairwise_lookup() -> None:
    seq = small_sequence(5, n=31)
    neutral = np.array([0.1, 0.2, 0.3])
    prototypes = np.random.default_rng(2).random((6, 3)) * 3
    lateral = LateralInteractions(prototypes, np.linspace(-1, 1, 6), neutral)
    f = lateral.matrix(seq.scaled, seq.evidence)
    assert np.allclose(f, f.T) and np.all(np.diag(f) == 0)
    between = lateral.between(seq.scaled, seq.evidence, seq.scaled, seq.evidence)
    off = ~np.eye(31, dtype=bool)
    np.testing.assert_allclose(f[off], between[off])
    i, j = np.array([0, 4]), np.array([9, 30])
    d = proximity(seq.scaled, seq.evidence, i, j, neutral)
    nearest = np.argmin(((prototypes[None] - d[:, None]) ** 2).sum(axis=2), axis=1)
    np.testing.assert_allclose(f[i, j], np.linspace(-1, 1, 6)[nearest])
