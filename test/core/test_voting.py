"""Hand phases from finger phases by vote."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from interaction_segmenter.core.voting import (
    hand_probability,
    intervals_to_states,
    states_to_intervals,
    vote,
)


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
