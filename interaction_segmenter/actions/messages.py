"""`ActionSegmentArray` messages (rosbags types: segments.mcap; the node builds rclpy ones)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rosbags.rosbag2 import StoragePlugin, Writer

from interaction_segmenter.actions.layers import Segment
from interaction_segmenter.io.outputs import build_dir_atomic
from interaction_segmenter.io.typestore import project_typestore

ACTION_SEGMENT_ARRAY = "interaction_segmenter_msgs/msg/ActionSegmentArray"
ACTION_SEGMENT = "interaction_segmenter_msgs/msg/ActionSegment"
SEGMENTS_TOPIC = "/action_segments"


def _time(types: dict[str, Any], seconds: float) -> Any:
    ns = round(seconds * 1e9)
    return types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def segment_array(stamp: float, segments: list[Segment], times: list[float]) -> Any:
    store = project_typestore()
    types = store.types
    header = types["std_msgs/msg/Header"](stamp=_time(types, stamp), frame_id="")
    return types[ACTION_SEGMENT_ARRAY](
        header=header,
        segments=[
            types[ACTION_SEGMENT](
                header=header,
                start=_time(types, times[s.start]),
                end=_time(types, times[s.end]),
                start_frame=s.start,
                end_frame=s.end,
                layer=s.layer,
                label=s.label,
                confidence=float(s.confidence),
            )
            for s in segments
        ],
    )


def write_segments_bag(
    path: Path, stamp: float, segments: list[Segment], times: list[float]
) -> None:
    """One `ActionSegmentArray` (the final segmentation) on /action_segments at ``stamp``."""
    store = project_typestore()
    message = segment_array(stamp, segments, times)
    data = bytes(store.serialize_cdr(message, ACTION_SEGMENT_ARRAY))

    def build(folder: Path) -> None:
        with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connection = writer.add_connection(
                SEGMENTS_TOPIC, ACTION_SEGMENT_ARRAY, typestore=store
            )
            writer.write(connection, round(stamp * 1e9), data)

    build_dir_atomic(path, build)  # replaces an earlier bag only when complete
