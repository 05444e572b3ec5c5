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


def test_three_objects_with_the_joint_sum_weighted_like_the_motion_columns() -> None:
    """13 features with a third object (ball): with the balanced joint weight (2.35) the CLM
    fits its training sequence; with equal weights it reached 0.87-0.90 there (docs/clm.md)."""
    train = labelled(1, "person_c_3obj")
    new = [labelled(seed, "person_c_3obj") for seed in (2, 3)]
    assert train[0].values.shape[1] == 13
    scores = score(train, new, clm.ClmSettings(), peers=False)
    equal = score(train, new, clm.ClmSettings(joint_weight=1.0), peers=False)
    print(
        f"\n3 objects: train {scores.clm_train:.3f}, new {np.round(scores.clm_new, 3)}; "
        f"equal weights: train {equal.clm_train:.3f}, new {np.round(equal.clm_new, 3)}"
    )
    assert scores.clm_train >= 0.93
    assert min(scores.clm_new) >= 0.85
    assert scores.clm_train > equal.clm_train
