"""Binary linear-chain CRF of interaction phases (Baisero et al., IROS 2015, section IV).

For a pair's label sequence x_1..T in {0, 1} (1 = interaction phase) and features phi_t,

    log p(x | y) = sum_t x_t * (w . phi_t) + sum_{t>1} W[x_{t-1}, x_t] - log Z(y).

State features are gated on x_t = 1 (len(w) = K = 18 per window) and the transition features
are the four indicators W[i, j]: K + 4 parameters (22 for one window). A frame whose features
are zero (a missing sample) carries no evidence: only the transitions act there.

The chain is tiny (two states), so everything is written here on numpy rather than through a
general CRF library: exact log-space forward-backward, Viterbi and online filtering are a few
lines each and vectorise over all pairs at once, which is what the live tracker needs; the
online filter over whole recordings (`filter_and_smooth`) is one loop compiled by numba.

Training (maximum likelihood, L-BFGS) is in `phases.crf_training`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp as _scipy_logsumexp

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, FloatArray

IntArray = NDArray[np.int64]
FilterArrays = tuple[FloatArray, ...]  # `FilterState.arrays()`
N_STATES = 2
# The 'marginal' decision: a frame is in a phase when that is its more probable state.
MORE_PROBABLE = 0.5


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


# The filter runs in probability space: alpha_t ~ alpha_{t-1} M_t, normalised every frame, with
#     M_t[i, j] = weights[i, j] psi_t[j],  weights = exp(W - max W),  psi_t = exp([0, u_t])
# rescaled to a largest entry 1 (so no exp overflows), and no transition into frame 0.
#
# Fixed-lag smoothing needs, for the decided frame s = t - L, the backward message
#     beta_s = M_{s+1} M_{s+2} ... M_{s+L} 1
# (each product rescaled: only beta's direction matters). A sliding window product of L
# matrices costs O(L) per frame done naively; cut time into blocks of L frames instead. The
# window (s, s+L] is then a suffix of one block times a prefix of the next, so it takes one
# running prefix product per frame plus, once per block, the L suffix products of the block
# just completed: O(1) amortised per frame.
#
# One compiled step (`_filter_step`, one pair, one frame) does all of it; the live filter
# (`OnlineFilter`) calls it for every pair of a frame in one compiled call, the offline one
# (`filter_and_smooth`) in a compiled loop over each pair's frames: the same machine code from
# the same state, so the two agree bit for bit (tested). The exact posteriors
# (`posterior_rows`) share its forward step.


@compiled
def _potentials(value: float) -> tuple[float, float]:
    """psi = exp([0, value]) rescaled to a largest entry 1."""
    smaller = np.exp(-abs(value))
    if value > 0:
        return smaller, 1.0
    return 1.0, smaller


@compiled
def _forward(
    alpha_0: float, alpha_1: float, psi_0: float, psi_1: float, weights: FloatArray, first: bool
) -> tuple[float, float]:
    """The normalised forward message of a frame from the previous one (none into frame 0)."""
    if first:
        next_0, next_1 = alpha_0 * psi_0, alpha_1 * psi_1
    else:
        next_0 = (alpha_0 * weights[0, 0] + alpha_1 * weights[1, 0]) * psi_0
        next_1 = (alpha_0 * weights[0, 1] + alpha_1 * weights[1, 1]) * psi_1
    total = next_0 + next_1
    return next_0 / total, next_1 / total


@compiled
def _rescaled_product(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """out = a @ b (2 x 2), rescaled to entries summing to 1 (out is not a or b)."""
    for i in range(2):
        for j in range(2):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j]
    total = out[0, 0] + out[0, 1] + out[1, 0] + out[1, 1]
    for i in range(2):
        for j in range(2):
            out[i, j] /= total


@compiled
def _set_identity(out: FloatArray) -> None:
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = 1.0, 0.0, 0.0, 1.0


@dataclass
class FilterState:
    """The filter's state for P pairs (plain arrays, one row per pair; see above)."""

    alpha: FloatArray  # (P, 2) filtered p(x_t) of the newest frame
    alphas: FloatArray  # (P, L + 1, 2) the same for the last L + 1 frames (a ring)
    matrices: FloatArray  # (P, B, 2, 2) M of the current block's frames (B = max(L, 1))
    suffixes: FloatArray  # (P, B + 1, 2, 2) S[r] = M_r ... M_{B-1} of the last full block
    prefix: FloatArray  # (P, 2, 2) the current block's product so far
    early: FloatArray  # (P, 2, 2) M_1 ... M_t while t < L (frame 0's message so far)
    scratch: FloatArray  # (2, 2)

    @classmethod
    def empty(cls, n_pairs: int, lag: int) -> FilterState:
        block = max(lag, 1)
        identity = np.eye(2)
        return cls(
            alpha=np.full((n_pairs, 2), 0.5),
            alphas=np.zeros((n_pairs, lag + 1, 2)),
            matrices=np.zeros((n_pairs, block, 2, 2)),
            suffixes=np.tile(identity, (n_pairs, block + 1, 1, 1)),
            prefix=np.tile(identity, (n_pairs, 1, 1)),
            early=np.tile(identity, (n_pairs, 1, 1)),
            scratch=np.zeros((2, 2)),
        )

    def arrays(self) -> FilterArrays:
        """The arrays in the compiled step's order."""
        return (
            self.alpha,
            self.alphas,
            self.matrices,
            self.suffixes,
            self.prefix,
            self.early,
            self.scratch,
        )


