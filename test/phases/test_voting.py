"""Hand phases from finger phases by vote."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from interaction_segmenter.common.intervals import intervals_to_states, states_to_intervals
from interaction_segmenter.phases.voting import hand_probability, hysteresis, hysteresis_step, vote


def test_vote_rules_on_every_combination_of_three_fingers() -> None:
    combos = np.array(list(itertools.product([False, True], repeat=3))).T  # (3 fingers, 8)
    counts = combos.sum(axis=0)
    np.testing.assert_array_equal(vote(combos), counts > 1)  # h = 1[i + j + k > 1]
    np.testing.assert_array_equal(vote(combos, "any"), counts >= 1)
    np.testing.assert_array_equal(vote(combos, "all"), counts == 3)


def test_majority_is_strict_for_even_finger_counts() -> None:
    four = np.array([[1, 1, 1], [1, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=bool)  # (4, 3)
    np.testing.assert_array_equal(vote(four), [False, True, False])


def test_unknown_rule_and_empty_hand() -> None:
    with pytest.raises(ValueError, match="majority"):
        vote(np.ones((3, 2), bool), "most")
    assert not vote(np.zeros((0, 5), bool)).any()


def test_intervals_round_trip() -> None:
    times = np.arange(10) * 0.5
    states = np.array([0, 1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    intervals = states_to_intervals(times, states)
    assert intervals == [(0.5, 1.0), (2.5, 2.5), (3.5, 4.5)]
    np.testing.assert_array_equal(intervals_to_states(times, intervals), states)


def test_hand_probability_is_the_finger_mean() -> None:
    p = np.array([[0.2, 0.9], [0.4, 0.8], [0.9, 0.1]])
    np.testing.assert_allclose(hand_probability(p), [0.5, 0.6])


def test_hysteresis_by_hand_and_against_its_step() -> None:
    p = np.array([0.1, 0.7, 0.5, 0.3, 0.25, 0.5, 0.9, 0.1, 0.6])
    np.testing.assert_array_equal(
        hysteresis(p, on=0.6, off=0.3),
        [False, True, True, True, False, False, True, False, False],
    )
    rng = np.random.default_rng(3)
    probabilities = rng.random((5, 300))
    state = np.zeros(5, dtype=bool)
    expected = []
    for t in range(300):
        state = hysteresis_step(state, probabilities[:, t], 0.6, 0.2)
        expected.append(state)
    np.testing.assert_array_equal(hysteresis(probabilities, 0.6, 0.2), np.array(expected).T)
    # Without a release threshold below it, it is the plain threshold.
    np.testing.assert_array_equal(hysteresis(probabilities, 0.4, 0.4), probabilities > 0.4)
