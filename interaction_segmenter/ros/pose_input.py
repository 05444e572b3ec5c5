"""Per-body pose input of the live nodes: the scene's `pose_type` as a message class, and its
raw CDR bytes as one `DecodedPose`.

Header-less ``geometry_msgs/Pose`` has no stamp and no frame: a sample is stamped when it
arrives, on the node's clock (the replay's /clock with use_sim_time), with an empty frame_id,
as the offline reader stamps it with the bag's receive time.

The nodes subscribe raw bytes: the plain little-endian layout is decoded by `io.cdr` (a tenth
of the cost of a Python message object, for thousands of poses per second); anything else
goes through rclpy's general deserialiser, and bytes that are not the message type give None
(the caller counts them as undecodable).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import Pose, PoseStamped, TransformStamped
from rclpy.serialization import deserialize_message

from interaction_segmenter.common.stamps import NS_PER_S
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.cdr import (
    STAMPED_POSE_DECODERS,
    DecodedPose,
    decode_plain_pose,
    pose_values,
)

_CLASSES: dict[str, type] = {
    "PoseStamped": PoseStamped,
    "TransformStamped": TransformStamped,
    "Pose": Pose,
}


def pose_message_class(scene: Scene) -> Any:
    """The message class of the scene's per-body pose topics (PoseStamped by default)."""
    return _CLASSES[scene.pose_type]


def pose_of_message(msg: Any) -> DecodedPose:
    """A deserialised PoseStamped or TransformStamped (also one of a TFMessage) as a sample."""
    x, y, z, qx, qy, qz, qw = pose_values(msg)
    stamp = msg.header.stamp
    return DecodedPose(stamp.sec, stamp.nanosec, msg.header.frame_id, (x, y, z), (qx, qy, qz, qw))


def pose_decoder(scene: Scene, now_ns: Callable[[], int]) -> Callable[[bytes], DecodedPose | None]:
    """A function from the raw bytes of one pose message of `scene` to its `DecodedPose`, or
    None when the bytes are not such a message. `now_ns`: the node's clock (stamps of Pose)."""
    message_class = _CLASSES[scene.pose_type]

    def deserialized(raw: bytes) -> Any:
        try:
            return deserialize_message(raw, message_class)
        except Exception:  # bytes that are not this message type: the caller counts them
            return None

    if scene.pose_type == "Pose":

        def decode_plain(raw: bytes) -> DecodedPose | None:
            values = decode_plain_pose(raw)
            if values is None:
                msg = deserialized(raw)
                if msg is None:
                    return None
                values = pose_values(msg)
            x, y, z, qx, qy, qz, qw = values
            sec, nanosec = divmod(now_ns(), NS_PER_S)
            return DecodedPose(sec, nanosec, "", (x, y, z), (qx, qy, qz, qw))

        return decode_plain
    fast = STAMPED_POSE_DECODERS[scene.pose_type]

    def decode(raw: bytes) -> DecodedPose | None:
        pose = fast(raw)
        if pose is not None:
            return pose
        msg = deserialized(raw)
        return None if msg is None else pose_of_message(msg)

    return decode
