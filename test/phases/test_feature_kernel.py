"""The feature stage's one kernel: the live step over a shipped bag gives the offline loop's
numbers bit for bit (features, the pairs' relative poses, the CRF's unary scores)."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.common import paths
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases import score_kernel
from interaction_segmenter.phases.analysis import model_scores
from interaction_segmenter.phases.features import (
    SIGNAL_DIMS,
    batch_pair_features,
    pair_feature_rows,
    window_samples,
)
from interaction_segmenter.phases.layout import PairLayout, scene_tracks
from interaction_segmenter.phases.model import PAIR_KINDS
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.streaming_features import StreamingPairFeatures


def test_the_live_step_over_a_shipped_bag_equals_the_offline_loop_exactly() -> None:
    bag = paths.bags_dir() / "assembly_demo"
    scene = load_scene(paths.bags_dir() / "assembly_demo.scene.yaml")
    tracks, _ = read_tracks(bag, scene, warn=False)
    tracks = scene_tracks(tracks, scene)
    layout = PairLayout.for_scene(scene)
    model = load_model(default_model_path())
    rate = float(scene.rate_hz)
    windows = window_samples(model.windows_s, rate)
    a, b = layout.pair_a, layout.pair_b
    n_pairs, n_frames = len(a), tracks.n_frames
    offline = batch_pair_features(
        tracks.positions, tracks.quaternions, tracks.valid, a, b, windows, rate
    )
    relative = np.zeros((n_pairs, n_frames, SIGNAL_DIMS))
    for _ in pair_feature_rows(
        tracks.positions, tracks.quaternions, tracks.valid, a, b, windows, rate, relative,
        np.arange(n_pairs),
    ):  # fmt: skip
        pass
    _, offline_scores = model_scores(tracks, scene, model, rate)
    weights = [model.crfs[name].state_weights for name in PAIR_KINDS]
    kinds = [np.flatnonzero(layout.kind == k) for k in range(len(PAIR_KINDS))]

    live = StreamingPairFeatures(len(layout.bodies), a, b, windows, rate)
    mismatched = []
    for t in range(n_frames):
        raw = live.update(tracks.positions[:, t], tracks.quaternions[:, t], tracks.valid[:, t])
        if not np.array_equal(raw, offline[:, t]):
            mismatched.append(("features", t))
        signal = np.hstack([live.last_relative_positions, live.last_relative_quaternions])
        if not np.array_equal(signal, relative[:, t]):
            mismatched.append(("relative pose", t))
        for pairs, w in zip(kinds, weights, strict=True):
            if not np.array_equal(model.frame_score(raw[pairs], w), offline_scores[pairs, t]):
                mismatched.append(("score", t))
    assert mismatched == []
    assert n_frames > 5000 and n_pairs > 20  # the whole bag, not a few frames
    assert np.count_nonzero(offline) > offline.size // 2  # not a comparison of zeros


@pytest.mark.parametrize("sqrt", [True, False])
def test_the_score_step_is_the_weighted_sum_of_the_transformed_features(sqrt: bool) -> None:
    """Against numpy's transform and sum on random features of two windows."""
    rng = np.random.default_rng(4)
    features = rng.gamma(0.5, 2.0, size=(7, 36))
    scale, weights = rng.uniform(0.1, 2.0, 36), rng.normal(size=36)
    scaled = features / scale
    transformed = np.sqrt(1.0 + np.abs(scaled)) - 1.0 if sqrt else scaled
    out = np.empty(7)
    score_kernel.score_step(features.T, scale, weights, sqrt, 18, np.empty(7), out)
    np.testing.assert_allclose(out, transformed @ weights, rtol=1e-13)
    rows = np.ascontiguousarray(np.broadcast_to(features.T[:, :, None], (36, 7, 3)))
    over_time = np.empty((7, 3))
    score_kernel.score_rows(rows, scale, weights, sqrt, 18, over_time)
    np.testing.assert_array_equal(over_time, np.repeat(out[:, None], 3, axis=1))


def test_building_the_live_features_compiles_the_steps_a_frame_needs() -> None:
    """The node builds its tracker before it subscribes: after that, its first frame (of
    another scene size) and first score run machine code that exists, nothing is compiled."""
    from interaction_segmenter.phases.feature_kernel import feature_step
    from interaction_segmenter.phases.score_kernel import score_step

    live = StreamingPairFeatures(7, [0, 1, 2], [3, 4, 6], [12], 120.0)
    compiled_steps = (len(feature_step.machine().signatures), len(score_step.machine().signatures))
    assert min(compiled_steps) > 0
    rng = np.random.default_rng(1)
    raw = live.update(rng.normal(size=(7, 3)), rng.normal(size=(7, 4)), np.ones(7, dtype=bool))
    model = load_model(default_model_path())
    model.frame_score(raw[[0, 2]], model.crfs["finger_object"].state_weights)
    after = (len(feature_step.machine().signatures), len(score_step.machine().signatures))
    assert after == compiled_steps
