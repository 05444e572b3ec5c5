"""Binary linear-chain CRF of interaction phases (Baisero et al., IROS 2015, section IV).

For a pair's label sequence x_1..T in {0, 1} (1 = interaction phase) and features phi_t,

    log p(x | y) = sum_t x_t * (w . phi_t) + sum_{t>1} W[x_{t-1}, x_t] - log Z(y).

State features are gated on x_t = 1 (len(w) = K = 18 per window) and the transition features
are the four indicators W[i, j]: K + 4 parameters (22 for one window). A frame whose features
are zero (a missing sample) carries no evidence: only the transitions act there.

The chain is tiny (two states), so everything is written here on numpy rather than through a
general CRF library: exact log-space forward-backward, Viterbi and online filtering are a few
lines each and vectorise over all pairs at once, which is what the live tracker needs.

Training minimises the mean negative log-likelihood per frame plus (l2 / 2) |theta|^2 with
L-BFGS (scipy.optimize). Many sequences are concatenated into one stream with start flags (a
start frame has no transition factor); the forward-backward for training splits that stream
into equal blocks and runs the recursions across all blocks at once (scaled, Rabiner-style
normalisation at every step), which makes a gradient evaluation of millions of frames take
a few thousand vectorised numpy steps instead of millions of Python iterations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from scipy.special import logsumexp as _scipy_logsumexp

from interaction_segmenter.core.types import BoolArray, FloatArray

IntArray = NDArray[np.int64]
N_STATES = 2


@dataclass(frozen=True)
class CrfParameters:
    """State weights w (K,) for x_t = 1 and transition log-potentials W (2, 2) [from, to]."""

    state_weights: FloatArray
    transition: FloatArray

    def __post_init__(self) -> None:
        if self.state_weights.ndim != 1:
            raise ValueError(f"state_weights must be 1-D, got shape {self.state_weights.shape}")
        if self.transition.shape != (N_STATES, N_STATES):
            raise ValueError(f"transition must be 2x2, got shape {self.transition.shape}")

    @property
    def n_features(self) -> int:
        return int(self.state_weights.shape[0])

    def to_vector(self) -> FloatArray:
        return np.concatenate([self.state_weights, self.transition.ravel()])

    @classmethod
    def from_vector(cls, theta: FloatArray) -> CrfParameters:
        theta = np.asarray(theta, dtype=np.float64)
        return cls(theta[:-4].copy(), theta[-4:].reshape(N_STATES, N_STATES).copy())

    def unary(self, features: FloatArray) -> FloatArray:
        """Log-potentials (..., T, 2) of both states: [0, w . phi_t]."""
        score = features @ self.state_weights
        return np.stack([np.zeros_like(score), score], axis=-1)


# --------------------------------------------------------------------------- exact inference


def logsumexp(values: FloatArray, axis: int = -1, keepdims: bool = False) -> FloatArray:
    """log sum exp along an axis; two states go through np.logaddexp (a ufunc, ~100x faster
    than scipy's general logsumexp on the small arrays of a per-frame update)."""
    if values.shape[axis] == 2:
        first = np.take(values, 0, axis=axis)
        second = np.take(values, 1, axis=axis)
        out = np.logaddexp(first, second)
        return np.expand_dims(out, axis) if keepdims else out
    return np.asarray(_scipy_logsumexp(values, axis=axis, keepdims=keepdims))


@dataclass(frozen=True)
class ForwardBackward:
    """Exact posteriors of one or more equal-length sequences (leading axes kept)."""

    log_z: FloatArray  # (...)
    marginals: FloatArray  # (..., T, 2) p(x_t | y_1..T)
    pairwise: FloatArray  # (..., T-1, 2, 2) p(x_t, x_{t+1} | y_1..T)
    log_alpha: FloatArray  # (..., T, 2) unnormalised forward messages


def forward_backward(unary: FloatArray, transition: FloatArray) -> ForwardBackward:
    """Log-space forward-backward for unary log-potentials (..., T, S) and transition (S, S)."""
    n_frames = unary.shape[-2]
    log_alpha = np.empty_like(unary)
    log_beta = np.empty_like(unary)
    log_alpha[..., 0, :] = unary[..., 0, :]
    for t in range(1, n_frames):
        log_alpha[..., t, :] = unary[..., t, :] + logsumexp(
            log_alpha[..., t - 1, :, None] + transition, axis=-2
        )
    log_beta[..., -1, :] = 0.0
    for t in range(n_frames - 2, -1, -1):
        log_beta[..., t, :] = logsumexp(
            transition + (unary[..., t + 1, :] + log_beta[..., t + 1, :])[..., None, :], axis=-1
        )
    log_z = logsumexp(log_alpha[..., -1, :], axis=-1)
    marginals = np.exp(log_alpha + log_beta - log_z[..., None, None])
    pairwise = np.exp(
        log_alpha[..., :-1, :, None]
        + transition
        + (unary[..., 1:, :] + log_beta[..., 1:, :])[..., None, :]
        - log_z[..., None, None, None]
    )
    return ForwardBackward(np.asarray(log_z), marginals, pairwise, log_alpha)


def forward_filter(unary: FloatArray, transition: FloatArray) -> FloatArray:
    """Filtered marginals p(x_t | y_1..t), (..., T, S), by the log-space forward recursion."""
    log_alpha = np.empty_like(unary)
    log_alpha[..., 0, :] = unary[..., 0, :]
    for t in range(1, unary.shape[-2]):
        log_alpha[..., t, :] = unary[..., t, :] + logsumexp(
            log_alpha[..., t - 1, :, None] + transition, axis=-2
        )
    return np.exp(log_alpha - logsumexp(log_alpha, axis=-1, keepdims=True))


def viterbi(unary: FloatArray, transition: FloatArray) -> IntArray:
    """Most probable label sequences (..., T) for unary (..., T, S)."""
    n_frames = unary.shape[-2]
    best = unary[..., 0, :].copy()
    back = np.zeros((*unary.shape[:-1],), dtype=np.int64)
    backpointers = np.zeros((*unary.shape[:-2], n_frames, unary.shape[-1]), dtype=np.int64)
    for t in range(1, n_frames):
        candidates = best[..., :, None] + transition  # (..., from, to)
        backpointers[..., t, :] = np.argmax(candidates, axis=-2)
        best = unary[..., t, :] + np.max(candidates, axis=-2)
    back[..., -1] = np.argmax(best, axis=-1)
    for t in range(n_frames - 1, 0, -1):
        back[..., t - 1] = np.take_along_axis(backpointers[..., t, :], back[..., t, None], axis=-1)[
            ..., 0
        ]
    return back


def sequence_score(unary: FloatArray, transition: FloatArray, labels: IntArray) -> FloatArray:
    """Unnormalised log-score of label sequences (..., T) under unary (..., T, S)."""
    state_terms = np.take_along_axis(unary, labels[..., None], axis=-1)[..., 0].sum(axis=-1)
    transition_terms = transition[labels[..., :-1], labels[..., 1:]].sum(axis=-1)
    return np.asarray(state_terms + transition_terms)


# --------------------------------------------------------------------------- online inference


# Fixed-lag smoothing needs, for the decided frame s = t - L, the backward message
#     beta_s = M_{s+1} M_{s+2} ... M_{s+L} 1,   M_k[i, j] = exp(W[i, j]) exp(u_k[j])
# (probability space, each product rescaled: only beta's direction matters). A sliding window
# product of L matrices costs O(L) per frame done naively; cut time into blocks of L frames
# instead. The window (s, s+L] is then a suffix of one block times a prefix of the next, so it
# takes one running prefix product per frame plus, once per block, the L suffix products of the
# block just completed: O(1) amortised per frame, live (`OnlineFilter`) and offline
# (`filter_and_smooth`) with the same blocks and the same products.
#
# Layout: 2x2 matrices as arrays m[i, j, ...] and vectors as v[i, ...], the entry axes first,
# so that each entry is one contiguous array and a product of millions of stacked 2x2
# matrices is a handful of vectorised operations (numpy's matmul / einsum run a generic
# inner loop per tiny matrix, an order of magnitude slower here).


def _state_potentials(score: FloatArray) -> FloatArray:
    """exp of the unary log-potentials [0, score] as (2, ...), rescaled to a largest entry 1."""
    smaller = np.exp(-np.abs(score))
    positive = score > 0
    return np.stack([np.where(positive, smaller, 1.0), np.where(positive, 1.0, smaller)])


def transfer_matrices(score: FloatArray, transition: FloatArray) -> FloatArray:
    """M_t as (2, 2, *score.shape) for unary scores of state 1 (rescaled per frame)."""
    weights = np.exp(transition - transition.max())
    psi = _state_potentials(score)
    out = np.empty((2, 2, *np.shape(score)))
    for i in range(2):
        for j in range(2):
            np.multiply(psi[j], weights[i, j], out=out[i, j])
    return out


def _matmul(a: FloatArray, b: FloatArray) -> FloatArray:
    """a @ b for matrices in the (2, 2, ...) layout, rescaled to entries summing to 1."""
    out = np.stack(
        [
            np.stack([a[i, 0] * b[0, 0] + a[i, 1] * b[1, 0], a[i, 0] * b[0, 1] + a[i, 1] * b[1, 1]])
            for i in range(2)
        ]
    )
    return np.asarray(out / (out[0, 0] + out[0, 1] + out[1, 0] + out[1, 1]))


def _matvec(a: FloatArray, v: FloatArray) -> FloatArray:
    """a @ v, matrices (2, 2, ...) and vectors (2, ...)."""
    return np.stack([a[0, 0] * v[0] + a[0, 1] * v[1], a[1, 0] * v[0] + a[1, 1] * v[1]])


def _vecmat(v: FloatArray, a: FloatArray) -> FloatArray:
    """v @ a, vectors (2, ...) and matrices (2, 2, ...), rescaled to entries summing to 1."""
    out = np.stack([v[0] * a[0, 0] + v[1] * a[1, 0], v[0] * a[0, 1] + v[1] * a[1, 1]])
    return np.asarray(out / (out[0] + out[1]))


def _identity(shape: tuple[int, ...]) -> FloatArray:
    out = np.zeros((2, 2, *shape))
    out[0, 0] = out[1, 1] = 1.0
    return out


def _suffix_products(block: FloatArray) -> FloatArray:
    """S[r] = M_r M_{r+1} ... M_{B-1} for r = 0..B (S[B] = I): block (2, 2, B, ...) ->
    (2, 2, B + 1, ...)."""
    n = block.shape[2]
    out = np.empty((2, 2, n + 1, *block.shape[3:]))
    out[:, :, n] = _identity(block.shape[3:])
    for r in range(n - 1, -1, -1):
        out[:, :, r] = _matmul(block[:, :, r], out[:, :, r + 1])
    return out


def _posterior_one(alpha: FloatArray, beta: FloatArray) -> FloatArray:
    """p(x = 1) from filtered probabilities and backward messages, both (2, ...)."""
    one = alpha[1] * beta[1]
    return np.asarray(one / (alpha[0] * beta[0] + one))


class OnlineFilter:
    """p(x_t | y_1..t) for many pairs at once, one frame per `step`, in O(pairs) per frame.

    With `lag` = L > 0 it also gives the fixed-lag smoothed p(x_{t-L} | y_1..t) (`smoothed`),
    O(pairs) per frame amortised (blocks of L frames, see above): once every L frames a step
    also computes the L suffix products of the block just completed.
    """

    def __init__(self, n_pairs: int, transition: FloatArray, lag: int = 0):
        if lag < 0:
            raise ValueError(f"lag must be >= 0, got {lag}")
        self.transition = np.asarray(transition, dtype=np.float64)
        self.lag = lag
        self.n_pairs = n_pairs
        self.log_alpha = np.zeros((n_pairs, N_STATES))  # normalised (log-probabilities)
        self.frames = 0
        block = max(lag, 1)
        self.history_alpha = np.zeros((lag + 1, 2, n_pairs))  # filtered probabilities
        self._block = np.zeros((2, 2, block, n_pairs))  # M of the current block's frames
        self._prefix = _identity((n_pairs,))  # their product so far
        self._previous_suffixes = _identity((block + 1, n_pairs))
        self._beta = np.ones((2, n_pairs))
        self._early = _identity((n_pairs,))  # M_1 ... M_t while t < lag

    def step(self, unary: FloatArray) -> FloatArray:
        """Add one frame of unary log-potentials (P, 2); returns the filtered p(x_t = 1) (P,)."""
        if self.frames == 0:
            log_alpha = unary.copy()
        else:
            log_alpha = unary + logsumexp(self.log_alpha[:, :, None] + self.transition, axis=1)
        self.log_alpha = log_alpha - logsumexp(log_alpha, axis=1, keepdims=True)
        filtered = np.exp(self.log_alpha)
        if self.lag:
            self.history_alpha[self.frames % (self.lag + 1)] = filtered.T
            self._advance_window(unary[:, 1] - unary[:, 0])
        self.frames += 1
        return np.asarray(filtered[:, 1])

    def _advance_window(self, score: FloatArray) -> None:
        lag, position = self.lag, self.frames % self.lag
        matrix = transfer_matrices(score, self.transition)
        self._block[:, :, position] = matrix
        if 0 < self.frames < lag:
            self._early = _matmul(self._early, matrix)
        # The window (t - L, t] = positions position+1.. of the previous block, then 0..position.
        self._prefix = _matmul(self._prefix, matrix)
        if position == lag - 1:  # the block is complete: the window is exactly this block
            self._previous_suffixes = _suffix_products(self._block)
            self._beta = self._previous_suffixes[:, :, 0].sum(axis=1)
            self._prefix = _identity((self.n_pairs,))
        else:
            head = self._prefix.sum(axis=1)  # the prefix product applied to 1
            self._beta = _matvec(self._previous_suffixes[:, :, position + 1], head)

    def smoothed(self) -> FloatArray:
        """p(x_{t-L} = 1 | y_1..t) for the newest frame t and L = min(lag, t)."""
        if not self.lag:
            return np.asarray(np.exp(self.log_alpha[:, 1]))
        if self.frames <= self.lag:  # fewer than L frames after frame 0
            return _posterior_one(self.history_alpha[0], self._early.sum(axis=1))
        target = self.history_alpha[(self.frames - 1 - self.lag) % (self.lag + 1)]
        return _posterior_one(target, self._beta)


def filter_and_smooth(
    score: FloatArray, transition: FloatArray, lag: int
) -> tuple[FloatArray, FloatArray]:
    """Filtered p(x_t = 1 | y_1..t) and fixed-lag p(x_s = 1 | y_1..s+lag) for scores (P, T).

    What `OnlineFilter` gives frame by frame, for whole sequences at once. The filter runs as a
    blocked scan in probability space (block products, a short sequential carry between blocks,
    then every block's frames in parallel); the smoother uses the same blocks of `lag` frames
    as `OnlineFilter`. Frames without `lag` successors are undecided (0). Equal to the
    log-space recursions to rounding (tested).
    """
    n_pairs, n_frames = score.shape
    if n_frames == 0:
        return np.zeros((n_pairs, 0)), np.zeros((n_pairs, 0))
    block = lag if lag else max(1, math.isqrt(n_frames))
    n_blocks = -(-n_frames // block)
    padded = np.zeros((n_pairs, n_blocks * block))
    padded[:, :n_frames] = score
    # Frame k * block + r at [r, pair, k]: one step over r treats every block at once.
    by_position = np.ascontiguousarray(padded.reshape(n_pairs, n_blocks, block).transpose(2, 0, 1))
    matrices = transfer_matrices(by_position, transition)  # (2, 2, block, P, K)

    def to_time(values: FloatArray) -> FloatArray:  # (2, block, P, K) -> (2, P, T padded)
        return values.transpose(0, 2, 3, 1).reshape(2, n_pairs, n_blocks * block)

    # Filtered: alpha_t ~ 1 M_0 M_1 ... M_t with M_0 = diag(psi_0) (no transition into frame 0).
    first = matrices[:, :, 0, :, 0].copy()
    psi_0 = _state_potentials(score[:, 0])
    matrices[:, :, 0, :, 0] = _identity((n_pairs,)) * psi_0[None, :, :]
    totals = matrices[:, :, 0]
    for r in range(1, block):
        totals = _matmul(totals, matrices[:, :, r])
    carry = np.empty((2, n_pairs, n_blocks))
    current = np.full((2, n_pairs), 0.5)
    for k in range(n_blocks):
        carry[:, :, k] = current
        current = _vecmat(current, totals[:, :, :, k])
    alpha = np.empty((2, block, n_pairs, n_blocks))
    for r in range(block):
        carry = _vecmat(carry, matrices[:, :, r])
        alpha[:, r] = carry
    alpha_time = to_time(alpha)[:, :, :n_frames]
    filtered = np.ascontiguousarray(alpha_time[1])
    smoothed = np.zeros((n_pairs, n_frames))
    if lag == 0:
        return filtered, filtered.copy()
    n_decided = n_frames - lag
    if n_decided <= 0:
        return filtered, smoothed
    matrices[:, :, 0, :, 0] = first
    # Smoothing: for s + 1 = k L + r, beta_s = S_k[r] (P_{k+1}[r] 1), S = suffix products of
    # block k, P = prefix products of block k + 1 (P[0] = I).
    heads = np.empty((2, block, n_pairs, n_blocks))  # P_k[r] 1
    prefix = _identity((n_pairs, n_blocks))
    for r in range(block):
        heads[:, r] = prefix.sum(axis=1)
        prefix = _matmul(prefix, matrices[:, :, r])
    # beta for s = kL + r - 1, with the suffix products S_k[r] made on the way back. The block
    # after the last one only lends its P[0] 1 = 1 (to a window that ends at the end).
    beta = np.empty((2, block, n_pairs, n_blocks))
    following = np.ones((2, n_pairs, n_blocks))
    suffix = _identity((n_pairs, n_blocks))
    for r in range(block - 1, -1, -1):
        suffix = _matmul(matrices[:, :, r], suffix)
        following[..., :-1] = heads[:, r, :, 1:]
        beta[:, r] = _matvec(suffix, following)
    beta_time = to_time(beta)[:, :, 1 : n_decided + 1]
    smoothed[:, :n_decided] = _posterior_one(alpha_time[:, :, :n_decided], beta_time)
    return filtered, smoothed


# --------------------------------------------------------------------------- training


@dataclass
class TrainingSet:
    """Many labelled sequences concatenated into one stream of frames.

    features (F, K), labels (F,) in {0, 1}, starts (F,) True at the first frame of a sequence.
    """

    features: FloatArray
    labels: IntArray
    starts: BoolArray

    @classmethod
    def from_sequences(cls, sequences: Sequence[tuple[FloatArray, IntArray]]) -> TrainingSet:
        """From (features (T, K), labels (T,)) sequences; a (P, T, K) / (P, T) stack also works."""
        feats: list[FloatArray] = []
        labels: list[IntArray] = []
        starts: list[BoolArray] = []
        for seq_features, seq_labels in sequences:
            seq_features = np.asarray(seq_features, dtype=np.float64)
            seq_labels = np.asarray(seq_labels, dtype=np.int64)
            if seq_features.ndim == 2:
                seq_features, seq_labels = seq_features[None], seq_labels[None]
            n_seq, n_frames = seq_labels.shape
            if n_frames == 0:
                continue
            if seq_features.shape[:2] != (n_seq, n_frames):
                raise ValueError(
                    f"features {seq_features.shape} and labels {seq_labels.shape} disagree"
                )
            flags = np.zeros((n_seq, n_frames), dtype=bool)
            flags[:, 0] = True
            feats.append(seq_features.reshape(n_seq * n_frames, -1))
            labels.append(seq_labels.reshape(-1))
            starts.append(flags.reshape(-1))
        if not feats:
            raise ValueError("no training frames")
        return cls(np.concatenate(feats), np.concatenate(labels), np.concatenate(starts))

    @property
    def n_frames(self) -> int:
        return int(self.labels.shape[0])


@dataclass(frozen=True)
class StreamPosteriors:
    log_z: float
    marginals: FloatArray  # (F, 2)
    pairwise_sum: FloatArray  # (2, 2): sum over non-start frames of p(x_{t-1}, x_t)


class BlockedStream:
    """A stream of F frames laid out as (length, blocks) for block-parallel forward-backward.

    Frame f = block * length + c sits at [c, block], so a column (one offset in every block)
    is contiguous. Training reorders its features into this layout once, so each of the many
    likelihood evaluations runs without transposes; the work arrays are kept between
    evaluations because fresh arrays of this size cost page faults on every call.
    """

    def __init__(self, starts: BoolArray):
        self.n_frames = int(starts.shape[0])
        # About sqrt(F) blocks of about sqrt(F) frames: the in-block loops and the
        # block-to-block loops then take similar numbers of Python steps.
        self.length = max(1, int(math.sqrt(self.n_frames)))
        self.n_blocks = -(-self.n_frames // self.length)
        padded = self.n_blocks * self.length
        # order[k] = frame index at flattened column-major position k (>= F: padding).
        self.order = np.arange(padded).reshape(self.n_blocks, self.length).T.ravel()
        self.padding = np.flatnonzero(self.order >= self.n_frames)
        start = self.to_blocked(starts.astype(bool), True).astype(bool)
        start[0] = True
        self.is_start = start.reshape(self.length, self.n_blocks)
        self.start_index = np.flatnonzero(start)
        self.inner_weight = np.where(self.is_start, 0.0, 1.0)
        self.n_transitions = int(padded - self.start_index.shape[0])
        shape = (self.length, self.n_blocks)
        self._work = {name: np.empty(shape) for name in ("shift", "e0", "e1", "a0", "a1", "m1")}
        self._factors = [np.empty(shape) for _ in range(4)]

    def to_blocked(self, values: NDArray[np.generic], fill: float | bool = 0.0) -> NDArray[Any]:
        """Values (F, ...) in blocked order (length * blocks, ...), padding filled."""
        out = np.full((self.order.shape[0], *values.shape[1:]), fill, dtype=values.dtype)
        real = self.order < self.n_frames
        out[real] = values[self.order[real]]
        return out

    def from_blocked(self, values: NDArray[Any]) -> NDArray[Any]:
        """Inverse of `to_blocked` (drops the padding)."""
        out = np.empty((self.n_frames, *values.shape[1:]), dtype=values.dtype)
        real = self.order < self.n_frames
        out[self.order[real]] = values[real]
        return out

    def posteriors(
        self, score: FloatArray, transition: FloatArray
    ) -> tuple[float, FloatArray, FloatArray]:
        """log Z, p(x_t = 1) in blocked order (flat) and the pairwise sums, for blocked scores.

        Scaled recursions (each message normalised to sum 1, log-normalisers summed): per block
        the 2x2 transfer product, then the messages entering and leaving each block, then the
        in-block messages, all blocks at once. The 2x2 products are written out entry by entry
        on (blocks,) arrays, which numpy runs far faster than batched tiny matmuls; marginals
        and pairwise sums are gathered inside the backward loop.
        """
        length, n_blocks = self.length, self.n_blocks
        work = self._work
        score = score.reshape(length, n_blocks)
        # Emission factors scaled by exp(-m_t), m_t = max(0, score_t), so none exceeds 1.
        shift = np.maximum(score, 0.0, out=work["shift"])
        e0 = np.exp(np.negative(shift, out=work["e0"]), out=work["e0"])
        e1 = np.exp(np.subtract(score, shift, out=work["e1"]), out=work["e1"])
        e1.reshape(-1)[self.padding] = 0.0  # padding frames: state 0 for sure (log 1 = 0)
        e0.reshape(-1)[self.padding] = 1.0
        shift.reshape(-1)[self.padding] = 0.0
        transition_max = float(np.max(transition))
        coupling = np.exp(transition - transition_max)
        # Factor of frame t, [from i, to j] = (1 at a start, else W_ij) * e_j(t).
        f00, f01, f10, f11 = self._factors
        for factor, emission, weight in (
            (f00, e0, coupling[0, 0]),
            (f01, e1, coupling[0, 1]),
            (f10, e0, coupling[1, 0]),
            (f11, e1, coupling[1, 1]),
        ):
            np.multiply(emission, weight, out=factor)
            factor.reshape(-1)[self.start_index] = emission.reshape(-1)[self.start_index]

        # 1. Transfer product of every block, normalised to sum 1.
        q00, q01 = np.ones(n_blocks), np.zeros(n_blocks)
        q10, q11 = np.zeros(n_blocks), np.ones(n_blocks)
        for c in range(length):
            q00, q01, q10, q11 = (
                q00 * f00[c] + q01 * f10[c],
                q00 * f01[c] + q01 * f11[c],
                q10 * f00[c] + q11 * f10[c],
                q10 * f01[c] + q11 * f11[c],
            )
            total = q00 + q01 + q10 + q11
            q00, q01, q10, q11 = q00 / total, q01 / total, q10 / total, q11 / total
        transfer = np.stack([q00, q01, q10, q11], axis=1).tolist()
        # 2. Normalised forward message entering each block and backward message leaving it.
        entering = np.empty((n_blocks, N_STATES))
        leaving = np.empty((n_blocks, N_STATES))
        m0, m1 = 0.5, 0.5
        for block, (t00, t01, t10, t11) in enumerate(transfer):
            entering[block] = (m0, m1)
            m0, m1 = m0 * t00 + m1 * t10, m0 * t01 + m1 * t11
            norm = m0 + m1
            m0, m1 = m0 / norm, m1 / norm
        m0, m1 = 0.5, 0.5
        for block in range(n_blocks - 1, -1, -1):
            leaving[block] = (m0, m1)
            t00, t01, t10, t11 = transfer[block]
            m0, m1 = t00 * m0 + t01 * m1, t10 * m0 + t11 * m1
            norm = m0 + m1
            m0, m1 = m0 / norm, m1 / norm
        # 3. In-block forward messages, with the log-normalisers that sum to log Z.
        alpha0, alpha1 = work["a0"], work["a1"]
        log_z = 0.0
        a0, a1 = entering[:, 0].copy(), entering[:, 1].copy()
        for c in range(length):
            a0, a1 = a0 * f00[c] + a1 * f10[c], a0 * f01[c] + a1 * f11[c]
            norm = a0 + a1
            a0, a1 = a0 / norm, a1 / norm
            alpha0[c], alpha1[c] = a0, a1
            log_z += float(np.log(norm).sum())
        # 4. In-block backward messages; marginals and the pairwise p(x_{t-1}=i, x_t=j)
        #    ∝ alpha_{t-1}(i) f_ij(t) beta_t(j), summed over non-start frames, on the way.
        marginal1 = work["m1"]
        pair_sums = np.zeros((N_STATES, N_STATES))
        b0, b1 = leaving[:, 0].copy(), leaving[:, 1].copy()
        for c in range(length - 1, -1, -1):
            p1 = alpha1[c] * b1
            marginal1[c] = p1 / (alpha0[c] * b0 + p1)
            if c > 0:
                prev0, prev1 = alpha0[c - 1], alpha1[c - 1]
            else:  # the frame before column 0 is the last one of the previous block
                prev0 = np.concatenate([[0.5], alpha0[-1, :-1]])
                prev1 = np.concatenate([[0.5], alpha1[-1, :-1]])
            j00, j01 = prev0 * f00[c] * b0, prev0 * f01[c] * b1
            j10, j11 = prev1 * f10[c] * b0, prev1 * f11[c] * b1
            weight = self.inner_weight[c] / (j00 + j01 + j10 + j11)
            pair_sums += np.array([[j00 @ weight, j01 @ weight], [j10 @ weight, j11 @ weight]])
            b0, b1 = f00[c] * b0 + f01[c] * b1, f10[c] * b0 + f11[c] * b1
            norm = b0 + b1
            b0, b1 = b0 / norm, b1 / norm
        log_z += float(shift.sum()) + transition_max * self.n_transitions
        return log_z, marginal1.reshape(-1), pair_sums


def stream_posteriors(
    state_score: FloatArray, starts: BoolArray, transition: FloatArray
) -> StreamPosteriors:
    """Exact forward-backward over a concatenated stream (state_score = w . phi_t, (F,)).

    Equal to `forward_backward` run sequence by sequence (tested), but block-parallel.
    """
    stream = BlockedStream(starts)
    log_z, marginal_blocked, pair_sums = stream.posteriors(
        stream.to_blocked(np.asarray(state_score, dtype=np.float64)), transition
    )
    marginal = stream.from_blocked(marginal_blocked)
    return StreamPosteriors(log_z, np.stack([1.0 - marginal, marginal], axis=1), pair_sums)


class _BlockedTrainingSet:
    """A TrainingSet reordered once into the blocked layout (see `BlockedStream`)."""

    def __init__(self, data: TrainingSet):
        self.stream = BlockedStream(data.starts)
        self.features = self.stream.to_blocked(data.features)
        self.labels = self.stream.to_blocked(data.labels.astype(np.float64))
        self.n_frames = data.n_frames
        inner = np.flatnonzero(~data.starts[1:]) + 1
        counts = np.bincount(
            data.labels[inner - 1] * N_STATES + data.labels[inner], minlength=N_STATES**2
        )
        self.empirical_transitions = counts.reshape(N_STATES, N_STATES).astype(np.float64)


def _blocked(data: TrainingSet) -> _BlockedTrainingSet:
    cached = getattr(data, "_blocked_cache", None)
    if cached is None:
        cached = _BlockedTrainingSet(data)
        object.__setattr__(data, "_blocked_cache", cached)
    return cached


def negative_log_likelihood(
    theta: FloatArray, data: TrainingSet, l2: float = 0.0
) -> tuple[float, FloatArray]:
    """Mean NLL per frame + (l2 / 2) |theta|^2, and its gradient, at parameter vector theta."""
    params = CrfParameters.from_vector(theta)
    blocked = _blocked(data)
    score = blocked.features @ params.state_weights
    log_z, marginal1, pair_sums = blocked.stream.posteriors(score, params.transition)
    true_score = float(score @ blocked.labels) + float(
        np.sum(blocked.empirical_transitions * params.transition)
    )
    n = float(blocked.n_frames)
    value = (log_z - true_score) / n + 0.5 * l2 * float(theta @ theta)
    grad_state = blocked.features.T @ (marginal1 - blocked.labels)
    grad_transition = pair_sums - blocked.empirical_transitions
    gradient = np.concatenate([grad_state, grad_transition.ravel()]) / n + l2 * theta
    return value, gradient


@dataclass
class TrainingReport:
    iterations: int
    evaluations: int
    objective: float
    converged: bool
    message: str
    history: list[float] = field(default_factory=list)


def train(
    data: TrainingSet,
    l2: float = 0.0,
    max_iterations: int = 200,
    tolerance: float = 1e-7,
    initial: CrfParameters | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> tuple[CrfParameters, TrainingReport]:
    """Maximum (penalised) likelihood parameters by L-BFGS; `progress(iteration, objective)`."""
    n_features = data.features.shape[1]
    if initial is None:
        theta0 = np.zeros(n_features + N_STATES * N_STATES)
        # Start from the label statistics: transitions at the empirical log-frequencies.
        counts = np.ones((N_STATES, N_STATES))
        inner = np.flatnonzero(~data.starts[1:]) + 1
        np.add.at(counts, (data.labels[inner - 1], data.labels[inner]), 1.0)
        theta0[-4:] = np.log(counts / counts.sum(axis=1, keepdims=True)).ravel()
    else:
        theta0 = initial.to_vector()
    history: list[float] = []
    evaluations = 0

    def objective(theta: FloatArray) -> tuple[float, FloatArray]:
        nonlocal evaluations
        evaluations += 1
        value, gradient = negative_log_likelihood(theta, data, l2)
        return value, gradient

    def on_iteration(intermediate_result: object) -> None:
        value = float(getattr(intermediate_result, "fun", math.nan))
        history.append(value)
        if progress is not None:
            progress(len(history), value)

    result = minimize(
        objective,
        theta0,
        jac=True,
        method="L-BFGS-B",
        callback=on_iteration,
        options={"maxiter": max_iterations, "ftol": tolerance, "gtol": 1e-6},
    )
    report = TrainingReport(
        iterations=int(result.nit),
        evaluations=evaluations,
        objective=float(result.fun),
        converged=bool(result.success),
        message=str(result.message),
        history=history,
    )
    return CrfParameters.from_vector(result.x), report
