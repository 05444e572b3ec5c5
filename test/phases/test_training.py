"""train_model: feature scaling from its definition, label states, and a model that finds the
phases of the simulator's ground truth on a recording it was trained on and on an unseen one."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.types import PairPhases, Results
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.features import batch_pair_features, window_samples
from interaction_segmenter.phases.layout import PairLayout, scene_tracks
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.training import TrainingRecording, label_states, train_model
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly


def recording(seed: int) -> TrainingRecording:
    sim = simulate_assembly(seed, STYLES["brisk"], n_parts=3)
    tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
    return TrainingRecording(tracks, sim.scene, sim.labels)


@pytest.fixture(scope="module")
def trained() -> tuple[TrainingRecording, object]:
    train = recording(41)
    model = train_model([train], windows_s=(0.1,), feature_transform="sqrt", max_iterations=60)
    return train, model


def test_feature_scale_is_the_std_of_observed_training_features(trained) -> None:
    train, model = trained
    layout = PairLayout.for_scene(train.scene)
    tracks = scene_tracks(train.tracks, train.scene)
    rate = train.scene.rate_hz
    raw = batch_pair_features(
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        layout.pair_a,
        layout.pair_b,
        window_samples((0.1,), rate),
        rate,
    ).reshape(-1, 18)
    observed = raw[np.any(raw != 0.0, axis=1)]
    np.testing.assert_allclose(model.feature_scale, observed.std(axis=0), rtol=1e-12)
    report = model.metadata["training"]
    n_frames = train.tracks.n_frames
    assert report["finger_object"]["frames"] == np.sum(layout.kind == 0) * n_frames
    assert report["object_object"]["frames"] == np.sum(layout.kind == 1) * n_frames


def test_label_states_match_the_labelled_intervals() -> None:
    scene = recording(41).scene
    layout = PairLayout.for_scene(scene)
    times = np.arange(0.0, 10.0, 0.5)
    finger, obj = scene.fingers[0], scene.objects[0]
    first, second = scene.objects[0], scene.objects[1]
    labels = Results(
        phases=[
            PairPhases(finger, obj, [(1.0, 2.0), (5.0, 5.0)]),
            PairPhases(second, first, [(3.0, 4.5)]),  # object pairs match in either order
        ]
    )
    states = label_states(layout, labels, times)
    names = layout.names
    expected = np.zeros_like(states)
    expected[names.index((finger, obj))] = ((times >= 1) & (times <= 2)) | (times == 5)
    expected[names.index((first, second))] = (times >= 3) & (times <= 4.5)
    np.testing.assert_array_equal(states, expected)


def hand_score(model, test: TrainingRecording) -> TransitionScore:
    results, _ = analyze_tracks(test.tracks, test.scene, model)
    times = test.tracks.times
    span = (float(times[0]), float(times[-1]) - model.smoothing_lag_s)
    pairs, _ = evaluate_results(results, test.labels, test.scene, span)
    return sum((p.score for p in pairs if p.kind == "hand"), TransitionScore())


def test_trained_model_finds_hand_phases_seen_and_unseen(trained) -> None:
    train, model = trained
    # The shipped model's decision rule (docs/models.md): start 0.6, release 0.2, lag 1 s.
    model = replace(model, threshold=0.6, release_threshold=0.2, smoothing_lag_s=1.0)
    for test in (train, recording(42)):
        score = hand_score(model, test)
        print(f"hand-object: P {score.precision:.3f} R {score.recall:.3f}")
        assert score.true_positives >= 8
        assert score.precision >= 0.85 and score.recall >= 0.9


def test_no_recordings_is_an_error() -> None:
    with pytest.raises(ValueError, match="no training recordings"):
        train_model([])
