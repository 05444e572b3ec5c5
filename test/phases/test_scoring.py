"""Transition scoring on hand-made cases with hand-computed counts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.phases.scoring import constraint_error, score_transitions


def test_perfect_detection() -> None:
    score = score_transitions([(1.0, 2.0), (4.0, 6.0)], [(1.0, 2.0), (4.0, 6.0)])
    assert (score.true_positives, score.false_positives, score.false_negatives) == (4, 0, 0)
    assert score.precision == 1.0 and score.recall == 1.0 and score.timing_std_ms == 0.0


def test_timing_errors_of_matched_transitions() -> None:
    score = score_transitions([(1.0, 2.0)], [(1.1, 1.8)])
    assert score.true_positives == 2
    assert sorted(score.timing_errors) == pytest.approx([-0.2, 0.1])
    assert score.timing_std_ms == pytest.approx(150.0)  # std of {+100, -200} ms


def test_split_detection_inside_one_true_phase() -> None:
    # One true phase, detected as two pieces: one block; 2 true vs 4 detected transitions.
    score = score_transitions([(1.0, 5.0)], [(1.1, 2.0), (3.0, 5.2)])
    assert (score.true_positives, score.false_positives, score.false_negatives) == (2, 2, 0)
    assert sorted(score.timing_errors) == pytest.approx([0.1, 0.2])


def test_merged_detection_over_two_true_phases() -> None:
    score = score_transitions([(1.0, 2.0), (3.0, 4.0)], [(0.9, 4.1)])
    assert (score.true_positives, score.false_positives, score.false_negatives) == (2, 0, 2)


def test_unmatched_phases_are_false_positives_and_negatives() -> None:
    score = score_transitions([(1.0, 2.0), (8.0, 9.0)], [(1.0, 2.0), (5.0, 6.0)])
    assert (score.true_positives, score.false_positives, score.false_negatives) == (2, 2, 2)
    assert score.precision == 0.5 and score.recall == 0.5


def test_one_to_one_matching_picks_the_cheapest_assignment() -> None:
    # Block of true (0, 10) with detected (0.5, 3), (4, 10): true start 0 -> 0.5 (not 4).
    score = score_transitions([(0.0, 10.0)], [(0.5, 3.0), (4.0, 10.0)])
    assert sorted(score.timing_errors) == pytest.approx([0.0, 0.5])
    assert score.false_positives == 2


def test_recording_edges_are_not_transitions() -> None:
    score = score_transitions([(3.0, 10.0)], [(3.2, 10.0)], span=(0.0, 10.0), edge_tolerance=0.05)
    assert (score.true_positives, score.false_positives, score.false_negatives) == (1, 0, 0)


def test_summing_scores() -> None:
    total = score_transitions([(1.0, 2.0)], [(1.0, 2.0)]) + score_transitions([(1.0, 2.0)], [])
    assert (total.true_positives, total.false_negatives) == (2, 2)
    assert total.recall == 0.5


def test_constraint_error_of_a_known_perturbation() -> None:
    true_r = Rotation.from_euler("xyz", [0.1, 0.5, -0.3])
    true_t = np.array([0.1, 0.2, -0.05])
    delta_r = Rotation.from_rotvec([0.0, 0.0, np.radians(2.0)])
    delta_t = np.array([0.003, 0.0, 0.004])
    # T_est = Delta * T_true, so T_est * inverse(T_true) = Delta exactly.
    est_r = delta_r * true_r
    est_t = delta_r.apply(true_t) + delta_t
    t_err, r_err = constraint_error(est_t, est_r.as_quat(), true_t, true_r.as_quat())
    assert t_err == pytest.approx(0.005)
    assert np.degrees(r_err) == pytest.approx(2.0)
    assert constraint_error(true_t, true_r.as_quat(), true_t, -true_r.as_quat()) == pytest.approx(
        (0.0, 0.0), abs=1e-12
    )


def test_nothing_detected_and_nothing_to_find_is_not_a_perfect_score() -> None:
    from interaction_segmenter.phases.reporting import ratio, summary_lines

    empty = score_transitions([], [])
    assert np.isnan(empty.precision) and np.isnan(empty.recall)
    missed = score_transitions([(1.0, 2.0)], [])
    assert np.isnan(missed.precision) and missed.recall == 0.0
    assert ratio(empty.precision) == "n/a" and ratio(0.5) == "0.500"
    assert "precision n/a" in summary_lines([], [])[0]


def test_matches_further_apart_than_the_offset_are_errors_of_both_kinds() -> None:
    true, detected = [(1.0, 5.0)], [(1.5, 7.0)]  # start 0.5 s late, end 2 s late
    block = score_transitions(true, detected)
    assert (block.true_positives, block.false_positives, block.false_negatives) == (2, 0, 0)
    near = score_transitions(true, detected, max_offset_s=1.0)
    assert (near.true_positives, near.false_positives, near.false_negatives) == (1, 1, 1)
    assert near.timing_errors == [0.5]
    # Two detected starts in one block: the one within the offset is the match.
    two = score_transitions([(1.0, 9.0)], [(1.2, 3.0), (3.1, 9.0)], max_offset_s=1.0)
    assert two.true_positives == 2 and two.false_positives == 2 and two.false_negatives == 0


def test_offline_detection_latency_of_object_phases() -> None:
    """A phase dated to 1.0 s whose attachment is known from 3.0 s on: 2 s + the lag."""
    import numpy as np

    from interaction_segmenter.common.types import PairPhases, Results
    from interaction_segmenter.phases.analysis import PhaseTrace
    from interaction_segmenter.phases.reporting import detection_latency_lines

    times = np.arange(0, 10, 0.5)
    states = np.zeros((1, times.size), dtype=bool)
    states[0, (times >= 3.0) & (times <= 6.0)] = True
    trace = PhaseTrace(
        times=times,
        pairs=[("base", "cap")],
        probabilities=np.zeros((1, times.size)),
        decided_probabilities=np.zeros((1, times.size)),
        states=states,
        hand_pairs=[],
        hand_probabilities=np.zeros((0, times.size)),
        hand_states=np.zeros((0, times.size), dtype=bool),
    )
    results = Results(phases=[PairPhases("base", "cap", [(1.0, 6.0)])])
    lines = detection_latency_lines(results, trace, [("base", "cap")], lag_s=0.5)
    assert "1 phases" in lines[-1] and "median 2.50" in lines[-1]
    assert "0.50 (the smoothing lag" in lines[1]
