"""The bulk phase-array encoder produces exactly what rosbags' serializer produces."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.messages import (
    KIND_FINGER_OBJECT,
    KIND_HAND_OBJECT,
    KIND_OBJECT_OBJECT,
    PHASE_ARRAY_TYPE,
    PairSpec,
    PhaseArrayEncoder,
)

PAIRS = [
    PairSpec(KIND_FINGER_OBJECT, "right_index", "handle"),
    PairSpec(KIND_OBJECT_OBJECT, "long_side_1", "handle"),
    PairSpec(KIND_HAND_OBJECT, "right_hand", "short_side_1"),
    PairSpec(KIND_FINGER_OBJECT, "t", "ab"),  # odd string lengths shift the alignment
]


def reference_bytes(frame_index, stamp_s, state_stamp_s, active, probability, observed):
    store = project_typestore()
    types = store.types
    header, time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]

    def stamp(seconds: float):
        ns = round(seconds * 1e9)
        return time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    phases = [
        types["interaction_segmenter_msgs/msg/InteractionPhase"](
            header=header(stamp=stamp(state_stamp_s), frame_id=""),
            kind=pair.kind,
            a=pair.a,
            b=pair.b,
            active=bool(active[i]),
            probability=float(probability[i]),
            observed=bool(observed[i]),
        )
        for i, pair in enumerate(PAIRS)
    ]
    message = types[PHASE_ARRAY_TYPE](
        header=header(stamp=stamp(stamp_s), frame_id=""), frame_index=frame_index, phases=phases
    )
    return bytes(store.serialize_cdr(message, PHASE_ARRAY_TYPE))


@pytest.mark.parametrize("seed", range(5))
def test_encoder_matches_rosbags_serializer(seed: int) -> None:
    rng = np.random.default_rng(seed)
    encoder = PhaseArrayEncoder(PAIRS)
    n = len(PAIRS)
    for _ in range(10):
        frame_index = int(rng.integers(0, 2**40))
        stamp_s = float(rng.uniform(0, 2e9))
        state_s = stamp_s - float(rng.uniform(0, 1))
        active = rng.random(n) < 0.5
        probability = rng.random(n)
        observed = rng.random(n) < 0.5
        got = encoder.encode(frame_index, stamp_s, active, probability, observed, state_s)
        assert got == reference_bytes(frame_index, stamp_s, state_s, active, probability, observed)


def test_bulk_rows_equal_single_frames_and_decode() -> None:
    rng = np.random.default_rng(7)
    encoder = PhaseArrayEncoder(PAIRS)
    frames, n = 6, len(PAIRS)
    indices = np.arange(100, 100 + frames)
    stamps = 1000.0 + indices / 120.0
    active, probability, observed = (
        rng.random((frames, n)) < 0.5,
        rng.random((frames, n)),
        rng.random((frames, n)) < 0.9,
    )
    rows = encoder.encode_many(indices, stamps, active, probability, observed)
    store = project_typestore()
    for f in range(frames):
        single = encoder.encode(
            int(indices[f]), float(stamps[f]), active[f], probability[f], observed[f]
        )
        assert bytes(rows[f]) == single
        decoded = store.deserialize_cdr(single, PHASE_ARRAY_TYPE)
        assert decoded.frame_index == indices[f]
        assert [p.a for p in decoded.phases] == [p.a for p in PAIRS]
        np.testing.assert_array_equal([p.probability for p in decoded.phases], probability[f])
        np.testing.assert_array_equal([p.active for p in decoded.phases], active[f])


def test_shape_mismatch_is_a_clear_error() -> None:
    encoder = PhaseArrayEncoder(PAIRS)
    with pytest.raises(ValueError, match="probability shape"):
        encoder.encode_many(
            np.array([0]),
            np.array([0.0]),
            np.zeros((1, 4), bool),
            np.zeros((1, 3)),
            np.zeros((1, 4), bool),
        )


def test_an_empty_pair_list_encodes_like_rosbags() -> None:
    """A scene without pairs of a kind (no objects, no hands) still gets its messages."""
    store = project_typestore()
    types = store.types
    header, time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    message = types[PHASE_ARRAY_TYPE](
        header=header(stamp=time(sec=12, nanosec=500_000_000), frame_id=""),
        frame_index=3,
        phases=[],
    )
    expected = bytes(store.serialize_cdr(message, PHASE_ARRAY_TYPE))
    rows = PhaseArrayEncoder([]).encode_many(
        np.array([3]),
        np.array([12.5]),
        np.zeros((1, 0), bool),
        np.zeros((1, 0)),
        np.zeros((1, 0), bool),
    )
    assert bytes(rows[0]) == expected


def test_hand_pairs_are_observed_when_one_of_their_finger_pairs_is() -> None:
    """Against the definition, hand by hand, for hands of different finger counts."""
    from interaction_segmenter.common.types import Scene
    from interaction_segmenter.phases.layout import PairLayout
    from interaction_segmenter.phases.messages import hand_pairs_observed

    scene = Scene(
        rate_hz=100.0,
        pose_topic="/{body}",
        hands={"left": ("l1", "l2"), "right": ("r1", "r2", "r3"), "one": ("o1",)},
        objects=("cup", "box", "lid"),
    )
    layout = PairLayout.for_scene(scene)
    pair_of = {name: p for p, name in enumerate(layout.names)}
    observed = np.random.default_rng(3).random((len(layout.names), 40)) < 0.3
    got = hand_pairs_observed(layout, observed)
    for h, (hand, obj) in enumerate(layout.hand_pairs):
        fingers = [pair_of[finger, obj] for finger in scene.hands[hand]]
        np.testing.assert_array_equal(got[h], observed[fingers].any(axis=0))
    assert got.any() and not got.all()
