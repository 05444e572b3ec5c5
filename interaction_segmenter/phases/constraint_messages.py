"""Serialized `ConstraintArray` messages from core `ConstraintEstimate`s.

Built with rosbags' serializer, so the live node (which publishes the bytes) and `analyze`
(which writes them into results.mcap) produce the same messages.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from interaction_segmenter.common.stamps import scalar_stamp
from interaction_segmenter.common.types import ConstraintEstimate
from interaction_segmenter.io.typestore import MSG_PACKAGE, project_typestore

CONSTRAINT_ARRAY_TYPE = f"{MSG_PACKAGE}/msg/ConstraintArray"


def _time(store: Any, seconds: float) -> Any:
    sec, nanosec = scalar_stamp(seconds)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def constraint_array(
    constraints: Sequence[ConstraintEstimate], assembly_order: Sequence[str], stamp_s: float
) -> Any:
    """A rosbags ConstraintArray message; constraints get assembly_index by time established."""
    store = project_typestore()
    types = store.types
    header_cls = types["std_msgs/msg/Header"]
    ordered = sorted(constraints, key=lambda c: (c.time_established, c.parent, c.child))
    messages = []
    for index, constraint in enumerate(ordered):
        translation = [float(v) for v in constraint.translation]
        rotation = [float(v) for v in constraint.rotation]
        transform = types["geometry_msgs/msg/Transform"](
            translation=types["geometry_msgs/msg/Vector3"](*translation),
            rotation=types["geometry_msgs/msg/Quaternion"](*rotation),
        )
        messages.append(
            types[f"{MSG_PACKAGE}/msg/Constraint"](
                header=header_cls(stamp=_time(store, stamp_s), frame_id=constraint.parent),
                parent=constraint.parent,
                child=constraint.child,
                transform=transform,
                translation_spread=float(constraint.translation_spread),
                rotation_spread=float(constraint.rotation_spread),
                sample_count=int(constraint.sample_count),
                time_established=_time(store, constraint.time_established),
                assembly_index=index,
            )
        )
    return types[CONSTRAINT_ARRAY_TYPE](
        header=header_cls(stamp=_time(store, stamp_s), frame_id=""),
        constraints=messages,
        assembly_order=list(assembly_order),
    )


def constraint_array_bytes(
    constraints: Sequence[ConstraintEstimate], assembly_order: Sequence[str], stamp_s: float
) -> bytes:
    message = constraint_array(constraints, assembly_order, stamp_s)
    return bytes(project_typestore().serialize_cdr(message, CONSTRAINT_ARRAY_TYPE))


TRANSITION_TYPE = f"{MSG_PACKAGE}/msg/PhaseTransition"


def transition_bytes(
    kind: int, a: str, b: str, start: bool, confirmed: bool, dated_s: float, detected_s: float
) -> bytes:
    """A serialized `PhaseTransition` (see its .msg): stamped with the detection time."""
    store = project_typestore()
    types = store.types
    message = types[TRANSITION_TYPE](
        header=types["std_msgs/msg/Header"](stamp=_time(store, detected_s), frame_id=""),
        kind=kind,
        a=a,
        b=b,
        start=start,
        confirmed=confirmed,
        dated=_time(store, dated_s),
        latency_s=float(detected_s - dated_s),
    )
    return bytes(store.serialize_cdr(message, TRANSITION_TYPE))
