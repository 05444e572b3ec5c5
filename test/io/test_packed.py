"""Packed messages behave as the list of their bytes, and the bulk decoders give the same for
both; the truth is the plain list (and, behind it, rosbags' serializer that made the bytes)."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.io.cdr import (
    POSE_STAMPED_DOUBLES,
    decode_plain_poses,
    decode_stamped_doubles,
)
from interaction_segmenter.io.packed import PackedMessages
from interaction_segmenter.io.typestore import project_typestore


def pose_stamped(rng: np.random.Generator, frame_id: str) -> bytes:
    store = project_typestore()
    types = store.types
    message = types["geometry_msgs/msg/PoseStamped"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](
                sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))
            ),
            frame_id=frame_id,
        ),
        pose=types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](*rng.normal(size=3)),
            orientation=types["geometry_msgs/msg/Quaternion"](*rng.normal(size=4)),
        ),
    )
    return bytes(store.serialize_cdr(message, "geometry_msgs/msg/PoseStamped"))


def messages_and_packed(seed: int) -> tuple[list[bytes], PackedMessages]:
    """PoseStamped in several frames (several lengths), garbage, plain Pose-sized blobs, in
    three chunk buffers at random places and in a shuffled order."""
    rng = np.random.default_rng(seed)
    messages = [
        pose_stamped(rng, rng.choice(["world", "map", "w", "mocap_frame"])) for _ in range(60)
    ]
    messages += [
        bytes(rng.integers(0, 256, int(n), dtype=np.uint8)) for n in rng.integers(0, 90, 15)
    ]
    messages += [b"\x00\x01\x00\x00" + rng.normal(size=7).tobytes() for _ in range(5)]
    order = rng.permutation(len(messages))
    messages = [messages[i] for i in order]
    chunks: list[bytearray] = [bytearray(), bytearray(), bytearray()]
    chunk, start = [], []
    for m in messages:
        c = int(rng.integers(3))
        chunks[c] += bytes(rng.integers(0, 256, int(rng.integers(0, 9)), dtype=np.uint8))
        chunk.append(c)
        start.append(len(chunks[c]))
        chunks[c] += m
    packed = PackedMessages(
        [np.frombuffer(bytes(c), dtype=np.uint8) for c in chunks],
        np.array(chunk),
        np.array(start),
        np.array([len(m) for m in messages]),
    )
    return messages, packed


def test_packed_messages_are_a_sequence_of_their_bytes() -> None:
    messages, packed = messages_and_packed(0)
    assert len(packed) == len(messages)
    assert list(packed) == messages
    assert packed[-1] == messages[-1] and packed[3] == messages[3]
    assert list(packed[5:20:3]) == messages[5:20:3]
    with pytest.raises(IndexError):
        packed[len(messages)]
    both = PackedMessages.concatenate([packed, packed])
    assert list(both) == messages + messages


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bulk_decoders_give_the_same_for_packed_and_listed_messages(seed: int) -> None:
    messages, packed = messages_and_packed(seed)
    for frame_id in (None, "world", "mocap_frame"):
        want = decode_stamped_doubles(messages, POSE_STAMPED_DOUBLES, frame_id)
        got = decode_stamped_doubles(packed, POSE_STAMPED_DOUBLES, frame_id)
        assert want.decoded.sum() >= 60  # the PoseStamped ones, at least
        for field in ("sec", "nanosec", "values", "decoded", "frame_matches"):
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field), field)
    want_values, want_ok = decode_plain_poses(messages)
    got_values, got_ok = decode_plain_poses(packed)
    assert want_ok.sum() >= 5
    np.testing.assert_array_equal(got_ok, want_ok)
    np.testing.assert_array_equal(got_values, want_values)
