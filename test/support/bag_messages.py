"""Bags written with rosbags for the bag reader's tests: messages with known stamps and
poses (`make_truth`, `pose_messages`), and `write_bag` (MCAP or sqlite3)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import Scene

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types
POSE = "geometry_msgs/msg/PoseStamped"
TRANSFORM = "geometry_msgs/msg/TransformStamped"
PLAIN_POSE = "geometry_msgs/msg/Pose"
BASE_SEC = 1_700_000_000


@dataclass
class Out:
    """One message to write: topic, type, receive time (ns), message object or raw bytes."""

    topic: str
    msgtype: str
    receive_ns: int
    message: Any


def header(seconds: float, frame_id: str = "world") -> Any:
    sec = int(np.floor(seconds))
    nanosec = round((seconds - sec) * 1e9)
    if nanosec == 1_000_000_000:
        sec, nanosec = sec + 1, 0
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=BASE_SEC + sec, nanosec=nanosec),
        frame_id=frame_id,
    )


def pose_message(
    seconds: float, position: Iterable[float], quaternion: Iterable[float], frame_id: str = "world"
) -> Any:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    return T[POSE](
        header=header(seconds, frame_id),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def receive_ns(seconds: float) -> int:
    return (BASE_SEC * 1_000_000_000) + round(seconds * 1e9)


def write_bag(path: Path, messages: list[Out], storage: StoragePlugin = StoragePlugin.MCAP) -> Path:
    with Writer(path, version=9, storage_plugin=storage) as writer:
        connections: dict[str, Any] = {}
        for out in messages:
            if out.topic not in connections:
                connections[out.topic] = writer.add_connection(
                    out.topic, out.msgtype, typestore=TYPESTORE
                )
            data = (
                out.message
                if isinstance(out.message, bytes | memoryview)
                else TYPESTORE.serialize_cdr(out.message, out.msgtype)
            )
            writer.write(connections[out.topic], out.receive_ns, bytes(data))
    return path


SCENE = Scene(
    rate_hz=100.0,
    pose_topic="/mocap/{body}/pose",
    hands={"right_hand": ("thumb", "index")},
    objects=("handle",),
)


@dataclass
class Truth:
    stamps: dict[str, np.ndarray]  # seconds since BASE_SEC
    positions: dict[str, np.ndarray]
    quaternions: dict[str, np.ndarray]  # as written (any sign, maybe not unit)


def make_truth(seed: int, n: int = 60, scene: Scene = SCENE) -> Truth:
    """Asynchronous bodies at ~100 Hz with jitter; smooth motion; random quaternion signs."""
    rng = np.random.default_rng(seed)
    stamps, positions, quaternions = {}, {}, {}
    for b, body in enumerate(scene.tracked_bodies):
        t = 0.5 + np.arange(n) / 100 + b * 0.0013 + rng.uniform(-0.002, 0.002, n)
        t = np.round(t, 9)
        stamps[body] = t
        positions[body] = np.column_stack([np.sin(t + b), 0.1 * t, np.cos(2 * t)])
        q = Rotation.from_rotvec(np.outer(t, [0.2, 0.5, -0.4 + b])).as_quat()
        quaternions[body] = q * rng.choice([-1.0, 1.0], size=(n, 1))
    return Truth(stamps, positions, quaternions)


def pose_messages(
    truth: Truth, scene: Scene = SCENE, frame_ids: Iterable[str] = ("world",)
) -> list[Out]:
    frame_id_cycle = list(frame_ids)
    out = []
    for body, stamps in truth.stamps.items():
        for i, t in enumerate(stamps):
            message = pose_message(
                t,
                truth.positions[body][i],
                truth.quaternions[body][i],
                frame_id_cycle[i % len(frame_id_cycle)],
            )
            out.append(Out(scene.topic_of(body), POSE, receive_ns(t + 0.003), message))
    out.sort(key=lambda o: o.receive_ns)
    return out


def expected_seconds(t: np.ndarray) -> np.ndarray:
    """The float64 stamps the reader must produce for the header stamps written by `header`."""
    sec = np.floor(t).astype(np.int64)
    nanosec = np.round((t - sec) * 1e9).astype(np.int64)
    return stamp_seconds(BASE_SEC + sec, nanosec)


def transform_message(pose: Any, child_frame_id: str) -> Any:
    """The TransformStamped carrying the same stamp, frame and pose as PoseStamped `pose`."""
    p, q = pose.pose.position, pose.pose.orientation
    return T[TRANSFORM](
        header=pose.header,
        child_frame_id=child_frame_id,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p.x, y=p.y, z=p.z),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q.x, y=q.y, z=q.z, w=q.w),
        ),
    )


def jumped_messages(seed: int, back_s: float) -> list[Out]:
    """60 frames, then the header clock jumps back by `back_s` for 60 more (arrival keeps on)."""
    first, second = make_truth(seed=seed), make_truth(seed=seed + 1)
    messages = pose_messages(first)
    end_ns = max(m.receive_ns for m in messages)
    shifted = []
    for out in pose_messages(second):
        out.message.header.stamp.sec -= int(back_s)  # stamps 0.5..1.1 s - back_s
        shifted.append(Out(out.topic, POSE, out.receive_ns + end_ns - receive_ns(0.5), out.message))
    return messages + shifted
