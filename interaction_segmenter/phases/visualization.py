"""What Foxglove (or RViz) draws of a run: poses, tf, markers, and the constraints as tf frames.

`analyze` writes these into results.mcap (`results_bag`); the live node publishes the
constraint transforms on /tf_static (`constraint_tf_bytes`). Messages of a fixed layout (a
body's pose, the bodies' transforms, the markers of one set of active pairs) are built in bulk
with `io.cdr_template.FixedLayout`; the few others (constraints) with rosbags directly.

Conventions
-----------
* World frame: the frame_id of the input poses (``world`` when the bag does not say).
* ``/tf``: one ``TransformStamped`` per body seen in the frame, world -> body name.
* Constraints: one transform per constraint, parent -> ``PARENT/constraint/CHILD`` (the pose
  of the child in the parent's frame), all current ones in each message (the tf_static
  convention: every message holds the full set, re-sent when it changes).
* Markers (``visualization_msgs/MarkerArray``):
  - bodies: a sphere per finger, a cube per object, in the body's own frame (frame-locked,
    so tf moves them), namespace ``bodies``;
  - active pairs: a line between the two bodies in the world frame, namespaces
    ``finger_object`` (thin, orange), ``hand_object`` (from the hand's finger centroid, red),
    ``object_object`` (blue); ADD on every frame the pair is active, DELETE on the frame it
    ends, and a lifetime of `PAIR_LIFETIME_S` so that a viewer that jumps in time does not
    keep a stale line;
  - constraints: an arrow from the parent's origin to the constrained child position, the
    constrained pose's axes and a label, in the parent's frame (frame-locked), after a
    DELETEALL so that the set shown is the current one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from interaction_segmenter.common.stamps import scalar_stamp
from interaction_segmenter.common.types import ConstraintEstimate, Scene
from interaction_segmenter.io.cdr_template import FixedLayout
from interaction_segmenter.io.typestore import project_typestore

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
POSE = "geometry_msgs/msg/Pose"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
DEFAULT_WORLD_FRAME = "world"

# Marker constants (visualization_msgs/Marker).
ARROW, CUBE, SPHERE, LINE_LIST, TEXT = 0, 1, 2, 5, 9
ADD, DELETE, DELETEALL = 0, 2, 3

PAIR_LIFETIME_S = 0.5
BODY_NAMESPACE = "bodies"
CONSTRAINT_NAMESPACE = "constraints"
FINGER_SIZE_M = 0.015
OBJECT_SIZE_M = 0.04
AXIS_LENGTH_M = 0.05
PAIR_STYLE = {  # namespace -> (line width m, RGBA)
    "finger_object": (0.003, (1.0, 0.6, 0.0, 1.0)),
    "hand_object": (0.008, (0.9, 0.1, 0.1, 1.0)),
    "object_object": (0.008, (0.1, 0.5, 1.0, 1.0)),
}
_HAND_COLOURS = ((0.95, 0.75, 0.2, 1.0), (0.3, 0.8, 0.5, 1.0), (0.8, 0.4, 0.9, 1.0))
_OBJECT_COLOUR = (0.6, 0.6, 0.65, 0.9)
_TIME_FIELDS = {"sec": "<i4", "nanosec": "<u4"}

_T = project_typestore().types


def constraint_frame(parent: str, child: str) -> str:
    """The tf frame of a constraint: where `child` sits when attached to `parent`."""
    return f"{parent}/constraint/{child}"


def _time(sec: Any = 0, nanosec: Any = 0) -> Any:
    return _T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _header(frame_id: str, sec: Any = 0, nanosec: Any = 0) -> Any:
    return _T["std_msgs/msg/Header"](stamp=_time(sec, nanosec), frame_id=frame_id)


def _stamp_header(frame_id: str, stamp_s: float) -> Any:
    return _header(frame_id, *scalar_stamp(stamp_s))


def _point(x: Any, y: Any, z: Any) -> Any:
    return _T["geometry_msgs/msg/Point"](x=x, y=y, z=z)


def _quaternion(x: Any, y: Any, z: Any, w: Any) -> Any:
    return _T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def _colour(rgba: Sequence[float]) -> Any:
    return _T["std_msgs/msg/ColorRGBA"](*[float(c) for c in rgba])


def _marker(header: Any, ns: str, marker_id: int, **fields: Any) -> Any:
    """A Marker with every field at its neutral value unless given."""
    empty = np.zeros(0, dtype=np.uint8)
    lifetime_s = float(fields.pop("lifetime_s", 0.0))
    sec, nanosec = scalar_stamp(lifetime_s)
    values: dict[str, Any] = {
        "type": SPHERE,
        "action": ADD,
        "pose": _T["geometry_msgs/msg/Pose"](
            position=_point(0.0, 0.0, 0.0), orientation=_quaternion(0.0, 0.0, 0.0, 1.0)
        ),
        "scale": _T["geometry_msgs/msg/Vector3"](1.0, 1.0, 1.0),
        "color": _colour((1.0, 1.0, 1.0, 1.0)),
        "lifetime": _T["builtin_interfaces/msg/Duration"](sec=sec, nanosec=nanosec),
        "frame_locked": False,
        "points": [],
        "colors": [],
        "texture_resource": "",
        "texture": _T["sensor_msgs/msg/CompressedImage"](header=_header(""), format="", data=empty),
        "uv_coordinates": [],
        "text": "",
        "mesh_resource": "",
        "mesh_file": _T["visualization_msgs/msg/MeshFile"](filename="", data=empty),
        "mesh_use_embedded_materials": False,
    }
    values.update(fields)
    return _T["visualization_msgs/msg/Marker"](header=header, ns=ns, id=marker_id, **values)


# --- poses and tf -------------------------------------------------------------------------


def pose_layout(frame_id: str) -> FixedLayout:
    """PoseStamped in `frame_id`: fields sec, nanosec, position (3), orientation (4: x y z w)."""

    def build(v: Mapping[str, Any]) -> Any:
        p, q = v["position"], v["orientation"]
        return _T[POSE_STAMPED](
            header=_header(frame_id, v["sec"], v["nanosec"]),
            pose=_T["geometry_msgs/msg/Pose"](
                position=_point(p, p, p), orientation=_quaternion(q, q, q, q)
            ),
        )

    return FixedLayout(
        POSE_STAMPED, build, {**_TIME_FIELDS, "position": "<f8", "orientation": "<f8"}
    )


def transform_layout(frame_id: str, child: str) -> FixedLayout:
    """TransformStamped `frame_id` -> `child` (the scene's pose_type TransformStamped): fields
    sec, nanosec, position (3: the translation), orientation (4)."""

    def build(v: Mapping[str, Any]) -> Any:
        p, q = v["position"], v["orientation"]
        return _T[TRANSFORM_STAMPED](
            header=_header(frame_id, v["sec"], v["nanosec"]),
            child_frame_id=child,
            transform=_T["geometry_msgs/msg/Transform"](
                translation=_T["geometry_msgs/msg/Vector3"](p, p, p),
                rotation=_quaternion(q, q, q, q),
            ),
        )

    return FixedLayout(
        TRANSFORM_STAMPED, build, {**_TIME_FIELDS, "position": "<f8", "orientation": "<f8"}
    )


def bare_pose_layout() -> FixedLayout:
    """geometry_msgs/Pose (the scene's pose_type Pose: no header, the log time is its stamp):
    fields position (3), orientation (4); sec and nanosec have no slot."""

    def build(v: Mapping[str, Any]) -> Any:
        p, q = v["position"], v["orientation"]
        return _T[POSE](position=_point(p, p, p), orientation=_quaternion(q, q, q, q))

    return FixedLayout(POSE, build, {**_TIME_FIELDS, "position": "<f8", "orientation": "<f8"})


def input_pose_layout(msgtype: str, frame_id: str, body: str) -> FixedLayout:
    """The layout of a body's input poses in the scene's pose message type."""
    if msgtype == POSE_STAMPED:
        return pose_layout(frame_id)
    if msgtype == TRANSFORM_STAMPED:
        return transform_layout(frame_id, body)
    if msgtype == POSE:
        return bare_pose_layout()
    raise ValueError(f"no pose layout for {msgtype}")


def tf_layout(frame_id: str, children: Sequence[str]) -> FixedLayout:
    """TFMessage with one transform `frame_id` -> child per child: fields sec, nanosec (one
    slot per transform), translation (3 per transform), rotation (4 per transform)."""

    def build(v: Mapping[str, Any]) -> Any:
        t, r = v["translation"], v["rotation"]
        transforms = [
            _T["geometry_msgs/msg/TransformStamped"](
                header=_header(frame_id, v["sec"], v["nanosec"]),
                child_frame_id=child,
                transform=_T["geometry_msgs/msg/Transform"](
                    translation=_T["geometry_msgs/msg/Vector3"](t, t, t),
                    rotation=_quaternion(r, r, r, r),
                ),
            )
            for child in children
        ]
        return _T[TF_MESSAGE](transforms=transforms)

    return FixedLayout(TF_MESSAGE, build, {**_TIME_FIELDS, "translation": "<f8", "rotation": "<f8"})


# --- markers ------------------------------------------------------------------------------


@dataclass(frozen=True)
class PairMarker:
    """The line of one pair: namespace (its kind) and id (its index among that kind)."""

    ns: str
    id: int


def pair_marker_layout(
    frame_id: str, added: Sequence[PairMarker], deleted: Sequence[PairMarker]
) -> FixedLayout:
    """MarkerArray: a line per added pair, a DELETE per deleted one. Fields sec, nanosec (one
    slot per marker) and points (6 per added pair: start x y z, end x y z, world frame)."""

    def build(v: Mapping[str, Any]) -> Any:
        header = _header(frame_id, v["sec"], v["nanosec"])
        p = v["points"]
        markers = []
        for pair in added:
            width, rgba = PAIR_STYLE[pair.ns]
            markers.append(
                _marker(
                    header,
                    pair.ns,
                    pair.id,
                    type=LINE_LIST,
                    scale=_T["geometry_msgs/msg/Vector3"](width, 0.0, 0.0),
                    color=_colour(rgba),
                    points=[_point(p, p, p), _point(p, p, p)],
                    lifetime_s=PAIR_LIFETIME_S,
                )
            )
        for pair in deleted:
            markers.append(_marker(header, pair.ns, pair.id, action=DELETE))
        return _T[MARKER_ARRAY](markers=markers)

    return FixedLayout(MARKER_ARRAY, build, {**_TIME_FIELDS, "points": "<f8"})


def body_marker_layout(scene: Scene, bodies: Sequence[str]) -> FixedLayout:
    """MarkerArray of a shape per body in the body's frame (frame-locked); fields sec,
    nanosec. Fingers are spheres coloured by hand, other bodies cubes."""
    hand_of = {f: h for h, fingers in scene.hands.items() for f in fingers}
    hands = list(scene.hands)

    def build(v: Mapping[str, Any]) -> Any:
        markers = []
        for index, body in enumerate(bodies):
            finger = body in hand_of
            size = FINGER_SIZE_M if finger else OBJECT_SIZE_M
            colour = (
                _HAND_COLOURS[hands.index(hand_of[body]) % len(_HAND_COLOURS)]
                if finger
                else _OBJECT_COLOUR
            )
            markers.append(
                _marker(
                    _header(body, v["sec"], v["nanosec"]),
                    BODY_NAMESPACE,
                    index,
                    type=SPHERE if finger else CUBE,
                    scale=_T["geometry_msgs/msg/Vector3"](size, size, size),
                    color=_colour(colour),
                    frame_locked=True,
                )
            )
        return _T[MARKER_ARRAY](markers=markers)

    return FixedLayout(MARKER_ARRAY, build, dict(_TIME_FIELDS))


def constraint_marker_array(constraints: Sequence[ConstraintEstimate], stamp_s: float) -> Any:
    """DELETEALL, then per constraint an arrow, the constrained pose's axes and a label."""
    markers = [_marker(_stamp_header("", stamp_s), CONSTRAINT_NAMESPACE, 0, action=DELETEALL)]
    axes = [(1.0, 0.0, 0.0, 1.0), (0.0, 0.8, 0.0, 1.0), (0.0, 0.3, 1.0, 1.0)]
    for index, c in enumerate(_ordered(constraints)):
        header = _stamp_header(c.parent, stamp_s)
        t = [float(v) for v in c.translation]
        pose = _T["geometry_msgs/msg/Pose"](
            position=_point(*t), orientation=_quaternion(*[float(v) for v in c.rotation])
        )
        common = {"frame_locked": True}
        markers.append(
            _marker(
                header,
                CONSTRAINT_NAMESPACE,
                3 * index + 1,
                type=ARROW,
                points=[_point(0.0, 0.0, 0.0), _point(*t)],
                scale=_T["geometry_msgs/msg/Vector3"](0.004, 0.008, 0.01),
                color=_colour((1.0, 0.9, 0.2, 1.0)),
                **common,
            )
        )
        ends = [_point(0.0, 0.0, 0.0) for _ in range(6)]
        for axis in range(3):
            ends[2 * axis + 1] = _point(*(AXIS_LENGTH_M if k == axis else 0.0 for k in range(3)))
        markers.append(
            _marker(
                header,
                CONSTRAINT_NAMESPACE,
                3 * index + 2,
                type=LINE_LIST,
                pose=pose,
                points=ends,
                colors=[_colour(rgba) for rgba in axes for _ in range(2)],
                scale=_T["geometry_msgs/msg/Vector3"](0.003, 0.0, 0.0),
                **common,
            )
        )
        markers.append(
            _marker(
                header,
                CONSTRAINT_NAMESPACE,
                3 * index + 3,
                type=TEXT,
                pose=pose,
                text=f"{c.child} on {c.parent}",
                scale=_T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.02),
                color=_colour((1.0, 1.0, 1.0, 1.0)),
                **common,
            )
        )
    return _T[MARKER_ARRAY](markers=markers)


def constraint_marker_bytes(constraints: Sequence[ConstraintEstimate], stamp_s: float) -> bytes:
    message = constraint_marker_array(constraints, stamp_s)
    return bytes(project_typestore().serialize_cdr(message, MARKER_ARRAY))


# --- constraints as tf --------------------------------------------------------------------


def _ordered(constraints: Sequence[ConstraintEstimate]) -> list[ConstraintEstimate]:
    # The order of ConstraintArray (constraint_messages): by time established, then names.
    return sorted(constraints, key=lambda c: (c.time_established, c.parent, c.child))


def constraint_transforms(constraints: Sequence[ConstraintEstimate], stamp_s: float) -> Any:
    """TFMessage: parent -> PARENT/constraint/CHILD for every constraint (tf_static style)."""
    transforms = [
        _T["geometry_msgs/msg/TransformStamped"](
            header=_stamp_header(c.parent, stamp_s),
            child_frame_id=constraint_frame(c.parent, c.child),
            transform=_T["geometry_msgs/msg/Transform"](
                translation=_T["geometry_msgs/msg/Vector3"](*[float(v) for v in c.translation]),
                rotation=_quaternion(*[float(v) for v in c.rotation]),
            ),
        )
        for c in _ordered(constraints)
    ]
    return _T[TF_MESSAGE](transforms=transforms)


def constraint_tf_bytes(constraints: Sequence[ConstraintEstimate], stamp_s: float) -> bytes:
    """Serialized `constraint_transforms` (what the node publishes on /tf_static)."""
    message = constraint_transforms(constraints, stamp_s)
    return bytes(project_typestore().serialize_cdr(message, TF_MESSAGE))
