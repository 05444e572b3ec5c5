"""Windowed pair features: brute force on small cases, batch == streaming."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.core.features import (
    FEATURES_PER_WINDOW,
    StreamingPairFeatures,
    batch_pair_features,
    feature_names,
    forward_window_features,
    sign_continuous,
    window_samples,
)

RATE = 50.0


def random_motion(n_bodies: int, n_frames: int, seed: int, drop: float = 0.1):
    rng = np.random.default_rng(seed)
    positions = np.cumsum(rng.normal(0, 0.01, (n_bodies, n_frames, 3)), axis=1) + 1.5
    rotvecs = np.cumsum(rng.normal(0, 0.05, (n_bodies, n_frames, 3)), axis=1)
    quats = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_quat().reshape(n_bodies, n_frames, 4)
    quats *= np.where(rng.random((n_bodies, n_frames, 1)) < 0.4, -1.0, 1.0)  # either sign
    valid = rng.random((n_bodies, n_frames)) > drop
    positions[~valid] = 0.0  # readers put zeros at missing samples
    quats[~valid] = 0.0
    return positions, quats, valid


def brute_force(positions, quats, valid, a, b, t, window):
    """Features of one pair at one frame straight from the definition."""
    lo = max(0, t - window + 1)
    if not (valid[a, t] and valid[b, t]):
        return np.zeros(FEATURES_PER_WINDOW)

    def aligned(q, mask):
        # Sign continuity over the whole history, then the window.
        out = q.copy()
        last = None
        for k in range(len(q)):
            if not mask[k]:
                continue
            if last is not None and out[k] @ last < 0:
                out[k] = -out[k]
            last = out[k]
        return out

    def stats(signal, mask):
        frames = np.flatnonzero(mask[lo : t + 1]) + lo
        values = signal[frames]
        var = values.var(axis=0) if len(frames) else np.zeros(signal.shape[1])
        if len(frames) >= 2:
            slope = np.polyfit(frames / RATE, values, 1)[0]
        else:
            slope = np.zeros(signal.shape[1])
        return var, slope

    qa = aligned(quats[a], valid[a])
    qb = aligned(quats[b], valid[b])
    both = valid[a] & valid[b]
    rel_pos = np.zeros((len(both), 3))
    rel_q = np.zeros((len(both), 4))
    for k in np.flatnonzero(both):
        ra = Rotation.from_quat(qa[k])
        rel_pos[k] = ra.inv().apply(positions[b, k] - positions[a, k])
        rel_q[k] = (ra.inv() * Rotation.from_quat(qb[k])).as_quat()
    rel_q = aligned(rel_q, both)
    var_a, slope_a = stats(np.hstack([positions[a], qa]), valid[a])
    var_b, slope_b = stats(np.hstack([positions[b], qb]), valid[b])
    var_r, slope_r = stats(np.hstack([rel_pos, rel_q]), both)
    summed_var, summed_slope = var_a + var_b, np.abs(slope_a) + np.abs(slope_b)
    return np.concatenate(
        [
            [summed_var[:3].sum(), summed_var[3:].sum()],
            summed_slope,
            [var_r[:3].sum(), var_r[3:].sum()],
            np.abs(slope_r),
        ]
    )


def test_batch_matches_brute_force() -> None:
    positions, quats, valid = random_motion(3, 60, seed=1, drop=0.2)
    pair_a, pair_b = [0, 1], [1, 2]
    window = 7
    features = batch_pair_features(positions, quats, valid, pair_a, pair_b, [window], RATE)
    assert features.shape == (2, 60, 18)
    for p, (a, b) in enumerate(zip(pair_a, pair_b, strict=True)):
        for t in range(60):
            expected = brute_force(positions, quats, valid, a, b, t, window)
            np.testing.assert_allclose(features[p, t], expected, rtol=1e-7, atol=1e-10)


def test_streaming_equals_batch_to_1e9() -> None:
    positions, quats, valid = random_motion(5, 900, seed=2)
    pair_a, pair_b = [0, 0, 1, 2, 3], [1, 2, 3, 3, 4]
    windows = [6, 25]
    batch = batch_pair_features(positions, quats, valid, pair_a, pair_b, windows, RATE)
    # A short refresh period exercises the periodic exact recomputation too.
    stream = StreamingPairFeatures(5, pair_a, pair_b, windows, RATE, refresh_every=97)
    streamed = np.stack(
        [stream.update(positions[:, t], quats[:, t], valid[:, t]) for t in range(900)], axis=1
    )
    assert np.max(np.abs(batch - streamed)) < 1e-9
    assert np.max(np.abs(batch)) > 0.1  # not a comparison of zeros


def test_missing_sample_gives_zero_features_for_that_frame() -> None:
    positions, quats, valid = random_motion(2, 40, seed=3, drop=0.0)
    valid[1, 20] = False
    features = batch_pair_features(positions, quats, valid, [0], [1], [5], RATE)
    assert np.all(features[0, 20] == 0.0)
    assert np.all(np.any(features[0, 21:25] != 0.0, axis=-1))


def test_quaternion_sign_does_not_change_features() -> None:
    positions, quats, valid = random_motion(2, 80, seed=4, drop=0.0)
    flipped = quats * np.where(np.arange(80) % 3 == 0, -1.0, 1.0)[None, :, None]
    one = batch_pair_features(positions, quats, valid, [0], [1], [9], RATE)
    two = batch_pair_features(positions, flipped, valid, [0], [1], [9], RATE)
    np.testing.assert_allclose(one, two, atol=1e-12)


def test_rigidly_attached_pair_has_zero_relative_motion() -> None:
    rng = np.random.default_rng(5)
    n = 100
    rot = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0))
    pos_a = np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0)
    offset_rot = Rotation.from_euler("xyz", [0.2, -0.4, 1.0])
    pos_b = pos_a + rot.apply([0.05, 0.02, -0.01])
    positions = np.stack([pos_a, pos_b])
    quats = np.stack([rot.as_quat(), (rot * offset_rot).as_quat()])
    features = batch_pair_features(positions, quats, np.ones((2, n), bool), [0], [1], [10], RATE)
    relative = features[0, 10:, 9:]
    summed = features[0, 10:, :9]
    assert np.max(np.abs(relative)) < 1e-10
    assert np.min(summed[:, 0]) > 0  # but the pair moves


def test_slope_is_direction_free_and_per_second() -> None:
    n = 30
    positions = np.zeros((2, n, 3))
    positions[1, :, 0] = -0.5 * np.arange(n) / RATE  # 0.5 m/s along -x
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (2, n, 1))
    features = batch_pair_features(positions, quats, np.ones((2, n), bool), [0], [1], [8], RATE)
    np.testing.assert_allclose(features[0, 10, 2], 0.5)  # summed |slope_px|
    np.testing.assert_allclose(features[0, 10, 11], 0.5)  # relative |slope_px|


def test_forward_window_matches_brute_force() -> None:
    positions, quats, valid = random_motion(2, 40, seed=6, drop=0.1)
    forward = forward_window_features(positions, quats, valid, [0], [1], RATE)
    n = 40
    for t in range(0, n, 7):
        if not (valid[0, t] and valid[1, t]):
            assert np.all(forward[0, t] == 0)
            continue
        # The forward window [t, end] is the causal window of the time-reversed recording.
        rev = (positions[:, ::-1], quats[:, ::-1], valid[:, ::-1])
        expected = brute_force(*rev, 0, 1, n - 1 - t, n)
        np.testing.assert_allclose(forward[0, t], expected, rtol=1e-7, atol=1e-10)


def test_sign_continuous_flips_only_what_is_needed() -> None:
    q = np.array([[0, 0, 0, 1.0], [0, 0, 0, -1.0], [0, 0, 0.1, -0.99], [0, 0, 0, 0]])
    valid = np.array([True, True, True, False])
    out = sign_continuous(q, valid)
    assert out[1, 3] > 0 and out[2, 3] > 0


def test_window_samples_and_names() -> None:
    assert window_samples((0.1, 0.5), 120.0) == (12, 60)
    assert window_samples((0.1,), 60.0) == (6,)
    assert len(feature_names((0.1, 0.5))) == 36
    with pytest.raises(ValueError, match="positive"):
        window_samples((0.1,), 0.0)
