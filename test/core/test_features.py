"""Windowed pair features: brute force on small cases, batch == streaming."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.core import features
from interaction_segmenter.core.features import (
    FEATURES_PER_WINDOW,
    StreamingPairFeatures,
    batch_pair_features,
    feature_names,
    forward_window_features,
    pair_signals,
    relative_pose,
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


def previous_batch_features(positions, quats, valid, pair_a, pair_b, windows, rate, chunk=4096):
    """The batch implementation before it was blocked: scipy rotations, whole-array sums."""
    a, b = np.asarray(pair_a), np.asarray(pair_b)
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    body_quat = sign_continuous(np.where(valid[..., None], quats, identity), valid)
    body_signal = np.concatenate([positions, body_quat], axis=-1)
    pair_valid = valid[a] & valid[b]
    n_pairs, n_frames = pair_valid.shape
    rot_a_inv = Rotation.from_quat(body_quat[a].reshape(-1, 4)).inv()
    rel_pos = rot_a_inv.apply((positions[b] - positions[a]).reshape(-1, 3))
    rel_quat = (rot_a_inv * Rotation.from_quat(body_quat[b].reshape(-1, 4))).as_quat()
    rel_quat = sign_continuous(rel_quat.reshape(n_pairs, n_frames, 4), pair_valid)
    rel_signal = np.concatenate([rel_pos.reshape(n_pairs, n_frames, 3), rel_quat], axis=-1)

    def window_sums(series, lead, window):
        padded = np.concatenate(
            [np.zeros((series.shape[0], 1, *series.shape[2:])), np.cumsum(series, axis=1)], 1
        )
        hi = np.arange(lead, series.shape[1]) + 1
        return padded[:, hi] - padded[:, np.maximum(hi - window, 0)]

    def stats(values, valid, window):
        variance, slope = np.zeros(values.shape), np.zeros(values.shape)
        for start in range(0, n_frames, chunk):
            stop = min(start + chunk, n_frames)
            lead = min(window - 1, start)
            m = valid[:, start - lead : stop].astype(float)
            x = values[:, start - lead : stop]
            ref = (x * m[..., None]).sum(axis=1) / np.maximum(m.sum(axis=1), 1.0)[:, None]
            z = (x - ref[:, None, :]) * m[..., None]
            k = np.arange(m.shape[1], dtype=float)
            n = window_sums(m, lead, window)
            s_k, s_k2 = window_sums(m * k, lead, window), window_sums(m * k * k, lead, window)
            s_z, s_z2 = window_sums(z, lead, window), window_sums(z * z, lead, window)
            s_kz = window_sums(z * k[None, :, None], lead, window)
            end = np.arange(lead, m.shape[1], dtype=float)[None, :]
            s_t, s_t2 = s_k - end * n, s_k2 - 2.0 * end * s_k + end * end * n
            s_tz = s_kz - end[..., None] * s_z
            nn = n[..., None]
            mean = s_z / np.maximum(nn, 1.0)
            var = np.where(nn > 0, np.maximum(s_z2 / np.maximum(nn, 1.0) - mean**2, 0.0), 0.0)
            den = (n * s_t2 - s_t * s_t)[..., None]
            num = nn * s_tz - s_t[..., None] * s_z
            ok = den > 0.5
            variance[:, start:stop] = var
            slope[:, start:stop] = np.where(ok, num / np.where(ok, den, 1.0), 0.0) * rate
        return variance, slope

    blocks = []
    for window in windows:
        body_var, body_slope = stats(body_signal, valid, window)
        rel_var, rel_slope = stats(rel_signal, pair_valid, window)
        parts = []
        for var, slope in (
            (body_var[a] + body_var[b], np.abs(body_slope[a]) + np.abs(body_slope[b])),
            (rel_var, np.abs(rel_slope)),
        ):
            parts += [var[..., :3].sum(-1, keepdims=True), var[..., 3:].sum(-1, keepdims=True)]
            parts.append(slope)
        blocks.append(np.where(pair_valid[..., None], np.concatenate(parts, axis=-1), 0.0))
    return np.concatenate(blocks, axis=-1), rel_signal


@pytest.mark.parametrize("block_bytes", [1, 1 << 20])
def test_batch_equals_the_previous_implementation(
    block_bytes: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Several cumulative-sum chunks, windows shorter and longer than a chunk, and blocks of
    # one stream or of several (the remainder block shorter).
    monkeypatch.setattr(features, "_BLOCK_BYTES", block_bytes)
    positions, quats, valid = random_motion(6, 9000, seed=7, drop=0.15)
    quats[valid] *= np.random.default_rng(8).uniform(0.98, 1.02, (valid.sum(), 1))  # not unit
    pair_a, pair_b = [0, 0, 1, 2, 3, 4, 5], [1, 2, 3, 3, 4, 5, 0]
    windows = [2, 37, 5000]
    batch = batch_pair_features(positions, quats, valid, pair_a, pair_b, windows, RATE)
    expected, expected_rel = previous_batch_features(
        positions, quats, valid, pair_a, pair_b, windows, RATE
    )
    np.testing.assert_allclose(batch, expected, rtol=1e-12, atol=1e-15)
    _, rel_signal, _ = pair_signals(positions, quats, valid, np.asarray(pair_a), np.asarray(pair_b))
    np.testing.assert_allclose(rel_signal, expected_rel, rtol=0, atol=1e-15)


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
