"""Per-body pose input of the live nodes: the scene's `pose_type` as a message class, and its
raw CDR bytes as one `DecodedPose`.

The nodes subscribe raw bytes: the plain little-endian layout is decoded by `io.cdr` (a tenth
of the cost of a Python message object, for thousands of poses per second); anything else
goes through rclpy's general deserialiser, and bytes that are not the message type give None
(the caller counts them as undecodable).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.serialization import deserialize_message

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.cdr import (
    DecodedPose,
    decode_pose_stamped,
    decode_transform_stamped,
)

_CLASSES: dict[str, type] = {"PoseStamped": PoseStamped, "TransformStamped": TransformStamped}


def pose_message_class(scene: Scene) -> Any:
    """The message class of the scene's per-body pose topics (PoseStamped by default)."""
    return _CLASSES[scene.pose_type]


def _from_pose_stamped(msg: Any) -> DecodedPose:
    p, q, stamp = msg.pose.position, msg.pose.orientation, msg.header.stamp
    return DecodedPose(
        stamp.sec, stamp.nanosec, msg.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)
    )


def pose_of_transform(msg: Any) -> DecodedPose:
    """A TransformStamped message object (also one of a TFMessage) as a pose sample."""
    t, r, stamp = msg.transform.translation, msg.transform.rotation, msg.header.stamp
    return DecodedPose(
        stamp.sec, stamp.nanosec, msg.header.frame_id, (t.x, t.y, t.z), (r.x, r.y, r.z, r.w)
    )


_DECODERS: dict[str, tuple[Callable[[bytes], DecodedPose | None], Callable[[Any], DecodedPose]]]
_DECODERS = {
    "PoseStamped": (decode_pose_stamped, _from_pose_stamped),
    "TransformStamped": (decode_transform_stamped, pose_of_transform),
}


def pose_decoder(scene: Scene) -> Callable[[bytes], DecodedPose | None]:
    """A function from the raw bytes of one pose message of `scene` to its `DecodedPose`, or
    None when the bytes are not such a message."""
    fast, from_message = _DECODERS[scene.pose_type]
    message_class = _CLASSES[scene.pose_type]

    def decode(raw: bytes) -> DecodedPose | None:
        pose = fast(raw)
        if pose is not None:
            return pose
        try:
            return from_message(deserialize_message(raw, message_class))
        except Exception:  # bytes that are not this message type: the caller counts them
            return None

    return decode
