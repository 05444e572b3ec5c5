"""Training from hand-level labels only (issue 11, must-show 1).

Real datasets label hands, not fingers. Here every finger-object phase is removed from the
simulator's labels of three demonstrations of the hesitant style (which the default model
never saw), the model is trained from the hand-object phases alone (latent finger labels,
phases.hand_labels), and scored per hand-object transition (matches at most 1 s apart) on two
further demonstrations of that style against the simulator's ground truth.
"""

from __future__ import annotations

import dataclasses

import pytest

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.types import Results
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.phases.training import TrainingRecording, train_model
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

TRAIN_SEEDS = (41, 42, 43)
TEST_SEEDS = (51, 52)


def _recording(seed: int, hand_level_only: bool) -> TrainingRecording:
    sim = simulate_assembly(seed, STYLES["hesitant"])
    tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
    labels = sim.labels
    if hand_level_only:
        fingers = set(sim.scene.fingers)
        labels = Results(
            [p for p in labels.phases if p.a not in fingers],
            labels.constraints,
            labels.assembly_order,
        )
        assert not any(p.a in fingers for p in labels.phases)
    return TrainingRecording(tracks, sim.scene, labels)


@pytest.fixture(scope="module")
def trained():
    recordings = [_recording(seed, hand_level_only=True) for seed in TRAIN_SEEDS]
    model = train_model(recordings, windows_s=(0.1,))
    # The decisions of the default model (docs/models.md).
    return dataclasses.replace(
        model,
        smoothing_lag_s=1.0,
        threshold=0.6,
        release_threshold=0.1,
        object_phases="rigid",
        stillness=StillnessSettings(),
    )


def test_hand_level_labels_give_latent_finger_labels(trained) -> None:
    counts = trained.metadata["labelled_frames"]["finger_object"]
    assert counts["in_phase"] > 0
    assert counts["latent_in_phase"] == counts["in_phase"]  # every finger label inferred


def test_trained_from_hand_labels_meets_the_targets_on_unseen_demonstrations(trained) -> None:
    total = TransitionScore()
    for seed in TEST_SEEDS:
        test = _recording(seed, hand_level_only=False)
        results, _ = analyze_tracks(test.tracks, test.scene, trained)
        times = test.tracks.times
        span = (float(times[0]), float(times[-1]) - trained.smoothing_lag_s)
        pairs, _ = evaluate_results(results, test.labels, test.scene, span, max_offset_s=1.0)
        for pair in pairs:
            if pair.kind == "hand":
                total = total + pair.score
    print(
        f"\nhand-level training, hesitant seeds {TEST_SEEDS}: TP {total.true_positives} "
        f"FP {total.false_positives} FN {total.false_negatives} precision {total.precision:.3f} "
        f"recall {total.recall:.3f} timing std {total.timing_std_ms:.1f} ms"
    )
    assert total.true_positives >= 20
    assert total.precision >= 0.95
    assert total.recall >= 0.90