@compiled
def _filter_step(
    p: int,
    t: int,
    value: float,
    weights: FloatArray,
    lag: int,
    state: FilterArrays,
) -> tuple[float, float]:
    """Frame t (unary score `value` of state 1) of pair p: returns the filtered p(x_t = 1) and
    the smoothed p(x_{t-L} = 1 | y_1..t) (for t < L: of frame 0; for L = 0 the filtered)."""
    alpha, alphas, matrices, suffixes, prefix, early, product = state
    psi_0, psi_1 = _potentials(value)
    alpha_0, alpha_1 = _forward(alpha[p, 0], alpha[p, 1], psi_0, psi_1, weights, t == 0)
    alpha[p, 0], alpha[p, 1] = alpha_0, alpha_1
    if lag == 0:
        return alpha_1, alpha_1
    ring = lag + 1
    alphas[p, t % ring, 0], alphas[p, t % ring, 1] = alpha_0, alpha_1
    position = t % lag
    matrix = matrices[p, position]
    matrix[0, 0], matrix[0, 1] = weights[0, 0] * psi_0, weights[0, 1] * psi_1
    matrix[1, 0], matrix[1, 1] = weights[1, 0] * psi_0, weights[1, 1] * psi_1
    if 0 < t < lag:
        _rescaled_product(early[p], matrix, product)
        early[p] = product
    _rescaled_product(prefix[p], matrix, product)
    prefix[p] = product
    if position == lag - 1:  # the block is complete: the window is exactly this block
        for r in range(lag - 1, -1, -1):
            _rescaled_product(matrices[p, r], suffixes[p, r + 1], suffixes[p, r])
        first = suffixes[p, 0]
        beta_0, beta_1 = first[0, 0] + first[0, 1], first[1, 0] + first[1, 1]
        _set_identity(prefix[p])
    else:  # the window: a suffix of the last full block, then this block's prefix
        head_0, head_1 = prefix[p, 0, 0] + prefix[p, 0, 1], prefix[p, 1, 0] + prefix[p, 1, 1]
        suffix = suffixes[p, position + 1]
        beta_0 = suffix[0, 0] * head_0 + suffix[0, 1] * head_1
        beta_1 = suffix[1, 0] * head_0 + suffix[1, 1] * head_1
    if t < lag:  # frame 0 with the frames so far
        beta_0, beta_1 = early[p, 0, 0] + early[p, 0, 1], early[p, 1, 0] + early[p, 1, 1]
        decided = alphas[p, 0]
    else:
        decided = alphas[p, (t - lag) % ring]
    one = decided[1] * beta_1
    return alpha_1, one / (decided[0] * beta_0 + one)


@compiled
def _filter_frame(
    t: int,
    score: FloatArray,
    weights: FloatArray,
    lag: int,
    state: FilterArrays,
    filtered: FloatArray,
    smoothed: FloatArray,
) -> None:
    """Frame t of every pair (scores (P,)) into filtered / smoothed (P,)."""
    for p in range(score.shape[0]):
        filtered[p], smoothed[p] = _filter_step(p, t, score[p], weights, lag, state)


