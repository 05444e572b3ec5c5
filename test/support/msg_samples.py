"""One sample value of every interaction_segmenter_msgs type, as plain nested dicts.

The same dicts are turned into rclpy messages (DDS test) and rosbags messages (bag
test), and received messages are turned back into dicts, so a test compares plain
data. Values are exactly representable in the field types (no rounding on the wire).
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

HEADER = {"stamp": {"sec": 1_700_000_123, "nanosec": 456_789_000}, "frame_id": "long_side_1"}

PHASE = {
    "header": HEADER,
    "kind": 1,
    "a": "long_side_1",
    "b": "handle",
    "active": True,
    "probability": 0.8125,
    "observed": True,
}

CONSTRAINT = {
    "header": HEADER,
    "parent": "long_side_1",
    "child": "handle",
    "transform": {
        "translation": {"x": 0.125, "y": -0.03125, "z": 0.5},
        "rotation": {"x": 0.0, "y": 0.0, "z": 0.6, "w": 0.8},
    },
    "translation_spread": 0.00125,
    "rotation_spread": 0.0078125,
    "sample_count": 4321,
    "time_established": {"sec": 1_700_000_100, "nanosec": 250_000_000},
    "assembly_index": 2,
}

SEGMENT = {
    "header": HEADER,
    "start": {"sec": 10, "nanosec": 500_000_000},
    "end": {"sec": 14, "nanosec": 0},
    "start_frame": 315,
    "end_frame": 420,
    "layer": 1,
    "label": "object_1",
    "confidence": 0.875,
}

SAMPLES: dict[str, dict[str, Any]] = {
    "InteractionPhase": PHASE,
    "InteractionPhaseArray": {
        "header": HEADER,
        "frame_index": 98_765,
        "phases": [PHASE, {**PHASE, "kind": 0, "a": "right_index", "active": False}],
    },
    "Constraint": CONSTRAINT,
    "ConstraintArray": {
        "header": HEADER,
        "constraints": [CONSTRAINT, {**CONSTRAINT, "child": "short_side_1", "assembly_index": 3}],
        "assembly_order": ["long_side_1", "handle", "short_side_1"],
    },
    "ActionSegment": SEGMENT,
    "ActionSegmentArray": {"header": HEADER, "segments": [SEGMENT, {**SEGMENT, "layer": 0}]},
    "CartesianStiffness": {
        "header": HEADER,
        "stiffness": [800.0, 800.0, 150.5, 30.0, 30.0, 12.25],
        "damping_ratio": 0.7,
        "reference_object": "bowl",
        "axis_mode": [0, 0, 1, 0, 0, 0],
        "segment_index": 2,
    },
    "PhaseTransition": {
        "header": HEADER,
        "kind": 2,
        "a": "right_hand",
        "b": "handle",
        "start": True,
        "confirmed": True,
        "dated": {"sec": 1_700_000_099, "nanosec": 125_000_000},
        "latency_s": 1.0,
    },
}


# --- rclpy messages ---------------------------------------------------------------


def _rclpy_class(type_string: str) -> Any:
    """'pkg/Name' or 'pkg/msg/Name' -> the generated Python class."""
    parts = type_string.split("/")
    module = importlib.import_module(f"{parts[0]}.msg")
    return getattr(module, parts[-1])


def to_rclpy(type_name: str, values: dict[str, Any]) -> Any:
    cls = _rclpy_class(f"interaction_segmenter_msgs/{type_name}")
    return _fill_rclpy(cls(), values)


def _fill_rclpy(msg: Any, values: dict[str, Any]) -> Any:
    field_types = msg.get_fields_and_field_types()
    for name, value in values.items():
        kind = field_types[name]
        if isinstance(value, dict):
            _fill_rclpy(getattr(msg, name), value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            element = _rclpy_class(kind[len("sequence<") : -1])
            setattr(msg, name, [_fill_rclpy(element(), item) for item in value])
        else:
            setattr(msg, name, value)
    return msg


def from_rclpy(msg: Any) -> Any:
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: from_rclpy(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [from_rclpy(item) for item in msg]
    return msg


# --- rosbags messages -------------------------------------------------------------


def to_rosbags(store: Any, type_name: str, values: dict[str, Any]) -> Any:
    """Build a rosbags message instance of `type_name` (full ROS name) from `values`."""
    _consts, fields = store.fielddefs[type_name]
    cls = store.types[type_name]
    kwargs = {}
    for name, (nodetype, detail) in fields:
        value = values[name]
        if nodetype == 2:  # NAME: nested message
            kwargs[name] = to_rosbags(store, detail, value)
        elif nodetype in (3, 4):  # ARRAY / SEQUENCE
            (inner_type, inner_detail), _length = detail
            if inner_type == 2:
                kwargs[name] = [to_rosbags(store, inner_detail, item) for item in value]
            elif inner_detail[0] == "string":
                kwargs[name] = list(value)
            else:
                kwargs[name] = np.array(value, dtype=_NUMPY_TYPES[inner_detail[0]])
        else:
            kwargs[name] = value
    return cls(**kwargs)


_NUMPY_TYPES = {
    "float64": np.float64,
    "float32": np.float32,
    "uint8": np.uint8,
    "int32": np.int32,
    "uint32": np.uint32,
    "uint64": np.uint64,
}


def from_rosbags(msg: Any) -> Any:
    if hasattr(msg, "__msgtype__"):
        return {
            name: from_rosbags(getattr(msg, name))
            for name in msg.__dataclass_fields__
            if name != "__msgtype__" and not name.isupper()
        }
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [from_rosbags(item) for item in msg]
    return msg
