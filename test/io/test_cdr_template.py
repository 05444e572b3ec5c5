"""Bulk CDR encoding from a template: byte-equal to rosbags' serializer for random values."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from interaction_segmenter.common.stamps import seconds_to_stamp
from interaction_segmenter.io.cdr_template import FixedLayout
from interaction_segmenter.io.typestore import project_typestore

STORE = project_typestore()
T = STORE.types
RNG = np.random.default_rng(7)


def serialized(message: Any, msgtype: str) -> bytes:
    return bytes(STORE.serialize_cdr(message, msgtype))


def stamps(n: int) -> tuple[np.ndarray, np.ndarray]:
    return seconds_to_stamp(1.7e9 + RNG.uniform(0, 600, n))


def local_pose_layout(frame_id: str) -> FixedLayout:
    def build(v: Any) -> Any:
        p, q = v["position"], v["orientation"]
        return T["geometry_msgs/msg/PoseStamped"](
            header=T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=v["sec"], nanosec=v["nanosec"]),
                frame_id=frame_id,
            ),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](p, p, p),
                orientation=T["geometry_msgs/msg/Quaternion"](q, q, q, q),
            ),
        )

    fields = {"sec": "<i4", "nanosec": "<u4", "position": "<f8", "orientation": "<f8"}
    return FixedLayout("geometry_msgs/msg/PoseStamped", build, fields)


def test_poses_equal_rosbags_for_random_values() -> None:
    n = 50
    sec, nanosec = stamps(n)
    position = RNG.normal(size=(n, 3))
    orientation = RNG.normal(size=(n, 4))
    rows = local_pose_layout("lab").encode(
        {"sec": sec, "nanosec": nanosec, "position": position, "orientation": orientation}
    )
    for k in range(n):
        message = T["geometry_msgs/msg/PoseStamped"](
            header=T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=int(sec[k]), nanosec=int(nanosec[k])),
                frame_id="lab",
            ),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](*position[k]),
                orientation=T["geometry_msgs/msg/Quaternion"](*orientation[k]),
            ),
        )
        assert rows[k].tobytes() == serialized(message, "geometry_msgs/msg/PoseStamped")


def test_a_field_that_changes_the_size_or_a_wrong_shape_is_refused() -> None:
    def build(values: Any) -> Any:  # the value leaks into a string: not a fixed layout
        return T["std_msgs/msg/String"](data="x" * (1 + int(values["n"] > 0)))

    with pytest.raises(ValueError, match="changes the message size"):
        FixedLayout("std_msgs/msg/String", build, {"n": "<i4"})
    layout = local_pose_layout("w")
    with pytest.raises(ValueError, match="position shape"):
        layout.encode(
            {"sec": [1], "nanosec": [2], "position": np.zeros((1, 2)), "orientation": [[0] * 4]}
        )