class OnlineFilter:
    """p(x_t | y_1..t) for many pairs at once, one frame per `step`, in O(pairs) per frame.

    With `lag` = L > 0 it also gives the fixed-lag smoothed p(x_{t-L} | y_1..t) (`smoothed`),
    O(pairs) per frame amortised (blocks of L frames, see above). One compiled call per frame
    (`_filter_frame`); `filter_and_smooth` runs the same step over whole recordings.
    """

    def __init__(self, n_pairs: int, transition: FloatArray, lag: int = 0):
        if lag < 0:
            raise ValueError(f"lag must be >= 0, got {lag}")
        transition = np.asarray(transition, dtype=np.float64)
        self.transition = transition
        self.weights = np.exp(transition - transition.max())
        self.lag = lag
        self.n_pairs = n_pairs
        self.frames = 0
        self.state = FilterState.empty(n_pairs, lag)
        self._filtered = np.zeros(n_pairs)
        self._smoothed = np.zeros(n_pairs)

    def step(self, score: FloatArray) -> FloatArray:
        """Add one frame of unary scores of state 1 (P,); returns the filtered p(x_t = 1)."""
        _filter_frame(
            self.frames,
            np.ascontiguousarray(score, dtype=np.float64),
            self.weights,
            self.lag,
            self.state.arrays(),
            self._filtered,
            self._smoothed,
        )
        self.frames += 1
        return self._filtered.copy()

    def smoothed(self) -> FloatArray:
        """p(x_{t-L} = 1 | y_1..t) for the newest frame t and L = min(lag, t)."""
        return self._smoothed.copy()


def filter_and_smooth(
    score: FloatArray, transition: FloatArray, lag: int
) -> tuple[FloatArray, FloatArray]:
    """Filtered p(x_t = 1 | y_1..t) and fixed-lag p(x_s = 1 | y_1..s+lag) for scores (P, T).

    What `OnlineFilter` gives frame by frame, for whole sequences at once: the same step
    (`_filter_step`), pair by pair in a compiled loop. Frames without `lag` successors are
    undecided (0). Equal to the exact log-space posteriors to rounding (tested)."""
    if lag < 0:
        raise ValueError(f"lag must be >= 0, got {lag}")
    n_pairs, n_frames = score.shape
    filtered = np.empty((n_pairs, n_frames))
    smoothed = np.zeros((n_pairs, n_frames))
    transition = np.asarray(transition, dtype=np.float64)
    weights = np.exp(transition - transition.max())
    state = FilterState.empty(1, lag)
    _filter_rows(
        np.ascontiguousarray(score, dtype=np.float64),
        weights,
        lag,
        state.arrays(),
        filtered,
        smoothed,
    )
    if lag == 0:
        return filtered, filtered.copy()
    return filtered, smoothed


@compiled
def _filter_rows(
    score: FloatArray,
    weights: FloatArray,
    lag: int,
    state: FilterArrays,
    filtered: FloatArray,
    smoothed: FloatArray,
) -> None:
    """`_filter_step` over every frame of every row of score (P, T), into filtered and
    (lag > 0) smoothed, from a fresh one-pair state (alpha 1/2, identity products) per row."""
    alpha, _, _, suffixes, prefix, early, _ = state
    n_pairs, n_frames = score.shape
    for p in range(n_pairs):
        alpha[0, 0], alpha[0, 1] = 0.5, 0.5
        _set_identity(prefix[0])
        _set_identity(early[0])
        for r in range(suffixes.shape[1]):
            _set_identity(suffixes[0, r])
        for t in range(n_frames):
            now, decided = _filter_step(0, t, score[p, t], weights, lag, state)
            filtered[p, t] = now
            if lag and t >= lag:
                smoothed[p, t - lag] = decided


# --------------------------------------------------------------------------- MAP decoding
#
# The max-product recursion of both decoders, per pair (log space, two states):
#     best_t[j] = u_t[j] + max_i (best_{t-1}[i] + W[i, j]),   back_t[j] = argmax_i (...)
# shifted after every frame so that max_j best_t[j] = 0 (the numbers stay bounded; only
# differences matter). Ties go to state 0 (no phase), in the recursion and at the end, so the
# exact and the fixed-lag decoders make the same choices from the same numbers.


