"""Small rosbag2 bags written with rosbags for the replay and run tests."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from interaction_segmenter.io.typestore import project_typestore

POSE = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"
# A type known to the bag (its definition is stored) but with no Python classes anywhere.
FOREIGN = "acme_tracking_msgs/msg/Marker"
FOREIGN_DEFINITION = "int32 id\nfloat64 quality\n"


@dataclass(frozen=True)
class Recorded:
    topic: str
    stamp_ns: int  # bag receive (log) time
    raw: bytes

    @property
    def on_the_wire(self) -> bytes:
        """The bytes a subscriber gets: DDS pads a CDR payload with zeros to a multiple of 4.

        rosbags writes unpadded payloads (a bag recorded from DDS already holds padded ones).
        """
        return self.raw + bytes(-len(self.raw) % 4)


def pose_cdr(store: Typestore, stamp_ns: int, frame: str, x: float) -> bytes:
    types = store.types
    time_type = types["builtin_interfaces/msg/Time"]
    header = types["std_msgs/msg/Header"](time_type(*divmod(stamp_ns, 1_000_000_000)), frame)
    pose = types["geometry_msgs/msg/Pose"](
        types["geometry_msgs/msg/Point"](x, 2.0 * x, -x),
        types["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.6, 0.8),
    )
    return bytes(store.serialize_cdr(types[POSE](header, pose), POSE))


def write_bag(
    path: Path,
    pose_topics: Sequence[str],
    stamps_ns: Sequence[int],
    *,
    storage: StoragePlugin = StoragePlugin.MCAP,
    string_topic: str | None = None,
    foreign_topic: str | None = None,
) -> list[Recorded]:
    """One PoseStamped per pose topic at every stamp (plus the optional extra topics).

    Returns what was written, in bag order, as the independent truth for the replay tests.
    """
    store = project_typestore()
    foreign_store = get_typestore(Stores.ROS2_JAZZY)
    foreign_store.register(get_types_from_msg(FOREIGN_DEFINITION, FOREIGN))
    written: list[Recorded] = []
    with Writer(path, version=9, storage_plugin=storage) as writer:
        poses = [writer.add_connection(t, POSE, typestore=store) for t in pose_topics]
        text = (
            writer.add_connection(string_topic, STRING, typestore=store) if string_topic else None
        )
        foreign = (
            writer.add_connection(foreign_topic, FOREIGN, typestore=foreign_store)
            if foreign_topic
            else None
        )
        for index, stamp in enumerate(stamps_ns):
            batch: list[tuple[object, Recorded]] = []
            for body, connection in enumerate(poses):
                raw = pose_cdr(store, stamp, f"body{body}", index + body / 100)
                batch.append((connection, Recorded(connection.topic, stamp, raw)))
            if text is not None:
                raw = bytes(store.serialize_cdr(store.types[STRING](f"frame {index}"), STRING))
                batch.append((text, Recorded(text.topic, stamp, raw)))
            if foreign is not None:
                message = foreign_store.types[FOREIGN](index, 0.5)
                raw = bytes(foreign_store.serialize_cdr(message, FOREIGN))
                batch.append((foreign, Recorded(foreign.topic, stamp, raw)))
            for connection, record in batch:
                writer.write(connection, record.stamp_ns, record.raw)
                written.append(record)
    return written


def damaged_copy(source: Path, target: Path, at: float = 1 / 3, size: int = 4096) -> Path:
    """A copy of the bag folder `source` with `size` bytes inverted at fraction `at` of its
    MCAP file (rosbags reads past such damage without a word)."""
    import shutil

    shutil.copytree(source, target)
    mcap = next(target.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    start = int(len(data) * at)
    data[start : start + size] = bytes(b ^ 0xFF for b in data[start : start + size])
    mcap.write_bytes(bytes(data))
    return target


def jumped_copy(source: Path, target: Path, shift_s: int, after: float = 0.5) -> Path:
    """A copy of the bag `source` whose PoseStamped header stamps move by `shift_s` seconds
    for every message received after fraction `after` of the bag (a tracker's clock jump)."""
    from rosbags.rosbag2 import Reader

    store = project_typestore()
    with Reader(source) as reader, Writer(target, version=9) as writer:
        cut = reader.start_time + int((reader.end_time - reader.start_time) * after)
        connections = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
        }
        for connection, ns, data in reader.messages():
            if ns > cut and connection.msgtype == POSE:
                message = store.deserialize_cdr(data, POSE)
                message.header.stamp.sec += shift_s
                data = bytes(store.serialize_cdr(message, POSE))
            writer.write(connections[connection.id], ns, data)
    return target
