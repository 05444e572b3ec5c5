"""Must show 1: accuracy after the optimal label permutation on simulated glove sequences.

Trained on one sequence of one person (style "person_a", ~385 frames); scored on sequences
of another person (other calibration, faster, re-grasps: "person_b") including ~1500-frame
ones, with the paper's FFNN and a 3-state Gaussian HMM on the same features in the same run.
"""

from __future__ import annotations

import numpy as np
from support.glove_features import labelled

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.evaluation import score


def test_clm_accuracy_on_training_and_new_sequences() -> None:
    train = labelled(1, "person_a")
    # Seeds 11-17 and 21-22 chose the defaults (K, lambda position); these are fresh.
    short = [labelled(seed, "person_b") for seed in (31, 32, 33)]
    long = [labelled(seed, "person_b_long") for seed in (41,)]
    assert 350 <= train[0].n_frames <= 400 and 1400 <= long[0][0].n_frames <= 1600
    scores = score(train, [*short, *long], clm.ClmSettings())
    print(
        f"\ntrain: CLM {scores.clm_train:.3f} FFNN {scores.ffnn_train:.3f}\n"
        f"new:   CLM {np.round(scores.clm_new, 3)} FFNN {np.round(scores.ffnn_new, 3)} "
        f"HMM {np.round(scores.hmm_new, 3)}"
    )
    assert scores.clm_train >= 0.95
    assert np.mean(scores.clm_new) >= 0.90
    assert scores.clm_new[-1] >= 0.90  # the ~1500-frame sequence
    assert np.mean(scores.clm_new) >= np.mean(scores.ffnn_new)


def test_four_objects_with_the_hand_object_distances() -> None:
    """22 features with four objects (cup, box, ball, bottle; the bottle's grasp closes the hand
    almost as far as the cup's, the ball's almost as the box's): held still, two objects differ
    only in the joint sum; the hand-object distance columns tell them apart on new sequences
    (measured: 0.928 / 0.937 with them, 0.911 / 0.871 without; docs/clm.md)."""
    train = labelled(1, "person_e_4obj")
    new = [labelled(seed, "person_e_4obj") for seed in (2, 3)]
    assert train[0].values.shape[1] == 22
    scores = score(train, new, clm.ClmSettings(), peers=False)
    plain = score(train, new, clm.ClmSettings(distance_weight=0.0), peers=False)
    print(
        f"\n4 objects: train {scores.clm_train:.3f}, new {np.round(scores.clm_new, 3)}; "
        f"without distances: train {plain.clm_train:.3f}, new {np.round(plain.clm_new, 3)}"
    )
    assert scores.clm_train >= 0.93
    assert min(scores.clm_new) >= 0.90
    assert np.mean(scores.clm_new) > np.mean(plain.clm_new)