def viterbi_rows(score: FloatArray, transition: FloatArray) -> BoolArray:
    """The MAP label sequence (P, T) of every row of unary scores (P, T) of state 1 (the exact
    offline decision: each frame decided with the whole recording)."""
    score = np.ascontiguousarray(score, dtype=np.float64)
    states = np.zeros(score.shape, dtype=np.bool_)
    if score.shape[1]:
        _viterbi_rows(score, np.asarray(transition, dtype=np.float64), states)
    return states


@compiled
def _viterbi_rows(score: FloatArray, transition: FloatArray, states: BoolArray) -> None:
    """The max-product recursion (above) over each row of score (P, T), then the backtrack
    from the best final state, into states (P, T)."""
    n_pairs, n_frames = score.shape
    back = np.zeros((n_frames, 2), dtype=np.bool_)  # True: the best predecessor is state 1
    for p in range(n_pairs):
        best_0, best_1 = 0.0, score[p, 0]
        top = max(best_0, best_1)
        best_0, best_1 = best_0 - top, best_1 - top
        for t in range(1, n_frames):
            stay_0, enter_0 = best_0 + transition[0, 0], best_1 + transition[1, 0]
            stay_1, enter_1 = best_1 + transition[1, 1], best_0 + transition[0, 1]
            back[t, 0] = enter_0 > stay_0
            back[t, 1] = stay_1 > enter_1
            new_0 = max(stay_0, enter_0)
            new_1 = max(stay_1, enter_1) + score[p, t]
            top = max(new_0, new_1)
            best_0, best_1 = new_0 - top, new_1 - top
        state = best_1 > best_0
        for t in range(n_frames - 1, -1, -1):
            states[p, t] = state
            state = back[t, 1] if state else back[t, 0]


class FixedLagViterbi:
    """The MAP decision with a bounded lag, for many pairs at once, one frame per `step`.

    At frame t the decision for frame t - L is the state of frame t - L on the MAP sequence of
    frames 0..t (the best path ending in the best state of t, traced back L frames). Offline
    the same decision is `fixed_lag_viterbi`; with the whole recording as the lag it is
    `viterbi_rows`. `now` is the lag-0 decision (the best state of t). O(pairs x L) per frame
    in one compiled call (the backtrack over a ring of the last L + 1 frames' pointers).
    """

    def __init__(self, n_pairs: int, transition: FloatArray, lag: int = 0):
        if lag < 0:
            raise ValueError(f"lag must be >= 0, got {lag}")
        self.transition = np.asarray(transition, dtype=np.float64)
        self.lag = lag
        self.n_pairs = n_pairs
        self.frames = 0
        self.best = np.zeros((n_pairs, N_STATES))
        self._back = np.zeros((lag + 1, n_pairs, N_STATES), dtype=np.bool_)
        self.decided = np.zeros(n_pairs, dtype=np.bool_)  # frame t - L (False while t < L)
        self.now = np.zeros(n_pairs, dtype=np.bool_)  # frame t

    def step(self, score: FloatArray) -> BoolArray:
        """Add one frame of unary scores of state 1 (P,); returns the decision for frame
        t - L (all False while fewer than L frames came before)."""
        _lag_viterbi_step(
            self.best,
            self._back,
            self.frames,
            np.ascontiguousarray(score, dtype=np.float64),
            self.transition,
            self.decided,
            self.now,
        )
        self.frames += 1
        return self.decided.copy()


