"""Poses, tf and markers of a run (phases.visualization): the bytes rosbags would write."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from interaction_segmenter.common.stamps import seconds_to_stamp
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.visualization import (
    PairMarker,
    body_marker_layout,
    pair_marker_layout,
    pose_layout,
    tf_layout,
)

STORE = project_typestore()
T = STORE.types
RNG = np.random.default_rng(7)


def serialized(message: Any, msgtype: str) -> bytes:
    return bytes(STORE.serialize_cdr(message, msgtype))


def stamps(n: int) -> tuple[np.ndarray, np.ndarray]:
    return seconds_to_stamp(1.7e9 + RNG.uniform(0, 600, n))


def test_pose_layout_equals_rosbags_for_random_values() -> None:
    n = 50
    sec, nanosec = stamps(n)
    position = RNG.normal(size=(n, 3))
    orientation = RNG.normal(size=(n, 4))
    rows = pose_layout("lab").encode(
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


@pytest.mark.parametrize("children", [["a"], ["thumb", "box_with_a_long_name", "c"]])
def test_tf_messages_equal_rosbags_for_random_values(children: list[str]) -> None:
    n, m = 20, len(children)
    sec, nanosec = stamps(n)
    translation = RNG.normal(size=(n, 3 * m))
    rotation = RNG.normal(size=(n, 4 * m))
    rows = tf_layout("world", children).encode(
        {"sec": sec, "nanosec": nanosec, "translation": translation, "rotation": rotation}
    )
    for k in range(n):
        transforms = [
            T["geometry_msgs/msg/TransformStamped"](
                header=T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](int(sec[k]), int(nanosec[k])),
                    frame_id="world",
                ),
                child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](*translation[k, 3 * j : 3 * j + 3]),
                    rotation=T["geometry_msgs/msg/Quaternion"](*rotation[k, 4 * j : 4 * j + 4]),
                ),
            )
            for j, child in enumerate(children)
        ]
        message = T["tf2_msgs/msg/TFMessage"](transforms=transforms)
        assert rows[k].tobytes() == serialized(message, "tf2_msgs/msg/TFMessage")


def test_pair_markers_equal_rosbags_with_the_values_put_in() -> None:
    added = [PairMarker("finger_object", 3), PairMarker("object_object", 0)]
    deleted = [PairMarker("hand_object", 1)]
    layout = pair_marker_layout("world", added, deleted)
    n = 10
    sec, nanosec = stamps(n)
    points = RNG.normal(size=(n, 12))
    rows = layout.encode({"sec": sec, "nanosec": nanosec, "points": points})
    store_cls = STORE.types["visualization_msgs/msg/MarkerArray"]
    for k in range(n):
        decoded = STORE.deserialize_cdr(rows[k].tobytes(), "visualization_msgs/msg/MarkerArray")
        assert isinstance(decoded, store_cls)
        kinds = [(m.ns, m.id, m.action) for m in decoded.markers]
        assert kinds == [("finger_object", 3, 0), ("object_object", 0, 0), ("hand_object", 1, 2)]
        for m in decoded.markers:
            assert (m.header.stamp.sec, m.header.stamp.nanosec) == (sec[k], nanosec[k])
        got = [[p.x, p.y, p.z] for m in decoded.markers[:2] for p in m.points]
        np.testing.assert_array_equal(np.ravel(got), points[k])
        # Re-serializing what was decoded gives the same bytes: the template is valid CDR.
        assert serialized(decoded, "visualization_msgs/msg/MarkerArray") == rows[k].tobytes()


def test_body_markers_only_vary_in_their_stamps() -> None:
    scene = Scene(120.0, "/m/{body}", hands={"h": ("f1", "f2", "f3")}, objects=("box",))
    layout = body_marker_layout(scene, ("f1", "f2", "f3", "box"))
    rows = layout.encode({"sec": np.array([5, 6]), "nanosec": np.array([7, 999_999_999])})
    for row, stamp in zip(rows, [(5, 7), (6, 999_999_999)], strict=True):
        decoded = STORE.deserialize_cdr(row.tobytes(), "visualization_msgs/msg/MarkerArray")
        assert [m.header.frame_id for m in decoded.markers] == ["f1", "f2", "f3", "box"]
        assert all((m.header.stamp.sec, m.header.stamp.nanosec) == stamp for m in decoded.markers)
        assert [m.type for m in decoded.markers] == [2, 2, 2, 1]  # spheres, then a cube
        assert all(m.frame_locked for m in decoded.markers)
