"""Windowed pair features: brute force on small cases, scipy, streaming == batch bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.phases import feature_kernel, features
from interaction_segmenter.phases.features import (
    FEATURES_PER_WINDOW,
    batch_pair_features,
    feature_names,
    pair_feature_rows,
    relative_pose,
    window_samples,
)
from interaction_segmenter.phases.streaming_features import StreamingPairFeatures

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

    history = slice(0, t + 1)  # sign continuity needs the past, nothing after t matters
    qa = aligned(quats[a, history], valid[a, history])
    qb = aligned(quats[b, history], valid[b, history])
    both = valid[a, history] & valid[b, history]
    rel_pos = np.zeros((len(both), 3))
    rel_q = np.zeros((len(both), 4))
    seen = np.flatnonzero(both)
    ra_inv = Rotation.from_quat(qa[seen]).inv()
    rel_pos[seen] = ra_inv.apply(positions[b, seen] - positions[a, seen])
    rel_q[seen] = (ra_inv * Rotation.from_quat(qb[seen])).as_quat()
    rel_q = aligned(rel_q, both)
    var_a, slope_a = stats(np.hstack([positions[a, history], qa]), valid[a, history])
    var_b, slope_b = stats(np.hstack([positions[b, history], qb]), valid[b, history])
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


def test_streaming_equals_batch_bit_for_bit() -> None:
    positions, quats, valid = random_motion(5, 900, seed=2)
    pair_a, pair_b = [0, 0, 1, 2, 3], [1, 2, 3, 3, 4]
    windows = [6, 25]
    batch = batch_pair_features(positions, quats, valid, pair_a, pair_b, windows, RATE)
    # A short refresh period exercises the periodic exact recomputation too.
    stream = StreamingPairFeatures(5, pair_a, pair_b, windows, RATE, refresh_every=97)
    streamed = np.stack(
        [stream.update(positions[:, t], quats[:, t], valid[:, t]) for t in range(900)], axis=1
    )
    # refresh 97 against the batch's 4096: the recount changes only rounding
    assert np.max(np.abs(batch - streamed)) < 1e-9
    same = StreamingPairFeatures(5, pair_a, pair_b, windows, RATE)
    again = np.stack(
        [same.update(positions[:, t], quats[:, t], valid[:, t]) for t in range(900)], axis=1
    )
    np.testing.assert_array_equal(again, batch)  # one kernel: the same bits
    assert np.max(np.abs(batch)) > 0.1  # not a comparison of zeros


@pytest.mark.parametrize("pair_block", [1, 3])
def test_batch_matches_brute_force_on_sampled_frames_of_a_long_recording(
    pair_block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Several chunks of frames (4096 each; what a frame needs from earlier chunks carried
    over), windows shorter and longer than a chunk, blocks of one pair or of several (the
    remainder block shorter), quaternions not of unit norm: sampled (pair, frame) points
    against the definition."""
    monkeypatch.setattr(features, "_PAIR_BLOCK", pair_block)
    chunk = features._CHUNK
    positions, quats, valid = random_motion(6, 9000, seed=7, drop=0.15)
    quats[valid] *= np.random.default_rng(8).uniform(0.98, 1.02, (valid.sum(), 1))  # not unit
    pair_a, pair_b = [0, 0, 1, 2, 3, 4, 5], [1, 2, 3, 3, 4, 5, 0]
    windows = [2, 37, 5000]
    batch = batch_pair_features(positions, quats, valid, pair_a, pair_b, windows, RATE)
    rng = np.random.default_rng(10)
    # chunk edges and the first frames, plus random points
    edges = [chunk - 1, chunk, chunk + 1, 2 * chunk - 1, 2 * chunk]
    frames = [0, 1, 36, *edges, 8999, *rng.integers(0, 9000, 6)]
    checked = 0
    for t in frames:
        p = int(rng.integers(len(pair_a)))
        a, b = pair_a[p], pair_b[p]
        for w, window in enumerate(windows):
            expected = brute_force(positions, quats, valid, a, b, int(t), window)
            got = batch[p, t, w * FEATURES_PER_WINDOW : (w + 1) * FEATURES_PER_WINDOW]
            np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-10)
            checked += bool(np.any(expected != 0))
    assert checked > 20  # mostly frames with both bodies seen, not a comparison of zeros


