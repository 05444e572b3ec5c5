"""Hand-object phases from finger-object phases by vote (Baisero et al., section IV-C).

A hand is in a phase with an object when enough of its fingers are: for the paper's three
tracked fingers i, j, k that is h_t = 1[i_t + j_t + k_t > 1] (majority). `any` and `all` are
the lenient and strict alternatives. Each finger-object pair is decided by its own CRF.
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np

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


def hysteresis(probabilities: FloatArray, on: float, off: float) -> BoolArray:
    """Decisions (..., T) with hysteresis: a phase starts when p > on and ends when p < off
    (off <= on); in between the previous state holds (False before any decision).

    A pair held still in a hand gives no evidence either way; its probability sags but rarely
    falls far, so a lower release threshold keeps one phase from being split in two.
    """
    p = np.asarray(probabilities, dtype=np.float64)
    decided = (p > on) | (p < off)
    n_frames = p.shape[-1]
    # The last frame at or before t with a decision, then its decision (forward fill).
    last = np.where(decided, np.arange(n_frames), -1)
    last = np.maximum.accumulate(last, axis=-1)
    state = np.take_along_axis(p > on, np.maximum(last, 0), axis=-1)
    return np.asarray(state & (last >= 0))


def hysteresis_step(
    previous: BoolArray, probabilities: FloatArray, on: float, off: float
) -> BoolArray:
    """One frame of `hysteresis`: the new states from the previous ones."""
    return np.asarray((probabilities > on) | (previous & (probabilities >= off)))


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
