"""Maximum-likelihood training of the binary linear-chain CRF (`phases.crf`).

Training minimises the mean negative log-likelihood per frame plus (l2 / 2) |theta|^2 with
L-BFGS (scipy.optimize). Many sequences are concatenated into one stream with start flags (a
start frame has no transition factor); the forward-backward for training splits that stream
into equal blocks and runs the recursions across all blocks at once (scaled, Rabiner-style
normalisation at every step), which makes a gradient evaluation of millions of frames take
a few thousand vectorised numpy steps instead of millions of Python iterations.
The objective is convex; its gradient is the empirical minus the expected feature counts, from
the marginals of the block-parallel forward-backward (tested against finite differences and
against `phases.crf.forward_backward` sequence by sequence).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.phases.crf import N_STATES, CrfParameters, IntArray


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