def test_kept_relative_signals_equal_scipy_up_to_sign_and_are_sign_continuous() -> None:
    positions, quats, valid = random_motion(3, 700, seed=11, drop=0.1)
    pair_a, pair_b = np.array([0, 1]), np.array([1, 2])
    relative = np.full((2, 700, 7), np.nan)
    rows = list(
        pair_feature_rows(
            positions, quats, valid, pair_a, pair_b, [5], RATE, relative, np.array([1, 0])
        )
    )
    assert {r.frames.start for r in rows} == set(range(0, 700, features._CHUNK))
    for p, (a, b) in enumerate(zip(pair_a, pair_b, strict=True)):
        frames = np.flatnonzero(valid[a] & valid[b])
        kept = relative[1 - p, frames]
        rot_a = Rotation.from_quat(quats[a, frames])
        expected_pos = rot_a.inv().apply(positions[b, frames] - positions[a, frames])
        expected_quat = (rot_a.inv() * Rotation.from_quat(quats[b, frames])).as_quat()
        np.testing.assert_allclose(kept[:, :3], expected_pos, atol=1e-14)
        dots = np.sum(kept[:, 3:] * expected_quat, axis=1)
        np.testing.assert_allclose(np.abs(dots), 1.0, atol=1e-12)  # the same rotation
        assert np.all(np.sum(kept[1:, 3:] * kept[:-1, 3:], axis=1) >= 0)  # no sign jumps
        assert np.any(dots < 0) and np.any(dots > 0)  # (the inputs had both signs)


def test_relative_pose_equals_scipy() -> None:
    rng = np.random.default_rng(9)
    quat_a, quat_b = rng.normal(size=(2, 5000, 4))  # any norm, either sign
    pos_a, pos_b = rng.normal(size=(2, 5000, 3))
    rel_pos, rel_quat = relative_pose(pos_a, quat_a, pos_b, quat_b)
    rot_a_inv = Rotation.from_quat(quat_a).inv()
    np.testing.assert_allclose(rel_pos, rot_a_inv.apply(pos_b - pos_a), rtol=0, atol=1e-15)
    expected = (rot_a_inv * Rotation.from_quat(quat_b)).as_quat()
    np.testing.assert_allclose(rel_quat, expected, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="zero norm"):
        relative_pose(pos_a[:2], np.zeros((2, 4)), pos_b[:2], quat_b[:2])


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


def test_sign_step_flips_only_what_is_needed_and_carries_the_sign() -> None:
    """Against the rule itself: each valid sample has a non-negative dot product with the
    previous valid output; a missing sample in between changes nothing."""
    rng = np.random.default_rng(12)
    raw = rng.normal(size=(300, 4))
    raw[50] = -raw[49]  # the rotation of the sample before, its sign flipped
    valid = rng.random(300) > 0.3
    last, sign, seen = np.zeros((1, 4)), np.ones(1), np.zeros(1, dtype=bool)
    out = np.empty((300, 4))
    for t in range(300):
        signal = np.zeros((1, 7))
        signal[0, 3:] = raw[t]
        feature_kernel._sign_step(signal, valid[t : t + 1], last, sign, seen, 0, 1)
        out[t] = signal[0, 3:]
    previous = None
    for t in np.flatnonzero(valid):
        expected = raw[t] if previous is None or raw[t] @ previous >= 0 else -raw[t]
        np.testing.assert_array_equal(out[t], expected)
        previous = expected


def test_window_samples_and_names() -> None:
    assert window_samples((0.1, 0.5), 120.0) == (12, 60)
    assert window_samples((0.1,), 60.0) == (6,)
    assert len(feature_names((0.1, 0.5))) == 36
    with pytest.raises(ValueError, match="positive"):
        window_samples((0.1,), 0.0)
