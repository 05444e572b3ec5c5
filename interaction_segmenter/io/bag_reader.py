"""Read a rosbag2 (MCAP or sqlite3) into a `Recording` for a scene, and onto the frame clock.

API
---
``read_recording(bag_path, scene, *, stamps="header", warn=True) -> (Recording, ReadReport)``
    Every tracked body's raw samples (`Scene.tracked_bodies`; `BodySamples`: sorted,
    de-duplicated, unit quaternions of the sign the tracker sent) and the scene's optional
    streams (`StreamSamples`, keyed by topic). ``bag_path`` is a rosbag2 directory or a
    single ``.mcap`` / ``.db3`` file.
``read_tracks(bag_path, scene, *, stamps="header", clock=None, warn=True)
-> (PoseTracks, ReadReport)``
    `read_recording` + the frame clock (`common.frames.tracks_from_samples`; default clock:
    ``FrameClock(scene.rate_hz)``).
``ReadReport``
    What was read and what was dropped, per body and per stream (`TopicCounts`), topics the
    scene names that the bag lacks, topics the bag has that the scene does not name (ignored),
    TF frames not in the scene (ignored), and the warnings; ``summary()`` renders it.

Sources
-------
* poses: one ``geometry_msgs/msg/PoseStamped`` (or, with the scene's ``pose_type``,
  ``TransformStamped``, or header-less ``Pose`` stamped with the receive time) topic per body
  (``scene.pose_topic`` with ``{body}``), or, when ``scene.tf_topic`` is set,
  ``tf2_msgs/msg/TFMessage`` on that topic with ``child_frame_id`` = body name (a leading
  ``/`` is ignored);
* ``scene.wrench_topic``: ``geometry_msgs/msg/WrenchStamped`` -> values (N, 6)
  ``force.x force.y force.z torque.x torque.y torque.z``;
* ``scene.tactile_topic``: ``std_msgs/msg/Float32MultiArray`` -> values (N, D). It has no
  header, so its stamps are always the bag receive time;
* ``scene.joint_state_topic``: ``sensor_msgs/msg/JointState`` -> positions (N, D), names from
  the first message.

Poses must all be in one frame, as the live node requires: ``expected_frame_id=""`` (the
default) expects the frame of the first pose message, a name expects that frame, None checks
nothing; other frames are dropped (``dropped_foreign_frame``).

``stamps="header"`` uses the messages' header stamps, ``"receive"`` the bag's receive (log)
time. Both become float64 seconds through `common.stamps.stamp_seconds`, as the live node does.

Robustness
----------
* messages out of order are sorted (counted as ``reordered``); a second message with the same
  stamp on one topic is dropped (``dropped_duplicate``);
* a NaN / infinite value, a zero-norm quaternion or a header ``nanosec`` >= 1e9 is dropped
  (``dropped_invalid``); so is a glove / tactile message whose layout (names, width) is not
  the one most messages of the stream's first second have, until 30 in a row confirm a change
  (`common.layout_gate`); those streams' stamps pass a `StampGate` of their own (outliers
  ``dropped_outlier``), as in the live action node; quaternions are normalised once
  (`common.frames.clean_pose_samples`), their sign is left to the frame clock;
* bytes that do not decode as the topic's type are dropped (``undecodable``);
* a topic the scene does not name is ignored and listed in ``ignored_topics``;
* a bag lacking some of the scene's topics gives a warning naming them; those bodies have no
  sample (N = 0, all-invalid on the frame clock). Lacking every pose topic is an error;
* a scene topic with another message type, a missing, truncated or corrupt bag is a
  `FileFormatError` naming the bag; so is a *damaged* bag, whose chunks yield fewer messages
  than its index announces (rosbags skips an unreadable chunk without a word): with
  ``allow_damaged=True`` the rest is read and the loss counted in ``report.lost_messages``;
* pose stamps pass the live node's `common.stamps.StampGate` in arrival order: a stamp more
  than ``max_stamp_jump_s`` (default 5 s) from the recent ones is dropped (``dropped_outlier``),
  and ten such stamps in a row that agree are a *time jump* (listed in ``time_jumps``). A
  bag with a time jump is an error for `read_recording`; `read_segments` returns one
  `Recording` per segment between the jumps (streams split by arrival time).

Warnings are collected in ``report.warnings`` and, with ``warn=True``, also issued as
`FileFormatWarning`.

PoseStamped and WrenchStamped are decoded in bulk with numpy (`io.cdr`); rosbags reads the raw
bytes and decodes the variable-layout types and anything the bulk decoder declines. The raw
bytes of an indexed MCAP file are read in bulk from its indexes (`io.mcap.bulk`, the same
messages in the same order as rosbags); any other bag is read by rosbags.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader

from interaction_segmenter.common.errors import FileFormatError, issue_warnings
from interaction_segmenter.common.frames import (
    FrameClock,
    FrameSpanError,
    tracks_from_samples,
)
from interaction_segmenter.common.stamps import (
    DEFAULT_MAX_STAMP_JUMP_S,
)
from interaction_segmenter.common.types import (
    POSE_TYPES,
    PoseTracks,
    Recording,
    Scene,
    StreamSamples,
)
from interaction_segmenter.io.bag_decode import (
    first_frame_id,
    plain_poses,
    stamped_doubles,
    tf_bodies,
    wrench_doubles,
)
from interaction_segmenter.io.cdr import (
    POSE_STAMPED_DOUBLES,
    WRENCH_STAMPED_DOUBLES,
    pose_values,
)
from interaction_segmenter.io.mcap.bulk import read_bulk
from interaction_segmenter.io.pose_gate import (
    NDArrayInt,
    body_samples,
    gate_stamps,
    pose_candidates,
    segment_streams,
)
from interaction_segmenter.io.read_report import ReadReport, StampSource, TopicCounts
from interaction_segmenter.io.streams import (
    RawTopic,
    joint_state_values,
    receive_seconds,
    stream_samples,
    tactile_values,
    variable_stream,
)
from interaction_segmenter.io.typestore import project_typestore

TF_MESSAGE = "tf2_msgs/msg/TFMessage"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
FLOAT32_MULTI_ARRAY = "std_msgs/msg/Float32MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_NAMES = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")


def _open_error(source: str, error: Exception) -> FileFormatError:
    detail = str(error) or type(error).__name__
    return FileFormatError(
        f"{source}: not a readable rosbag2 (not a bag, truncated or corrupt): {detail}"
    )


def _pose_type_hint(msgtype: str) -> str:
    """The scene setting that reads `msgtype` as poses, when there is one."""
    for name, pose_msgtype in POSE_TYPES.items():
        if msgtype == pose_msgtype:
            return f" (a scene with pose_type: {name} reads it)"
    return ""


def _read_raw(
    bag_path: Path, source: str, wanted: dict[str, str], report: ReadReport, allow_damaged: bool
) -> tuple[dict[str, RawTopic], dict[str, str], dict[str, int]]:
    """Raw messages of the `wanted` topics (topic -> expected type), the bag's topic types,
    and the message counts of the topics we do not read.

    A bag whose chunks yield fewer messages than its index announces is damaged (rosbags skips
    what it cannot read without a word): a `FileFormatError`, or with `allow_damaged` a
    warning and the loss counted in `report.lost_messages`."""
    if not bag_path.exists():
        raise FileFormatError(f"{source}: no such bag (file or directory)")
    try:
        with Reader(bag_path) as reader:
            bag_types: dict[str, str] = {}
            other_counts: dict[str, int] = {}
            connections = []
            for connection in reader.connections:
                bag_types.setdefault(connection.topic, connection.msgtype)
                if connection.topic in wanted:
                    expected = wanted[connection.topic]
                    if connection.msgtype != expected:
                        raise FileFormatError(
                            f"{source}: topic {connection.topic}: message type "
                            f"{connection.msgtype}, the scene expects {expected}"
                            + _pose_type_hint(connection.msgtype)
                        )
                    connections.append(connection)
                else:
                    other_counts[connection.topic] = (
                        other_counts.get(connection.topic, 0) + connection.msgcount
                    )
            raw = {topic: RawTopic(msgtype) for topic, msgtype in wanted.items()}
            bulk = read_bulk(reader, connections) if connections else None
            if bulk is not None:  # an indexed MCAP file: read in bulk (io.mcap.bulk)
                for connection in connections:  # one connection per topic
                    raw[connection.topic].data = bulk.data[connection.id]
                    raw[connection.topic].receive_ns = bulk.receive_ns[connection.id]
            elif connections:
                lists: dict[str, list[bytes]] = {topic: [] for topic in wanted}
                for topic, lst in lists.items():
                    raw[topic].data = lst
                # Bound list appends per connection: this loop runs once per message.
                append_data = {c.id: lists[c.topic].append for c in connections}
                append_stamp = {c.id: raw[c.topic].receive_ns.append for c in connections}
                for connection, receive_ns, data in reader.messages(connections=connections):
                    append_data[connection.id](data)
                    append_stamp[connection.id](receive_ns)
            announced: dict[str, int] = {}
            for connection in connections:
                announced[connection.topic] = (
                    announced.get(connection.topic, 0) + connection.msgcount
                )
    except FileFormatError:
        raise
    except Exception as error:  # rosbags / sqlite / struct raise assorted errors on bad bags
        raise _open_error(source, error) from error
    lost = {
        topic: count - len(raw[topic].data)
        for topic, count in announced.items()
        if count > len(raw[topic].data)
    }
    if lost:
        total, listed = sum(lost.values()), ", ".join(f"{t} ({n})" for t, n in lost.items())
        if not allow_damaged:
            raise FileFormatError(
                f"{source}: damaged bag: {total} of the messages its index announces could not "
                f"be read ({listed}); --allow-damaged reads the rest and counts the loss"
            )
        report.lost_messages = lost
        report.warnings.append(f"{source}: damaged bag: {total} messages lost ({listed})")
    return raw, bag_types, other_counts


def _read(
    bag_path: str | Path,
    scene: Scene,
    stamps: StampSource,
    warn: bool,
    allow_damaged: bool,
    max_stamp_jump_s: float,
    split: bool,
    expected_frame_id: str | None,
) -> tuple[list[Recording], ReadReport]:
    if stamps not in ("header", "receive"):
        raise ValueError(f"stamps must be 'header' or 'receive', got {stamps!r}")
    source = str(bag_path)
    report = ReadReport(bag=source, stamps=stamps)
    report.bodies = {name: TopicCounts() for name in scene.tracked_bodies}

    pose_topics: dict[str, str] = (
        {scene.tf_topic: TF_MESSAGE}
        if scene.tf_topic
        else {scene.topic_of(b): scene.pose_msgtype for b in scene.tracked_bodies}
    )
    stream_topics = {
        topic: msgtype
        for topic, msgtype in (
            (scene.wrench_topic, WRENCH_STAMPED),
            (scene.tactile_topic, FLOAT32_MULTI_ARRAY),
            (scene.joint_state_topic, JOINT_STATE),
        )
        if topic
    }
    wanted = {**pose_topics, **stream_topics}
    raw, bag_types, other_counts = _read_raw(Path(bag_path), source, wanted, report, allow_damaged)
    report.ignored_topics = other_counts

    present_pose_topics = [t for t in pose_topics if t in bag_types]
    if not present_pose_topics:
        found = ", ".join(sorted(bag_types)) or "none"
        raise FileFormatError(
            f"{source}: the bag has none of the scene's pose topics "
            f"({', '.join(pose_topics)}); topics in the bag: {found}"
        )
    report.missing_topics = [t for t in wanted if t not in bag_types]
    if report.missing_topics:
        report.warnings.append(
            f"{source}: lacks the scene topics {', '.join(report.missing_topics)}"
        )

    typestore = project_typestore()
    if scene.tf_topic:
        candidates = tf_bodies(
            raw[scene.tf_topic], scene, typestore, stamps, report, expected_frame_id
        )
    elif scene.pose_type == "Pose":
        # No header, so no stamp and no frame: the receive time stamps each sample.
        report.stamps = "receive"
        candidates = {}
        for name in scene.tracked_bodies:
            body_raw = raw[scene.topic_of(name)]
            counts = report.bodies[name]
            poses, usable = plain_poses(body_raw, typestore, counts)
            times = receive_seconds(body_raw.receive_ns)
            candidates[name] = pose_candidates(times, poses, usable, body_raw.receive_ns, counts)
    else:
        pose_raw = [raw[scene.topic_of(name)] for name in scene.tracked_bodies]
        first_decides = expected_frame_id == ""
        frame = first_frame_id(pose_raw, scene.pose_type, typestore) if first_decides else None
        report.frame_id = frame if first_decides else expected_frame_id
        candidates = {}
        for name, body_raw in zip(scene.tracked_bodies, pose_raw, strict=True):
            counts = report.bodies[name]
            transforms = scene.pose_type == "TransformStamped"
            times, poses, usable = stamped_doubles(
                body_raw,
                POSE_STAMPED_DOUBLES,
                pose_values,
                typestore,
                stamps,
                counts,
                report.frame_id,
                child_frame=transforms,
            )
            candidates[name] = pose_candidates(times, poses, usable, body_raw.receive_ns, counts)
    n_segments = gate_stamps(candidates, report.bodies, max_stamp_jump_s, report)
    if n_segments > 1 and not split:
        before, after = report.time_jumps[0]
        raise FileFormatError(
            f"{source}: the header stamps jump from {before:.3f} s to {after:.3f} s "
            f"({n_segments - 1} time jump(s) of more than {max_stamp_jump_s:g} s): analyse "
            "the parts separately with --split-on-time-jump, or use --stamps receive"
        )
    # Where each segment starts in arrival order, for the streams' samples.
    segment_starts = [
        min(
            int(c.receive_ns[c.usable & (c.segment == k)].min(initial=np.iinfo(np.int64).max))
            for c in candidates.values()
        )
        for k in range(n_segments)
    ]

    streams: dict[str, tuple[StreamSamples, NDArrayInt]] = {}
    for topic, msgtype in stream_topics.items():
        if topic not in bag_types:
            continue
        counts = report.streams.setdefault(topic, TopicCounts())
        if msgtype == WRENCH_STAMPED:
            times, values, usable = stamped_doubles(
                raw[topic], WRENCH_STAMPED_DOUBLES, wrench_doubles, typestore, stamps, counts
            )
            stream = stream_samples(
                times, values, usable, counts, WRENCH_NAMES, raw[topic].receive_ns
            )
        elif msgtype == FLOAT32_MULTI_ARRAY:
            stream = variable_stream(
                raw[topic], typestore, stamps, counts, tactile_values, max_stamp_jump_s
            )
        else:
            stream = variable_stream(
                raw[topic], typestore, stamps, counts, joint_state_values, max_stamp_jump_s
            )
        streams[topic] = stream

    recordings = []
    for k in range(n_segments):
        bodies = {
            name: body_samples(candidate, report.bodies[name], k)
            for name, candidate in candidates.items()
        }
        streams_of_segment = segment_streams(streams, segment_starts, k)
        recordings.append(Recording(scene=scene, bodies=bodies, streams=streams_of_segment))
    report.never_seen = [
        name
        for name in scene.tracked_bodies
        if all(r.bodies[name].stamps.size == 0 for r in recordings)
    ]
    if report.never_seen:
        report.warnings.append(
            f"{source}: no sample of {', '.join(report.never_seen)} (missing in every frame)"
        )
    for name, counts in [*report.bodies.items(), *report.streams.items()]:
        if counts.dropped:
            report.warnings.append(
                f"{source}: {name}: dropped {counts.dropped} of {counts.messages} messages "
                f"({counts.dropped_invalid} invalid, {counts.dropped_duplicate} duplicate "
                f"stamps, {counts.undecodable} undecodable, {counts.dropped_outlier} outlier "
                "stamps)"
            )
    if warn:
        issue_warnings(report.warnings, stacklevel=4)
    return recordings, report


def read_recording(
    bag_path: str | Path,
    scene: Scene,
    *,
    stamps: StampSource = "header",
    warn: bool = True,
    allow_damaged: bool = False,
    max_stamp_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
    expected_frame_id: str | None = "",
) -> tuple[Recording, ReadReport]:
    """Read `bag_path` for `scene` (see the module docstring); a time jump is an error."""
    recordings, report = _read(
        bag_path,
        scene,
        stamps,
        warn,
        allow_damaged,
        max_stamp_jump_s,
        split=False,
        expected_frame_id=expected_frame_id,
    )
    return recordings[0], report


def read_segments(
    bag_path: str | Path,
    scene: Scene,
    *,
    stamps: StampSource = "header",
    warn: bool = True,
    allow_damaged: bool = False,
    max_stamp_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
    expected_frame_id: str | None = "",
) -> tuple[list[Recording], ReadReport]:
    """`read_recording`, but a bag whose stamps jump gives one `Recording` per segment
    between the jumps (in arrival order) instead of an error."""
    return _read(
        bag_path,
        scene,
        stamps,
        warn,
        allow_damaged,
        max_stamp_jump_s,
        split=True,
        expected_frame_id=expected_frame_id,
    )


def read_tracks(
    bag_path: str | Path,
    scene: Scene,
    *,
    stamps: StampSource = "header",
    clock: FrameClock | None = None,
    warn: bool = True,
    allow_damaged: bool = False,
    max_stamp_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
    expected_frame_id: str | None = "",
) -> tuple[PoseTracks, ReadReport]:
    """`read_recording` followed by the frame clock (default `FrameClock(scene.rate_hz)`)."""
    recording, report = read_recording(
        bag_path,
        scene,
        stamps=stamps,
        warn=warn,
        allow_damaged=allow_damaged,
        max_stamp_jump_s=max_stamp_jump_s,
        expected_frame_id=expected_frame_id,
    )
    frame_clock = clock if clock is not None else FrameClock(rate_hz=scene.rate_hz)
    try:
        tracks = tracks_from_samples(scene.tracked_bodies, recording.bodies, frame_clock)
    except FrameSpanError as error:
        raise FileFormatError(f"{bag_path}: {error}") from error
    return tracks, report
