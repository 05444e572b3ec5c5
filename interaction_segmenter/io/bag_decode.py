"""The pose and wrench messages of a bag's raw topics, decoded for `io.bag_reader`: fixed-layout
stamped messages in bulk (`io.cdr`) with rosbags for what the bulk decoder declines, header-less
poses, the first pose's frame, and TFMessage transforms per scene body."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from interaction_segmenter.common.stamps import NS_PER_S, stamp_seconds
from interaction_segmenter.common.types import BoolArray, FloatArray, Scene
from interaction_segmenter.io.cdr import (
    STAMPED_POSE_DECODERS,
    decode_plain_poses,
    decode_stamped_doubles,
    pose_values,
)
from interaction_segmenter.io.pose_gate import PoseCandidates, pose_candidates
from interaction_segmenter.io.read_report import ReadReport, StampSource, TopicCounts
from interaction_segmenter.io.streams import RawTopic, receive_seconds


def stamped_doubles(
    raw: RawTopic,
    n_doubles: int,
    to_doubles: Callable[[Any], Sequence[float]],
    typestore: Typestore,
    stamps: StampSource,
    counts: TopicCounts,
    frame_id: str | None = None,
    child_frame: bool = False,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Stamps (N,), values (N, n_doubles) and a usable mask of fixed-layout stamped messages.

    The bulk decoder handles the common case; anything it declines (big-endian CDR, odd
    sizes) goes through rosbags, and what rosbags cannot decode either is undecodable. With
    `frame_id`, messages in another frame are dropped (`dropped_foreign_frame`), as the live
    node drops them.
    """
    counts.messages += len(raw.data)
    decoded = decode_stamped_doubles(raw.data, n_doubles, frame_id, child_frame)
    usable = decoded.decoded.copy()
    in_frame = decoded.frame_matches
    for i in np.flatnonzero(~decoded.decoded).tolist():
        try:
            message: Any = typestore.deserialize_cdr(raw.data[i], raw.msgtype)
        except Exception:  # rosbags raises assorted errors on garbage bytes
            counts.undecodable += 1
            continue
        decoded.sec[i] = message.header.stamp.sec
        decoded.nanosec[i] = message.header.stamp.nanosec
        decoded.values[i] = to_doubles(message)
        usable[i] = True
        if in_frame is not None:
            in_frame[i] = message.header.frame_id == frame_id
    if in_frame is not None:
        foreign = usable & ~in_frame
        counts.dropped_foreign_frame += int(np.count_nonzero(foreign))
        usable &= in_frame
    if stamps == "header":
        bad_stamp = usable & ((decoded.nanosec < 0) | (decoded.nanosec >= NS_PER_S))
        counts.dropped_invalid += int(np.count_nonzero(bad_stamp))
        usable &= ~bad_stamp
        times = stamp_seconds(decoded.sec, decoded.nanosec)
    else:
        times = receive_seconds(raw.receive_ns)
    return times, decoded.values, usable


def plain_poses(
    raw: RawTopic, typestore: Typestore, counts: TopicCounts
) -> tuple[FloatArray, BoolArray]:
    """Values (N, 7) and a usable mask of header-less Pose messages (bulk, then rosbags)."""
    counts.messages += len(raw.data)
    values, usable = decode_plain_poses(raw.data)
    for i in np.flatnonzero(~usable).tolist():
        try:
            message: Any = typestore.deserialize_cdr(raw.data[i], raw.msgtype)
        except Exception:  # rosbags raises assorted errors on garbage bytes
            counts.undecodable += 1
            continue
        values[i] = pose_values(message)
        usable[i] = True
    return values, usable


def first_frame_id(
    pose_raw: Sequence[RawTopic], pose_type: str, typestore: Typestore
) -> str | None:
    """The frame_id of the first pose message in arrival order that decodes (the frame the
    live node then expects), or None when none does."""
    # Bag order is arrival order within a topic: the first few of each topic decide.
    arrivals = sorted(
        (receive, topic, i)
        for topic, body in enumerate(pose_raw)
        for i, receive in enumerate(body.receive_ns[:8])
    )
    for _, topic, i in arrivals:
        data = pose_raw[topic].data[i]
        pose = STAMPED_POSE_DECODERS[pose_type](data)
        if pose is not None:
            return pose.frame_id
        try:
            message: Any = typestore.deserialize_cdr(data, pose_raw[topic].msgtype)
            return str(message.header.frame_id)
        except Exception:  # garbage bytes: the next message decides
            continue
    return None


def wrench_doubles(message: Any) -> list[float]:
    f, t = message.wrench.force, message.wrench.torque
    return [f.x, f.y, f.z, t.x, t.y, t.z]


def tf_bodies(
    raw: RawTopic,
    scene: Scene,
    typestore: Typestore,
    stamps: StampSource,
    report: ReadReport,
    expected_frame_id: str | None,
) -> dict[str, PoseCandidates]:
    """Per-body samples from TFMessage (one message may carry many bodies' transforms).

    As for PoseStamped, transforms of scene bodies in another parent frame than the expected
    one (`expected_frame_id`; "": the first body transform's; None: no check) are dropped and
    counted, as the live node drops them."""
    check_frame = expected_frame_id is not None
    frame = expected_frame_id or None
    body_names = set(scene.tracked_bodies)
    columns: dict[str, list[list[float]]] = {b: [] for b in scene.tracked_bodies}
    receive_of: dict[str, list[int]] = {b: [] for b in scene.tracked_bodies}
    receive = receive_seconds(raw.receive_ns)
    undecodable = 0
    for i, data in enumerate(raw.data):
        try:
            message: Any = typestore.deserialize_cdr(data, raw.msgtype)
        except Exception:  # rosbags raises assorted errors on garbage bytes
            undecodable += 1
            continue
        for transform in message.transforms:
            frame_name = transform.child_frame_id.lstrip("/")
            if frame_name not in body_names:
                report.ignored_frames[frame_name] = report.ignored_frames.get(frame_name, 0) + 1
                continue
            if check_frame and frame is None:
                frame = transform.header.frame_id
            if check_frame and transform.header.frame_id != frame:
                report.bodies[frame_name].messages += 1
                report.bodies[frame_name].dropped_foreign_frame += 1
                continue
            stamp = transform.header.stamp
            if stamps == "receive":
                seconds = float(receive[i])
            elif 0 <= stamp.nanosec < NS_PER_S:
                seconds = float(stamp_seconds(stamp.sec, stamp.nanosec))
            else:
                seconds = np.nan  # dropped as invalid below
            columns[frame_name].append([seconds, *pose_values(transform)])
            receive_of[frame_name].append(raw.receive_ns[i])
    report.frame_id = frame
    if undecodable:
        report.warnings.append(
            f"{report.bag}: {scene.tf_topic}: {undecodable} undecodable messages dropped"
        )
    bodies = {}
    for name, rows in columns.items():
        counts = report.bodies[name]
        table = np.array(rows, dtype=np.float64).reshape(-1, 8)
        counts.messages += len(rows)
        usable = np.ones(len(rows), dtype=bool)
        bodies[name] = pose_candidates(
            table[:, 0].copy(), table[:, 1:], usable, receive_of[name], counts
        )
    return bodies
