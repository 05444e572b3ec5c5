"""Position-only bodies (scene ``markers: point``): the features that need their orientation
carry no evidence, the rest are those of the full body, and live equals offline."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import PoseTracks, Scene
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.crf import CrfParameters
from interaction_segmenter.phases.features import (
    FEATURES_PER_WINDOW,
    batch_pair_features,
    orientation_columns,
)
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.tracker import InteractionTracker

RIGID = Scene(
    rate_hz=30.0,
    pose_topic="/mocap/{body}/pose",
    hands={"hand": ("thumb", "index")},
    objects=("cup", "box"),
)
POINT = dataclasses.replace(RIGID, point_bodies=("thumb", "index"))
WINDOW = 9  # frames
# Columns of one window: the summed source, then the relative one (phases.features).
SUM_POS, SUM_POS_SLOPE, SUM_QUAT, SUM_QUAT_SLOPE = [0], [2, 3, 4], [1], [5, 6, 7, 8]
REL_POS, REL_POS_SLOPE = [9], [11, 12, 13]


def tracks(n_frames: int = 240, seed: int = 3) -> PoseTracks:
    """Fingers on a hand that wanders and turns; the cup is carried (and turned) in the middle
    third, the box stays. Every body seen in every frame, quaternions with w > 0."""
    rng = np.random.default_rng(seed)
    times = np.arange(n_frames) / RIGID.rate_hz
    hand = np.cumsum(rng.normal(0, 0.004, (n_frames, 3)), axis=0) + np.array([0.3, 0.0, 0.2])
    turn = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.03, (n_frames, 3)), axis=0))
    bodies = RIGID.bodies
    positions = np.zeros((len(bodies), n_frames, 3))
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(bodies), n_frames, 1))
    for f in range(2):
        positions[f] = hand + turn.apply([0.02 * f, 0.01, 0.0])
        quats[f] = turn.as_quat()
    carried = slice(80, 160)
    positions[2] = [0.1, -0.1, 0.0]
    positions[2, carried] = hand[carried] + turn[carried].apply([0.0, 0.0, -0.04])
    quats[2, carried] = turn[carried].as_quat()
    positions[2, 160:] = positions[2, 159]
    quats[2, 160:] = quats[2, 159]
    positions[3] = [-0.2, 0.1, 0.0]
    quats[3] = Rotation.from_euler("z", 0.4).as_quat()
    quats *= np.where(quats[..., 3:] < 0, -1.0, 1.0)
    return PoseTracks(bodies, times, positions, quats, np.ones((len(bodies), n_frames), bool))


def features(scene: Scene, t: PoseTracks) -> np.ndarray:
    layout = PairLayout.for_scene(scene)
    return batch_pair_features(
        t.positions,
        t.quaternions,
        t.valid,
        *layout.feature_pairs,
        [WINDOW],
        scene.rate_hz,
        point=layout.point,
    )


def window_truth(signal: np.ndarray, times: np.ndarray, frame: int) -> tuple[float, np.ndarray]:
    """Total variance and |least-squares slope| per dimension (per second) of the last WINDOW
    frames up to `frame`, by numpy."""
    rows = slice(frame - WINDOW + 1, frame + 1)
    values, x = signal[rows], times[rows]
    slope = np.polyfit(x, values, 1)[0]
    return float(values.var(axis=0).sum()), np.abs(slope)


def test_the_reported_orientation_of_a_point_body_changes_no_feature() -> None:
    clean = tracks()
    noisy = dataclasses.replace(
        clean, quaternions=clean.quaternions.copy()
    )  # what a driver may send for a marker: anything
    noisy.quaternions[:2] = (
        Rotation.random(2 * clean.n_frames, random_state=5).as_quat().reshape(2, clean.n_frames, 4)
    )
    np.testing.assert_array_equal(features(POINT, noisy), features(POINT, clean))
    # ... while the same change moves the features of rigid fingers (the test can fail).
    assert not np.allclose(features(RIGID, noisy), features(RIGID, clean))


def test_a_point_finger_gives_the_position_features_of_the_full_body() -> None:
    t = tracks()
    point = features(POINT, t)
    full = features(RIGID, t)
    layout = PairLayout.for_scene(RIGID)
    cup = RIGID.bodies.index("cup")
    for pair, (a, b) in enumerate(layout.names):
        if layout.kind[pair] != 0:  # object pairs have no point body here: unchanged
            np.testing.assert_array_equal(point[pair], full[pair])
            continue
        finger, obj = RIGID.bodies.index(a), RIGID.bodies.index(b)
        # Own positions: the full body's features, untouched by the orientation.
        own = SUM_POS + SUM_POS_SLOPE
        np.testing.assert_allclose(point[pair, :, own], full[pair, :, own], atol=1e-12)
        # Orientation: only the object's own terms remain; the relative ones are zero.
        assert not point[pair][:, orientation_columns(1)].any()
        rotation = Rotation.from_quat(t.quaternions[obj])
        relative = rotation.inv().apply(t.positions[finger] - t.positions[obj])
        for frame in range(WINDOW, t.n_frames, 7):
            variance, slope = window_truth(relative, t.times, frame)
            np.testing.assert_allclose(point[pair, frame, REL_POS], variance, rtol=1e-6, atol=1e-12)
            np.testing.assert_allclose(
                point[pair, frame, REL_POS_SLOPE], slope, rtol=1e-6, atol=1e-9
            )
            quat_var, quat_slope = window_truth(t.quaternions[obj], t.times, frame)
            np.testing.assert_allclose(
                point[pair, frame, SUM_QUAT], quat_var, rtol=1e-6, atol=1e-12
            )
            np.testing.assert_allclose(
                point[pair, frame, SUM_QUAT_SLOPE], quat_slope, rtol=1e-6, atol=1e-9
            )
        if obj == cup:  # carried and turned with the hand: still in the cup's frame only
            world = t.positions[finger] - t.positions[obj]
            for frame in range(100, 160, 10):
                assert point[pair, frame, REL_POS] < 1e-9 < window_truth(world, t.times, frame)[0]


def model(seed: int = 1) -> InteractionModel:
    rng = np.random.default_rng(seed)
    crfs = {
        kind: CrfParameters(
            rng.normal(0, 1.0, FEATURES_PER_WINDOW), np.array([[3.0, -2.0], [-2.5, 3.0]])
        )
        for kind in ("finger_object", "object_object")
    }
    return InteractionModel(
        windows_s=(WINDOW / RIGID.rate_hz,),
        feature_scale=np.full(FEATURES_PER_WINDOW, 0.01),
        crfs=crfs,
        feature_transform="sqrt",
    )


def test_live_equals_offline_with_point_fingers() -> None:
    t = tracks()
    m = model()
    _, trace = analyze_tracks(t, POINT, m, exact=False)
    tracker = InteractionTracker(POINT, m)
    live = np.asarray(
        [
            tracker.update(
                t.positions[:, k], t.quaternions[:, k], t.valid[:, k], t.times[k]
            ).probabilities
            for k in range(t.n_frames)
        ]
    ).T
    np.testing.assert_allclose(live, trace.probabilities, atol=1e-9)
    _, rigid = analyze_tracks(t, RIGID, m, exact=False)
    assert not np.allclose(rigid.probabilities, trace.probabilities)  # the masking acts
