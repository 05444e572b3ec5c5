"""Hand-object phases from finger-object phases by vote (Baisero et al., section IV-C).

A hand is in a phase with an object when enough of its fingers are: for the paper's three
tracked fingers i, j, k that is h_t = 1[i_t + j_t + k_t > 1] (majority). `any` and `all` are
the lenient and strict alternatives. Each finger-object pair is decided by its own CRF.
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.types import BoolArray, FloatArray

VoteRule = Literal["majority", "any", "all"]
VOTE_RULES: tuple[VoteRule, ...] = get_args(VoteRule)


def vote(finger_states: BoolArray, rule: VoteRule = "majority", axis: int = 0) -> BoolArray:
    """Combine finger states along `axis` (the fingers of one hand) into hand states.

    majority: more than half of the fingers (strictly, so 2 of 3 and 3 of 4); any: at least one;
    all: every finger. A hand without fingers is never in a phase.
    """
    states = np.asarray(finger_states, dtype=bool)
    n_fingers = states.shape[axis]
    if n_fingers == 0:
        shape = list(states.shape)
        del shape[axis]
        return np.zeros(shape, dtype=bool)
    if rule == "majority":
        return np.asarray(2 * states.sum(axis=axis) > n_fingers)
    if rule == "any":
        return np.asarray(states.any(axis=axis))
    if rule == "all":
        return np.asarray(states.all(axis=axis))
    raise ValueError(f"unknown vote rule {rule!r}; expected one of {', '.join(VOTE_RULES)}")


@compiled
def _hysteresis(previous: bool, probability: float, on: float, off: float) -> bool:
    """The state after one frame: a phase starts when p > on and ends when p < off (off <=
    on); in between the previous state holds."""
    return probability > on or (previous and probability >= off)


@compiled
def _hysteresis_rows(probabilities: FloatArray, on: float, off: float, out: BoolArray) -> None:
    """`_hysteresis` along each row of probabilities (N, T), from False, into out (N, T)."""
    for row in range(probabilities.shape[0]):
        state = False
        for t in range(probabilities.shape[1]):
            state = _hysteresis(state, probabilities[row, t], on, off)
            out[row, t] = state


@compiled
def _hysteresis_frame(
    previous: BoolArray, probabilities: FloatArray, on: float, off: float, out: BoolArray
) -> None:
    """`_hysteresis` for one frame of every pair (N,)."""
    for p in range(probabilities.shape[0]):
        out[p] = _hysteresis(previous[p], probabilities[p], on, off)


def hysteresis(probabilities: FloatArray, on: float, off: float) -> BoolArray:
    """Decisions (..., T) with hysteresis: a phase starts when p > on and ends when p < off
    (off <= on); in between the previous state holds (False before any decision).

    A pair held still in a hand gives no evidence either way; its probability sags but rarely
    falls far, so a lower release threshold keeps one phase from being split in two.
    """
    p = np.asarray(probabilities, dtype=np.float64)
    rows = np.ascontiguousarray(p.reshape(-1, p.shape[-1]) if p.ndim else p.reshape(1, 1))
    out = np.zeros(rows.shape, dtype=np.bool_)
    if rows.size:
        _hysteresis_rows(rows, float(on), float(off), out)
    return out.reshape(p.shape)


def hysteresis_step(
    previous: BoolArray, probabilities: FloatArray, on: float, off: float
) -> BoolArray:
    """One frame of `hysteresis` for every pair: the new states from the previous ones."""
    p = np.ascontiguousarray(probabilities, dtype=np.float64)
    out = np.zeros(p.shape, dtype=np.bool_)
    _hysteresis_frame(np.ascontiguousarray(previous, dtype=np.bool_), p, float(on), float(off), out)
    return out


def warm_up() -> None:
    """Compile, or load from numba's cache, the live step."""
    hysteresis_step(np.zeros(1, bool), np.zeros(1), 0.5, 0.5)


def hand_probability(finger_probabilities: FloatArray, axis: int = 0) -> FloatArray:
    """A displayable hand-object probability: the mean of its fingers' filtered probabilities.

    The decision itself is the vote over the finger states; this is only for plots and messages.
    """
    probabilities = np.asarray(finger_probabilities, dtype=np.float64)
    if probabilities.shape[axis] == 0:
        shape = list(probabilities.shape)
        del shape[axis]
        return np.zeros(shape)
    return np.asarray(probabilities.mean(axis=axis))
