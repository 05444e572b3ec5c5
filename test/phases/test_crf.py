"""The CRF against brute-force enumeration, finite differences and a known generating model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from interaction_segmenter.phases.crf import (
    CrfParameters,
    FixedLagViterbi,
    OnlineFilter,
    filter_and_smooth,
    fixed_lag_viterbi,
    forward_backward,
    forward_filter,
    posterior_rows,
    sequence_score,
    viterbi,
    viterbi_rows,
)
from interaction_segmenter.phases.crf_training import (
    TrainingSet,
    negative_log_likelihood,
    stream_posteriors,
    train,
)


def random_params(n_features: int, seed: int) -> CrfParameters:
    rng = np.random.default_rng(seed)
    return CrfParameters(rng.normal(0, 1.0, n_features), rng.normal(0, 1.0, (2, 2)))


def enumerate_all(unary: np.ndarray, transition: np.ndarray):
    """Scores of all 2^T label sequences."""
    n_frames = unary.shape[0]
    labelings = np.array(list(itertools.product([0, 1], repeat=n_frames)))
    scores = sequence_score(
        np.broadcast_to(unary, (len(labelings), *unary.shape)), transition, labelings
    )
    return labelings, scores


def test_log_z_marginals_and_pairwise_equal_brute_force() -> None:
    rng = np.random.default_rng(0)
    params = random_params(3, seed=1)
    features = rng.normal(0, 2.0, (7, 3))
    unary = params.unary(features)
    result = forward_backward(unary, params.transition)
    labelings, scores = enumerate_all(unary, params.transition)
    log_z = logsumexp(scores)
    weights = np.exp(scores - log_z)
    assert result.log_z == pytest.approx(log_z, abs=1e-12)
    np.testing.assert_allclose(result.marginals[:, 1], weights @ labelings, atol=1e-12)
    for t in range(6):
        for i, j in itertools.product([0, 1], repeat=2):
            mask = (labelings[:, t] == i) & (labelings[:, t + 1] == j)
            assert result.pairwise[t, i, j] == pytest.approx(weights[mask].sum(), abs=1e-12)


def test_viterbi_equals_brute_force() -> None:
    rng = np.random.default_rng(2)
    for seed in range(5):
        params = random_params(2, seed=seed)
        unary = params.unary(rng.normal(0, 1.5, (8, 2)))
        labelings, scores = enumerate_all(unary, params.transition)
        np.testing.assert_array_equal(viterbi(unary, params.transition), labelings[scores.argmax()])


def test_compiled_viterbi_rows_equal_brute_force() -> None:
    rng = np.random.default_rng(3)
    transition = np.array([[2.0, -3.0], [-2.5, 1.5]])
    score = rng.normal(0, 2.0, (6, 9))
    states = viterbi_rows(score, transition)
    for row, decided in zip(score, states, strict=True):
        unary = np.stack([np.zeros_like(row), row], axis=1)
        labelings, scores = enumerate_all(unary, transition)
        np.testing.assert_array_equal(decided, labelings[scores.argmax()].astype(bool))


@pytest.mark.parametrize("lag", [0, 1, 3, 8])
def test_fixed_lag_viterbi_is_the_prefix_map_sequence_traced_back_the_lag(lag: int) -> None:
    """Frame s decided at s + lag = frame s of the MAP sequence of frames 0..s + lag (brute
    force over every labelling of the prefix); the live step gives the same frame by frame."""
    rng = np.random.default_rng(lag)
    transition = np.array([[1.5, -2.0], [-1.0, 1.0]])
    score = rng.normal(0, 2.0, (3, 10))
    offline = fixed_lag_viterbi(score, transition, lag)
    live = FixedLagViterbi(3, transition, lag)
    for t in range(score.shape[1]):
        decided = live.step(score[:, t])
        for p in range(3):
            unary = np.stack([np.zeros(t + 1), score[p, : t + 1]], axis=1)
            labelings, scores = enumerate_all(unary, transition)
            best = labelings[scores.argmax()]
            assert live.now[p] == bool(best[t])
            if t >= lag:
                assert decided[p] == offline[p, t - lag] == bool(best[t - lag]), (p, t)
            else:
                assert not decided[p]
    assert not offline[:, score.shape[1] - lag :].any()
    # With the whole recording as the lag, the last frame's decision is the exact one.
    whole = FixedLagViterbi(3, transition, score.shape[1] - 1)
    for t in range(score.shape[1]):
        first = whole.step(score[:, t])
    np.testing.assert_array_equal(first, viterbi_rows(score, transition)[:, 0])


def test_block_parallel_stream_equals_sequence_by_sequence() -> None:
    rng = np.random.default_rng(3)
    params = random_params(4, seed=4)
    lengths = [1, 5, 37, 2, 120, 9]
    sequences = [(rng.normal(0, 3.0, (n, 4)), rng.integers(0, 2, n)) for n in lengths]
    data = TrainingSet.from_sequences(sequences)
    stream = stream_posteriors(data.features @ params.state_weights, data.starts, params.transition)
    log_z = 0.0
    marginals = []
    pairwise = np.zeros((2, 2))
    for features, _ in sequences:
        result = forward_backward(params.unary(features), params.transition)
        log_z += float(result.log_z)
        marginals.append(result.marginals)
        pairwise += result.pairwise.sum(axis=0)
    assert stream.log_z == pytest.approx(log_z, abs=1e-9)
    np.testing.assert_allclose(stream.marginals, np.concatenate(marginals), atol=1e-12)
    np.testing.assert_allclose(stream.pairwise_sum, pairwise, atol=1e-9)


def test_gradient_equals_finite_differences() -> None:
    rng = np.random.default_rng(5)
    sequences = [(rng.normal(0, 1.0, (n, 3)), rng.integers(0, 2, n)) for n in (12, 30, 4)]
    data = TrainingSet.from_sequences(sequences)
    theta = rng.normal(0, 0.7, 7)
    value, gradient = negative_log_likelihood(theta, data, l2=0.3)
    step = 1e-6
    numeric = np.array(
        [
            (
                negative_log_likelihood(theta + step * e, data, 0.3)[0]
                - negative_log_likelihood(theta - step * e, data, 0.3)[0]
            )
            / (2 * step)
            for e in np.eye(7)
        ]
    )
    np.testing.assert_allclose(gradient, numeric, atol=1e-7)
    # The value itself is the brute-force mean NLL plus the penalty.
    params = CrfParameters.from_vector(theta)
    expected = 0.0
    for features, labels in sequences:
        unary = params.unary(features)
        expected += float(forward_backward(unary, params.transition).log_z)
        expected -= float(sequence_score(unary, params.transition, labels))
    expected = expected / data.n_frames + 0.15 * theta @ theta
    assert value == pytest.approx(expected, abs=1e-12)


def test_filtered_marginal_equals_batch_forward_marginal() -> None:
    rng = np.random.default_rng(6)
    params = random_params(3, seed=7)
    features = rng.normal(0, 1.5, (4, 50, 3))  # 4 pairs
    unary = params.unary(features)
    online = OnlineFilter(4, params.transition)
    filtered = np.stack([online.step(unary[:, t, 1]) for t in range(50)], axis=1)
    for t in (0, 1, 17, 49):
        # p(x_t | y_1..t) is the last marginal of the forward-backward on the prefix.
        prefix = forward_backward(unary[:, : t + 1], params.transition)
        np.testing.assert_allclose(filtered[:, t], prefix.marginals[:, -1, 1], atol=1e-12)
    np.testing.assert_allclose(
        filtered, forward_filter(unary, params.transition)[..., 1], atol=1e-12
    )


@pytest.mark.parametrize("lag", [1, 4])
def test_fixed_lag_smoothing_equals_prefix_posterior(lag: int) -> None:
    rng = np.random.default_rng(8)
    params = random_params(2, seed=9)
    unary = params.unary(rng.normal(0, 1.5, (3, 30, 2)))
    online = OnlineFilter(3, params.transition, lag=lag)
    for t in range(30):
        online.step(unary[:, t, 1])
        smoothed = online.smoothed()
        depth = min(lag, t)
        prefix = forward_backward(unary[:, : t + 1], params.transition)
        np.testing.assert_allclose(smoothed, prefix.marginals[:, t - depth, 1], atol=1e-12)


def sample_crf(params: CrfParameters, features: np.ndarray, rng: np.random.Generator):
    """Exact samples of x ~ p(x | y) for (N, T, K) features: forward filtering, backward
    sampling."""
    log_alpha = forward_backward(params.unary(features), params.transition).log_alpha
    n_seq, n_frames = features.shape[:2]
    labels = np.zeros((n_seq, n_frames), dtype=np.int64)
    p_last = np.exp(log_alpha[:, -1, 1] - logsumexp(log_alpha[:, -1], axis=-1))
    labels[:, -1] = rng.random(n_seq) < p_last
    for t in range(n_frames - 2, -1, -1):
        logits = log_alpha[:, t] + params.transition[:, labels[:, t + 1]].T
        p1 = np.exp(logits[:, 1] - logsumexp(logits, axis=-1))
        labels[:, t] = rng.random(n_seq) < p1
    return labels


def test_training_recovers_the_generating_parameters() -> None:
    rng = np.random.default_rng(10)
    truth = CrfParameters(np.array([1.5, -2.0, 0.5]), np.array([[2.0, -1.0], [-1.5, 1.0]]))
    features = rng.normal(0, 1.0, (1500, 40, 3))
    labels = sample_crf(truth, features, rng)
    fitted, report = train(TrainingSet.from_sequences([(features, labels)]), l2=0.0)
    assert report.converged
    np.testing.assert_allclose(fitted.state_weights, truth.state_weights, atol=0.1)
    # Transitions are identified up to a constant: compare differences to W[0, 0].
    np.testing.assert_allclose(
        fitted.transition - fitted.transition[0, 0],
        truth.transition - truth.transition[0, 0],
        atol=0.25,
    )
    # And a much worse fit is what the generating parameters are not.
    wrong = CrfParameters(-truth.state_weights, truth.transition)
    data = TrainingSet.from_sequences([(features, labels)])
    assert (
        negative_log_likelihood(fitted.to_vector(), data)[0]
        < negative_log_likelihood(wrong.to_vector(), data)[0]
    )


def test_l2_shrinks_the_parameters() -> None:
    rng = np.random.default_rng(11)
    features = rng.normal(0, 1.0, (200, 2))
    labels = (features[:, 0] > 0).astype(np.int64)
    data = TrainingSet.from_sequences([(features, labels)])
    free, _ = train(data, l2=0.0, max_iterations=50)
    shrunk, _ = train(data, l2=0.1)
    assert np.linalg.norm(shrunk.to_vector()) < np.linalg.norm(free.to_vector())


@pytest.mark.parametrize(("lag", "n_frames"), [(0, 23), (1, 23), (3, 24), (5, 23), (5, 5), (4, 3)])
def test_batch_filter_and_smooth_equals_prefix_posteriors(lag: int, n_frames: int) -> None:
    """Against the exact posteriors of every prefix, and the online filter frame by frame."""
    rng = np.random.default_rng(10 + lag)
    params = random_params(2, seed=11)
    unary = params.unary(rng.normal(0, 1.5, (3, n_frames, 2)))
    unary[0, n_frames // 2] = [0.0, 900.0]  # extreme evidence: no overflow, no NaN
    unary[1, n_frames // 3] = [0.0, -900.0]
    filtered, smoothed = filter_and_smooth(unary[..., 1], params.transition, lag)
    for t in range(n_frames):
        prefix = forward_backward(unary[:, : t + 1], params.transition)
        np.testing.assert_allclose(filtered[:, t], prefix.marginals[:, -1, 1], atol=1e-12)
        if t >= lag:  # frame t - lag is decided at frame t
            np.testing.assert_allclose(
                smoothed[:, t - lag], prefix.marginals[:, t - lag, 1], atol=1e-12
            )
    assert np.all(smoothed[:, max(n_frames - lag, 0) :] == 0) or lag == 0
    # The online filter (the same compiled step) gives the same bits, frame by frame.
    online = OnlineFilter(3, params.transition, lag=lag)
    for t in range(n_frames):
        np.testing.assert_array_equal(online.step(unary[:, t, 1]), filtered[:, t])
        if t >= lag:
            np.testing.assert_array_equal(online.smoothed(), smoothed[:, t - lag])


def test_compiled_posterior_rows_equal_brute_force() -> None:
    rng = np.random.default_rng(4)
    transition = np.array([[2.0, -3.0], [-2.5, 1.5]])
    score = rng.normal(0, 2.0, (4, 9))
    score[0, 3] = 900.0  # extreme evidence stays finite
    posteriors = posterior_rows(score, transition)
    for row, got in zip(score, posteriors, strict=True):
        unary = np.stack([np.zeros_like(row), row], axis=1)
        labelings, scores = enumerate_all(unary, transition)
        weights = np.exp(scores - logsumexp(scores))
        np.testing.assert_allclose(got, weights @ labelings, atol=1e-12)
