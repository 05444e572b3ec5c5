"""Features against closed forms, and the streaming extractor against the batch one."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.actions.features import (
    FeatureStream,
    compute_features,
    concatenate,
    feature_names,
    resample_positions,
)


def test_names_for_any_number_of_objects() -> None:
    names = feature_names(["a", "b"])
    assert len(names) == 9 + 2  # the paper's f0-f8 and a hand-object distance per object
    assert names[-3:] == ("distance_hand_a", "distance_hand_b", "frame_index")
    assert len(feature_names(["a", "b", "c"])) == 3 + 3 + 3 + 3 + 3 + 1


def test_resampling_interpolates_short_gaps_and_flags_long_ones() -> None:
    stamps = np.array([0.0, 0.1, 0.2, 0.8, 0.9])
    positions = np.stack([stamps * 2, stamps * 0, stamps * 0 + 1], axis=1)
    times = np.array([-0.05, 0.05, 0.1, 0.5, 0.85, 1.0])
    out, valid = resample_positions(stamps, positions, times, max_gap=0.2)
    np.testing.assert_array_equal(valid, [False, True, True, False, True, False])
    np.testing.assert_allclose(out[valid, 0], 2 * times[valid])


def test_constant_velocity_gives_closed_form_features() -> None:
    glove = np.arange(40) / 30.0
    joints = np.outer(1.0 + 0.5 * glove, np.ones(4))  # f0 = 4 + 2 t, f1 = 2
    stamps = np.arange(0, 1.4, 1 / 120)
    hand = np.outer(stamps, [0.3, 0.0, 0.0])
    cup = np.outer(stamps, [0.1, 0.2, 0.0])
    box = np.zeros((len(stamps), 3))
    f = compute_features(glove, joints, [stamps] * 3, [hand, cup, box], ["cup", "box"])
    rows = slice(1, None)
    np.testing.assert_allclose(f.values[rows, 0], 4 + 2 * glove[rows])
    np.testing.assert_allclose(f.values[rows, 1], 2.0, rtol=1e-9)
    np.testing.assert_allclose(f.values[rows, 2], 0.3, rtol=1e-9)  # |v_hand|
    np.testing.assert_allclose(f.values[rows, 3], np.hypot(0.1, 0.2), rtol=1e-9)
    np.testing.assert_allclose(f.values[rows, 4], 0.0, atol=1e-12)
    np.testing.assert_allclose(f.values[rows, 5], 0.03, rtol=1e-9)  # v_hand . v_cup
    np.testing.assert_allclose(f.values[rows, 7], 0.0, atol=1e-12)  # v_cup . v_box
    t = glove  # |p_hand - p_cup| = t |(0.2, -0.2, 0)|, |p_hand - p_box| = 0.3 t
    np.testing.assert_allclose(f.values[:, 8], t * np.hypot(0.2, 0.2), atol=1e-12)
    np.testing.assert_allclose(f.values[:, 9], 0.3 * t, atol=1e-12)
    np.testing.assert_array_equal(f.values[:, 10], np.arange(40))
    assert not f.evidence[0, 1:8].any() and f.evidence[1:].all() and f.evidence[0, 8:].all()


def test_stream_equals_batch() -> None:
    rng = np.random.default_rng(0)
    glove = np.sort(np.arange(200) / 30.0 + rng.normal(0, 0.002, 200))
    joints = rng.normal(size=(200, 5)).cumsum(axis=0)
    bodies = []
    for rate in (120, 100, 90):
        stamps = np.sort(rng.uniform(0, glove[-1] + 0.1, int(rate * glove[-1])))
        keep = ~((stamps > 2.0) & (stamps < 2.6))  # a long occlusion
        stamps = stamps[keep]
        bodies.append((stamps, rng.normal(size=(len(stamps), 3)).cumsum(axis=0) * 0.01))
    batch = compute_features(
        glove, joints, [b[0] for b in bodies], [b[1] for b in bodies], ["a", "b"]
    )
    assert not batch.evidence[:, 3].all()  # the occlusion is flagged
    stream = FeatureStream(["a", "b"])
    events = [(t, "glove", i) for i, t in enumerate(glove)]
    events += [(t, body, i) for body, (s, _) in enumerate(bodies) for i, t in enumerate(s)]
    events.sort(key=lambda e: e[0])
    blocks = []
    for stamp, source, index in events:
        if source == "glove":
            stream.push_glove(stamp, joints[index])
            blocks.append(stream.pop_ready())
        else:
            stream.push_pose(int(source), stamp, bodies[int(source)][1][index])
    blocks.append(stream.flush())
    live = concatenate([b for b in blocks if b.n_frames])
    np.testing.assert_array_equal(live.times, batch.times)
    np.testing.assert_array_equal(live.evidence, batch.evidence)
    np.testing.assert_allclose(live.values, batch.values, rtol=0, atol=1e-12)


def test_stream_drops_bad_glove_messages_and_counts_them() -> None:
    stream = FeatureStream(["a"], max_gap=0.1)
    stream.push_glove(0.0, np.ones(4))
    stream.push_glove(0.0, np.ones(4))  # same stamp
    stream.push_glove(0.1, np.array([1.0, np.nan, 1.0, 1.0]))
    stream.push_glove(0.2, np.ones(4))
    stream.push_glove(np.inf, np.ones(4))  # a non-finite stamp
    assert stream.dropped == 3
    assert stream.flush().n_frames == 2
    # Widths are the layout gate's (`GloveInput`, test_glove_input.py), not the first message's.


def _glove_like(seed: int) -> tuple[object, object]:
    from support.glove_features import labelled

    return labelled(seed, "person_b")


def test_per_sequence_units_make_glove_gain_offset_and_speed_irrelevant() -> None:
    """Another glove (joint sum g x + o) and a faster person (speeds x k, dot products x k^2)
    give the same proximities, hence the same interactions: checked on every frame pair."""
    from dataclasses import replace

    from interaction_segmenter.actions import clm

    features, labels = _glove_like(31)
    model = clm.train([(features, labels)], clm.ClmSettings(prototypes=40))
    assert model.scaling.per_sequence
    changed = features.values.copy()
    changed[:, 0] = 0.7 * changed[:, 0] + 2.5  # gain and offset of the joint-angle sum
    changed[:, 1] *= 0.7
    changed[:, 2:5] *= 1.6  # speeds of hand, cup, box
    changed[:, 5:8] *= 1.6**2  # dot products of two velocities
    changed[:, -1] += 1000  # the frame index: another start (distances 8, 9: metres, unchanged)
    other = replace(features, values=changed)
    lateral = model.lateral()
    a = lateral.matrix(clm.scaled_features(model, features), features.evidence)
    b = lateral.matrix(clm.scaled_features(model, other), other.evidence)
    np.testing.assert_array_equal(a, b)
    # Without per-sequence units the same change does alter the interactions.
    plain = replace(model, scaling=replace(model.scaling, per_sequence=False))
    c = plain.lateral().matrix(clm.scaled_features(plain, other), other.evidence)
    d = plain.lateral().matrix(clm.scaled_features(plain, features), features.evidence)
    assert np.mean(c != d) > 0.05