@compiled
def _lag_viterbi_step(
    best: FloatArray,
    back: BoolArray,
    frame: int,
    score: FloatArray,
    transition: FloatArray,
    decided: BoolArray,
    now: BoolArray,
) -> None:
    """One frame of `FixedLagViterbi` for every pair: the recursion (as `_viterbi_rows`) into
    best (P, 2) and the ring back (L + 1, P, 2) at slot frame % (L + 1), then the backtrack
    from the best state over the last L frames into decided (P,), and that state into now."""
    ring = back.shape[0]
    lag = ring - 1
    slot = frame % ring
    for p in range(best.shape[0]):
        if frame == 0:
            new_0, new_1 = 0.0, score[p]
            back[slot, p, 0] = False
            back[slot, p, 1] = False
        else:
            best_0, best_1 = best[p, 0], best[p, 1]
            stay_0, enter_0 = best_0 + transition[0, 0], best_1 + transition[1, 0]
            stay_1, enter_1 = best_1 + transition[1, 1], best_0 + transition[0, 1]
            back[slot, p, 0] = enter_0 > stay_0
            back[slot, p, 1] = stay_1 > enter_1
            new_0 = max(stay_0, enter_0)
            new_1 = max(stay_1, enter_1) + score[p]
        top = max(new_0, new_1)
        best[p, 0], best[p, 1] = new_0 - top, new_1 - top
        state = best[p, 1] > best[p, 0]
        now[p] = state
        if frame < lag:
            decided[p] = False
            continue
        for k in range(lag):  # from frame t back to frame t - L
            state = back[(frame - k) % ring, p, 1] if state else back[(frame - k) % ring, p, 0]
        decided[p] = state


def fixed_lag_viterbi(score: FloatArray, transition: FloatArray, lag: int) -> BoolArray:
    """The decisions (P, T) `FixedLagViterbi` makes over unary scores (P, T): frame s decided
    at frame s + lag; the last `lag` frames, never decided, are False."""
    n_pairs, n_frames = score.shape
    decoder = FixedLagViterbi(n_pairs, transition, lag)
    states = np.zeros((n_pairs, n_frames), dtype=np.bool_)
    columns = np.ascontiguousarray(np.asarray(score, dtype=np.float64).T)
    for t in range(n_frames):
        decided = decoder.step(columns[t])
        if t >= lag:
            states[:, t - lag] = decided
    return states


def posterior_rows(score: FloatArray, transition: FloatArray) -> FloatArray:
    """The exact posterior marginals p(x_t = 1 | y_1..T) (P, T) of every row of unary scores
    (P, T): each frame decided with the whole recording (forward-backward in probability
    space, every message normalised)."""
    score = np.ascontiguousarray(score, dtype=np.float64)
    out = np.zeros(score.shape)
    if score.shape[1]:
        transition = np.asarray(transition, dtype=np.float64)
        _posterior_rows(score, np.exp(transition - transition.max()), out)
    return out


@compiled
def _posterior_rows(score: FloatArray, weights: FloatArray, out: FloatArray) -> None:
    """Forward-backward over each row of score (P, T) into out (P, T): alpha_t by the
    filter's forward step (`_forward`), beta_T = 1 and beta_t[i] =
    sum_j weights[i, j] psi_{t+1}[j] beta_{t+1}[j], both normalised to sum 1."""
    n_pairs, n_frames = score.shape
    alpha = np.empty((n_frames, 2))
    for p in range(n_pairs):
        alpha_0, alpha_1 = 0.5, 0.5
        for t in range(n_frames):
            psi_0, psi_1 = _potentials(score[p, t])
            alpha_0, alpha_1 = _forward(alpha_0, alpha_1, psi_0, psi_1, weights, t == 0)
            alpha[t, 0], alpha[t, 1] = alpha_0, alpha_1
        beta_0, beta_1 = 0.5, 0.5
        for t in range(n_frames - 1, -1, -1):
            one = alpha[t, 1] * beta_1
            out[p, t] = one / (alpha[t, 0] * beta_0 + one)
            psi_0, psi_1 = _potentials(score[p, t])
            carried_0, carried_1 = psi_0 * beta_0, psi_1 * beta_1
            next_0 = weights[0, 0] * carried_0 + weights[0, 1] * carried_1
            next_1 = weights[1, 0] * carried_0 + weights[1, 1] * carried_1
            total = next_0 + next_1
            beta_0, beta_1 = next_0 / total, next_1 / total


def warm_up() -> None:
    """Compile, or load from numba's cache, the live filter and MAP steps (one frame of one
    pair each), so that a node that builds its tracker before it subscribes never delays its
    first frame."""
    transition = np.zeros((2, 2))
    OnlineFilter(1, transition, lag=1).step(np.zeros(1))
    FixedLagViterbi(1, transition, lag=1).step(np.zeros(1))
