"""Bulk decoding of fixed-layout stamped CDR messages with numpy.

``geometry_msgs/msg/PoseStamped`` and ``geometry_msgs/msg/WrenchStamped`` are a
``std_msgs/Header`` followed by a fixed number of float64 (7 and 6). Deserialising them one by
one with rosbags costs several microseconds per message; a 16-body, 2-minute, 120 Hz recording
has 230 000 of them. Their layout is simple enough to decode all at once (why this is
hand-written: rosbags has no vectorised decoder).

Layout (XCDR1 / plain CDR as ROS 2 writes it; offsets in bytes from the message start; CDR
alignment counts from the end of the 4-byte encapsulation header)::

    0   encapsulation: 00 01 = CDR little endian, options 00 00
    4   header.stamp.sec      int32
    8   header.stamp.nanosec  uint32
    12  header.frame_id       uint32 length L (including the trailing NUL), then L bytes
    4 + align8(12 + L)        n float64 (position x y z, orientation x y z w / force, torque)

so a well-formed message is exactly ``4 + align8(12 + L) + 8 n`` bytes and the doubles are its
last ``8 n`` bytes. ``geometry_msgs/msg/TransformStamped`` has a second string between the two
(``child_frame_id``, its uint32 length at ``4 + align4(12 + L)``, then M bytes), and its 7 doubles
(translation xyz, rotation xyzw) start at ``4 + align8(align4(12 + L) + 4 + M)``.

`frame_id` varies in length between messages: messages are grouped by total
length and each group is decoded as one 2-D byte array. A message that is not little-endian
CDR or whose size disagrees with its string length is reported as not decoded; the caller
decodes it with rosbags instead (or counts it as undecodable), so correctness never rests on
this fast path alone.

API
---
``decode_stamped_doubles(messages, n_doubles) -> StampedDoubles``
``decode_stamped_doubles(messages, 7, child_frame=True)``: TransformStamped
``decode_pose_stamped(message) -> DecodedPose | None`` (one message, for the live node)
``decode_transform_stamped(message) -> DecodedPose | None`` (likewise)
``decode_plain_poses(messages) -> (values, decoded)``: header-less ``geometry_msgs/msg/Pose``
(encapsulation, then the 7 doubles at offset 4: exactly 60 bytes)
``decode_plain_pose(message) -> 7 floats | None`` (one, for the live nodes)
``STAMPED_POSE_DECODERS[pose_type]``: the one-message decoder of a scene's stamped pose type
``pose_values(message) -> 7 floats``: the same from a deserialised message object (the
fallback of every decoder here: rosbags and rclpy messages share the field names)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from struct import Struct
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.io.packed import message_lengths, message_rows

POSE_STAMPED_DOUBLES = 7  # position xyz, orientation xyzw
WRENCH_STAMPED_DOUBLES = 6  # force xyz, torque xyz
_CDR_LITTLE_ENDIAN = (0x00, 0x01)
_HEADER_END = 16  # encapsulation (4) + sec (4) + nanosec (4) + frame_id length (4)
_HEADER = Struct("<2BxxiII")  # encapsulation kind, options; sec, nanosec, frame_id length
_POSE = Struct("<7d")
_CHILD_LENGTH = Struct("<I")


_Length = TypeVar("_Length", int, NDArray[np.int64])


def _doubles_offset(string_length: _Length) -> _Length:
    """Where the doubles start for a frame_id of `string_length` bytes (int or int array):
    4 + align8(12 + L), CDR alignment counted after the encapsulation header."""
    return 4 + ((12 + string_length + 7) // 8) * 8


def _child_length_offset(string_length: _Length) -> _Length:
    """Where TransformStamped's child_frame_id length sits: 4 + align4(12 + L)."""
    return 4 + ((12 + string_length + 3) // 4) * 4


def _doubles_after_child(child_at: _Length, child_length: _Length) -> _Length:
    """Where TransformStamped's doubles start: 4 + align8(child_at - 4 + 4 + M)."""
    return 4 + ((child_at + child_length + 7) // 8) * 8


@dataclass
class StampedDoubles:
    """Decoded messages; rows where `decoded` is False hold zeros and must be decoded otherwise."""

    sec: NDArray[np.int64]  # (N,)
    nanosec: NDArray[np.int64]  # (N,)
    values: FloatArray  # (N, n_doubles)
    decoded: BoolArray  # (N,)
    # (N,) header.frame_id equals the `frame_id` asked for (rows not decoded: False)
    frame_matches: BoolArray | None = None


def decode_stamped_doubles(
    messages: Sequence[bytes | memoryview],
    n_doubles: int,
    frame_id: str | None = None,
    child_frame: bool = False,
) -> StampedDoubles:
    """Decode `Header` + `n_doubles` float64 messages in bulk (see the module docstring);
    with `frame_id`, `frame_matches` says which decoded messages carry exactly that frame;
    `child_frame`: a string follows the header (TransformStamped's child_frame_id)."""
    count = len(messages)
    result = StampedDoubles(
        sec=np.zeros(count, dtype=np.int64),
        nanosec=np.zeros(count, dtype=np.int64),
        values=np.zeros((count, n_doubles)),
        decoded=np.zeros(count, dtype=bool),
        frame_matches=None if frame_id is None else np.zeros(count, dtype=bool),
    )
    wanted = None if frame_id is None else np.frombuffer(frame_id.encode("utf-8"), np.uint8)
    if count == 0:
        return result
    lengths = message_lengths(messages)
    tail = 8 * n_doubles
    for length in np.unique(lengths):
        if length < _HEADER_END + tail:
            continue  # too short to be this message type: left for the fallback
        rows = np.flatnonzero(lengths == length)
        block = message_rows(messages, rows, int(length))
        string_length = np.ascontiguousarray(block[:, 12:16]).view("<u4")[:, 0].astype(np.int64)
        strings_ok = string_length >= 1
        if child_frame:
            child_at = _child_length_offset(string_length)
            inside = child_at + 4 <= length
            columns = np.where(inside, child_at, 0)[:, None] + np.arange(4)
            child_bytes = np.take_along_axis(block, columns, axis=1)
            child_length = np.ascontiguousarray(child_bytes).view("<u4")[:, 0].astype(np.int64)
            strings_ok &= inside & (child_length >= 1)
            expected = _doubles_after_child(child_at, child_length) + tail
        else:
            expected = _doubles_offset(string_length) + tail
        good = (
            (block[:, 0] == _CDR_LITTLE_ENDIAN[0])
            & (block[:, 1] == _CDR_LITTLE_ENDIAN[1])
            & strings_ok
            & (expected == length)
        )
        if not good.any():
            continue
        good_rows = rows[good]
        block = block[good]
        result.sec[good_rows] = np.ascontiguousarray(block[:, 4:8]).view("<i4")[:, 0]
        result.nanosec[good_rows] = np.ascontiguousarray(block[:, 8:12]).view("<u4")[:, 0]
        result.values[good_rows] = np.ascontiguousarray(block[:, int(length) - tail :]).view("<f8")
        result.decoded[good_rows] = True
        if wanted is not None and result.frame_matches is not None:
            size = wanted.size  # the string's bytes, then its NUL
            same_length = string_length[good] == size + 1
            if same_length.any() and _HEADER_END + size < length:
                text = block[:, _HEADER_END : _HEADER_END + size]
                result.frame_matches[good_rows] = same_length & np.all(text == wanted, axis=1)
    return result


@dataclass(frozen=True)
class DecodedPose:
    sec: int
    nanosec: int
    frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]  # x y z w


def _pose_at(
    message: bytes | memoryview, sec: int, nanosec: int, string_length: int, doubles_at: int
) -> DecodedPose | None:
    """The pose whose 7 doubles start at `doubles_at`, with the header's frame_id (None when
    the frame_id is not UTF-8)."""
    frame_id = bytes(message[_HEADER_END : _HEADER_END + string_length - 1])
    x, y, z, qx, qy, qz, qw = _POSE.unpack_from(message, doubles_at)
    try:
        name = frame_id.decode()
    except UnicodeDecodeError:
        return None
    return DecodedPose(sec, nanosec, name, (x, y, z), (qx, qy, qz, qw))


def decode_pose_stamped(message: bytes | memoryview) -> DecodedPose | None:
    """One PoseStamped from its CDR bytes, or None when it is not the plain little-endian
    layout of the module docstring (the caller then deserialises it the general way).

    The live node receives thousands of poses per second; this costs about a tenth of a full
    deserialisation into a Python message object.
    """
    if len(message) < _HEADER_END + 8 * POSE_STAMPED_DOUBLES:
        return None
    kind, options, sec, nanosec, string_length = _HEADER.unpack_from(message, 0)
    if (kind, options) != _CDR_LITTLE_ENDIAN or string_length < 1:
        return None
    doubles_at = _doubles_offset(string_length)
    if len(message) != doubles_at + 8 * POSE_STAMPED_DOUBLES:
        return None
    return _pose_at(message, sec, nanosec, string_length, doubles_at)


def decode_transform_stamped(message: bytes | memoryview) -> DecodedPose | None:
    """One TransformStamped (translation as position, rotation as orientation) from its CDR
    bytes, or None when it is not the plain little-endian layout (see the module docstring)."""
    if len(message) < _HEADER_END + 8 + 8 * POSE_STAMPED_DOUBLES:
        return None
    kind, options, sec, nanosec, string_length = _HEADER.unpack_from(message, 0)
    if (kind, options) != _CDR_LITTLE_ENDIAN or string_length < 1:
        return None
    child_at = _child_length_offset(string_length)
    if child_at + 4 > len(message):
        return None
    (child_length,) = _CHILD_LENGTH.unpack_from(message, child_at)
    doubles_at = _doubles_after_child(child_at, child_length)
    if child_length < 1 or len(message) != doubles_at + 8 * POSE_STAMPED_DOUBLES:
        return None
    return _pose_at(message, sec, nanosec, string_length, doubles_at)


_PLAIN_POSE_BYTES = 4 + 8 * POSE_STAMPED_DOUBLES


def decode_plain_poses(messages: Sequence[bytes | memoryview]) -> tuple[FloatArray, BoolArray]:
    """Header-less ``geometry_msgs/msg/Pose`` in bulk: values (N, 7) and which rows were
    decoded (little-endian CDR of exactly 60 bytes; the rest is left to the caller)."""
    count = len(messages)
    values = np.zeros((count, POSE_STAMPED_DOUBLES))
    decoded = np.zeros(count, dtype=bool)
    rows = np.flatnonzero(message_lengths(messages) == _PLAIN_POSE_BYTES)
    if rows.size:
        block = message_rows(messages, rows, _PLAIN_POSE_BYTES)
        good = (block[:, 0] == _CDR_LITTLE_ENDIAN[0]) & (block[:, 1] == _CDR_LITTLE_ENDIAN[1])
        index = rows[good]
        values[index] = np.ascontiguousarray(block[good, 4:]).view("<f8")
        decoded[index] = True
    return values, decoded


def decode_plain_pose(message: bytes | memoryview) -> tuple[float, ...] | None:
    """One header-less Pose: its 7 doubles, or None when not the plain little-endian layout."""
    if len(message) != _PLAIN_POSE_BYTES or tuple(message[:2]) != _CDR_LITTLE_ENDIAN:
        return None
    return _POSE.unpack_from(message, 4)


# The one-message decoder of each stamped `Scene.pose_type` (header-less Pose has its own).
STAMPED_POSE_DECODERS = {
    "PoseStamped": decode_pose_stamped,
    "TransformStamped": decode_transform_stamped,
}


def pose_values(message: Any) -> tuple[float, float, float, float, float, float, float]:
    """Position xyz and orientation xyzw of a deserialised PoseStamped, TransformStamped
    (translation, rotation) or Pose message object."""
    if hasattr(message, "transform"):
        p, q = message.transform.translation, message.transform.rotation
    else:
        pose = message.pose if hasattr(message, "pose") else message
        p, q = pose.position, pose.orientation
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
