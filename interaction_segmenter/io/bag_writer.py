"""Write pose samples and sensor streams as MCAP (or sqlite3) rosbag2 bags.

API
---
``write_bag(path, scene, bodies, streams=None, *, seed=0, compress=True) -> Path``
    One ``geometry_msgs/msg/PoseStamped`` per pose sample on ``scene.topic_of(body)`` (frame
    ``world``), and the scene's optional streams keyed by topic: ``scene.wrench_topic`` ->
    ``geometry_msgs/msg/WrenchStamped`` (frame ``end_effector``; values force xyz, torque
    xyz), ``scene.tactile_topic`` -> ``std_msgs/msg/Float32MultiArray``,
    ``scene.joint_state_topic`` -> ``sensor_msgs/msg/JointState`` (positions, with the
    stream's names). Header stamps are the sample stamps; the bag's receive time is the stamp
    plus a transport delay of 0.5-3 ms (increasing per topic, as a subscriber sees it).
    Float32MultiArray has no header, so tactile samples are logged at their stamp exactly.
    ``path`` is the rosbag2 directory to create (an existing one is an error unless
    ``overwrite=True``). Chunks are zstd-compressed (MCAP storage compression) unless
    ``compress=False``; ``storage="sqlite3"`` writes a ``.db3`` bag instead (uncompressed).
    ``transport_delay=False`` logs every message at its stamp (an imported take has no
    transport to imitate).
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from interaction_segmenter.common.stamps import NS_PER_S, seconds_to_nanoseconds
from interaction_segmenter.common.types import BodySamples, Scene, StreamSamples
from interaction_segmenter.io.typestore import project_typestore

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
FLOAT32_MULTI_ARRAY = "std_msgs/msg/Float32MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_FRAME = "world"
WRENCH_FRAME = "end_effector"
TRANSPORT_DELAY_S = (0.0005, 0.003)

_TYPESTORE = project_typestore()
_T = _TYPESTORE.types


_nanoseconds = seconds_to_nanoseconds


def _header(stamp_ns: int, frame_id: str) -> Any:
    return _T["std_msgs/msg/Header"](
        stamp=_T["builtin_interfaces/msg/Time"](
            sec=int(stamp_ns // NS_PER_S), nanosec=int(stamp_ns % NS_PER_S)
        ),
        frame_id=frame_id,
    )


def _pose_messages(samples: BodySamples) -> list[Any]:
    pose_type, point, quaternion = (
        _T["geometry_msgs/msg/Pose"],
        _T["geometry_msgs/msg/Point"],
        _T["geometry_msgs/msg/Quaternion"],
    )
    messages = []
    for stamp, p, q in zip(
        _nanoseconds(samples.stamps),
        samples.positions.tolist(),
        samples.quaternions.tolist(),
        strict=True,
    ):
        messages.append(
            _T[POSE_STAMPED](
                header=_header(int(stamp), POSE_FRAME),
                pose=pose_type(
                    position=point(x=p[0], y=p[1], z=p[2]),
                    orientation=quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            )
        )
    return messages


def _wrench_messages(samples: StreamSamples) -> list[Any]:
    wrench, vector = _T["geometry_msgs/msg/Wrench"], _T["geometry_msgs/msg/Vector3"]
    return [
        _T[WRENCH_STAMPED](
            header=_header(int(stamp), WRENCH_FRAME),
            wrench=wrench(
                force=vector(x=v[0], y=v[1], z=v[2]), torque=vector(x=v[3], y=v[4], z=v[5])
            ),
        )
        for stamp, v in zip(_nanoseconds(samples.stamps), samples.values.tolist(), strict=True)
    ]


def _tactile_messages(samples: StreamSamples) -> list[Any]:
    layout = _T["std_msgs/msg/MultiArrayLayout"](
        dim=[
            _T["std_msgs/msg/MultiArrayDimension"](
                label="channels", size=samples.values.shape[1], stride=samples.values.shape[1]
            )
        ],
        data_offset=0,
    )
    return [
        _T[FLOAT32_MULTI_ARRAY](layout=layout, data=row.astype(np.float32))
        for row in samples.values
    ]


def _joint_state_messages(samples: StreamSamples) -> list[Any]:
    names = list(samples.names)
    empty = np.zeros(0, dtype=np.float64)
    return [
        _T[JOINT_STATE](
            header=_header(int(stamp), ""),
            name=names,
            position=row.astype(np.float64),
            velocity=empty,
            effort=empty,
        )
        for stamp, row in zip(_nanoseconds(samples.stamps), samples.values, strict=True)
    ]


def _receive_times(stamp_ns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Stamp + transport delay, strictly increasing (one subscriber's view of one topic)."""
    low, high = (int(d * 1e9) for d in TRANSPORT_DELAY_S)
    receive = stamp_ns + rng.integers(low, high, len(stamp_ns))
    receive = np.maximum.accumulate(receive)
    # Equal receive times would make the bag order ambiguous: nudge them apart by 1 ns.
    for index in np.flatnonzero(np.diff(receive) <= 0) + 1:
        receive[index] = max(receive[index], receive[index - 1] + 1)
    return receive


def write_bag(
    path: str | Path,
    scene: Scene,
    bodies: Mapping[str, BodySamples],
    streams: Mapping[str, StreamSamples] | None = None,
    *,
    seed: int = 0,
    compress: bool = True,
    overwrite: bool = False,
    storage: str = "mcap",
    transport_delay: bool = True,
) -> Path:
    """Write the samples as an MCAP rosbag2 directory (see the module docstring)."""
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise FileExistsError(f"{path}: exists already (not overwriting)")
        shutil.rmtree(path)
    streams = dict(streams or {})
    stream_types = {
        scene.wrench_topic: (WRENCH_STAMPED, _wrench_messages),
        scene.tactile_topic: (FLOAT32_MULTI_ARRAY, _tactile_messages),
        scene.joint_state_topic: (JOINT_STATE, _joint_state_messages),
    }
    for topic in streams:
        if topic is None or topic not in stream_types:
            raise ValueError(f"stream topic {topic!r} is not one of the scene's stream topics")
    rng = np.random.default_rng(seed)
    topics: list[tuple[str, str, list[Any], np.ndarray]] = []
    for body in scene.tracked_bodies:
        samples = bodies.get(body)
        if samples is None or len(samples.stamps) == 0:
            continue
        stamp_ns = _nanoseconds(samples.stamps)
        receive = _receive_times(stamp_ns, rng) if transport_delay else stamp_ns
        topics.append((scene.topic_of(body), POSE_STAMPED, _pose_messages(samples), receive))
    for topic, stream in streams.items():
        msgtype, build = stream_types[topic]
        stamp_ns = _nanoseconds(stream.stamps)
        receive = stamp_ns if msgtype == FLOAT32_MULTI_ARRAY else _receive_times(stamp_ns, rng)
        topics.append((topic, msgtype, build(stream), receive))

    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise ValueError(f"storage must be 'mcap' or 'sqlite3', got {storage!r}")
    writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=plugins[storage])
    if compress and storage == "mcap":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        connections = [
            writer.add_connection(topic, msgtype, typestore=_TYPESTORE)
            for topic, msgtype, _, _ in topics
        ]
        # A bag is logged in receive order across all topics.
        order = sorted(
            (int(t), which, index)
            for which, (_, _, _, receive) in enumerate(topics)
            for index, t in enumerate(receive)
        )
        for receive_ns, which, index in order:
            _, msgtype, messages, _ = topics[which]
            data = _TYPESTORE.serialize_cdr(messages[index], msgtype)
            writer.write(connections[which], receive_ns, data)
    return path
