"""Scene files (YAML): which bodies a recording tracks and on which topics.

API
---
``load_scene(path) -> Scene``
    Read and validate a scene file. Every error is a `FileFormatError` whose message names the
    file and the field (``scene.yaml: hands.right_hand: expected a list of body names``);
    malformed YAML names the line and column. Unknown keys are tolerated, because scene files
    are shared with other tools: each one issues a `FileFormatWarning`.
``read_scene(path) -> (Scene, list[str])``
    The same, but returns the warnings (one string per unknown key) instead of issuing them.
``parse_scene(data, source) -> (Scene, list[str])``
    Validate an already parsed mapping; `source` is the name used in messages.
``save_scene(scene, path)``
    Write a scene file that `load_scene` reads back to an equal `Scene`.
``scene_next_to(bag) -> Path``
    The scene file of a bag when none is given (`run`, `analyze`, the launch file alike).

Format
------
.. code-block:: yaml

    rate_hz: 120                          # nominal frame rate of the frame clock, > 0
    pose_topic: "/mocap/{body}/pose"      # one pose topic per body (natnet: "/{body}/pose_stamped")
    pose_type: PoseStamped                # optional: or TransformStamped, or Pose (no header:
                                          #   stamped at arrival) (geometry_msgs)
    hands:                                # optional; hand name -> its finger bodies
      right_hand: [right_thumb, right_index, right_middle]
    objects: [long_side_1, handle]        # optional; at least one body overall
    tf_topic: /tf                         # optional: poses as tf2_msgs/TFMessage instead
    wrench_topic: /ft/wrench              # optional streams (geometry_msgs/WrenchStamped,
    tactile_topic: /tactile               #   std_msgs/Float32MultiArray,
    joint_state_topic: /glove/joints      #   sensor_msgs/JointState)
    body_topics: {ee: /ee/pose}           # optional: per-body pose topic overriding pose_topic
    glove_body: hand                      # optional: the tracked body wearing the data glove
    end_effector: ee                      # optional: the robot's end-effector body
    markers: {right_hand: point, cup: rigid}  # optional: `point` for bodies tracked as one
                                          #   marker (position only; a hand: all its fingers);
                                          #   `rigid` (the default) for rigid bodies

``glove_body`` and ``end_effector`` need not be listed in ``objects``: they are tracked (their
poses are read) without forming interaction pairs. ``body_topics`` may name any tracked body.
A ``point`` body's orientation is never used: the interaction features that need it carry no
evidence, and its relative position is taken in the other body's frame (`phases.layout`).

A name may appear only once among hands, fingers and objects: phases and constraints refer to
bodies and hands by name, so a duplicate would be ambiguous.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Hashable, Mapping
from pathlib import Path
from typing import Any

import yaml

from interaction_segmenter.common.errors import (
    FileFormatError,
    UserFacingError,
    field_error,
    issue_warnings,
    read_text_file,
)
from interaction_segmenter.common.types import POSE_TYPES, Scene
from interaction_segmenter.io.outputs import write_text_atomic

ROS_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 10_000.0  # a frame clock beyond this is a typo (1e9 Hz would allocate TiBs)
MAX_BODIES = 1000
KNOWN_KEYS = (
    "rate_hz",
    "pose_topic",
    "hands",
    "objects",
    "wrench_topic",
    "tactile_topic",
    "joint_state_topic",
    "tf_topic",
    "body_topics",
    "glove_body",
    "end_effector",
    "pose_type",
    "markers",
)
MARKER_KINDS = ("rigid", "point")
NO_PAIRS = "the scene has no pair of bodies for interaction phases"
OPTIONAL_TOPIC_KEYS = ("wrench_topic", "tactile_topic", "joint_state_topic", "tf_topic")


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects a key given twice in one mapping.

    PyYAML silently keeps the last value of a duplicated key; in a scene file that would hide
    a hand defined twice, so we treat it as an error (with its line).
    """


def _construct_mapping_without_duplicates(
    loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False
) -> dict[Hashable, Any]:
    seen: set[Hashable] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} appears twice", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping_without_duplicates
)


def load_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file whose top level must be a mapping; errors name file, line, column."""
    source = str(path)
    text = read_text_file(path)
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # a SafeLoader: builds plain data only
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise FileFormatError(
            f"{source}: malformed YAML: {where}{error.problem or error.context}"
        ) from error
    except yaml.YAMLError as error:
        raise FileFormatError(f"{source}: malformed YAML: {error}") from error
    if data is None:
        raise FileFormatError(f"{source}: empty file (expected a mapping of scene keys)")
    if not isinstance(data, dict):
        raise FileFormatError(
            f"{source}: expected a mapping of scene keys at the top level, "
            f"got {type(data).__name__}"
        )
    return data


def _body_name(value: object, source: str, field_path: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise field_error(source, field_path, f"expected a non-empty body name, got {value!r}")
    if value != value.strip() or any(c.isspace() for c in value):
        raise field_error(source, field_path, f"body name {value!r} contains white space")
    if not ROS_NAME_TOKEN.fullmatch(value):
        shown = value if len(value) <= 40 else value[:40] + "..."
        raise field_error(
            source,
            field_path,
            f"body name {shown!r} is not a valid ROS name token (a letter or _, then letters, "
            "digits or _): it becomes part of a topic name",
        )
    return value


def _body_list(value: object, source: str, field_path: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise field_error(source, field_path, "expected a list of body names")
    return tuple(_body_name(v, source, f"{field_path}[{i}]") for i, v in enumerate(value))


# A ROS 2 topic name (relative, absolute or private), after "{body}" is filled in: tokens of
# letters, digits and _ that do not start with a digit, joined by single slashes. rclpy
# raises InvalidTopicNameException (a traceback) on anything else, so it is refused here,
# where the live node and the offline reader both read the scene.
TOPIC_NAME = re.compile(r"(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def _topic(value: object, source: str, field_path: str, check_name: bool = True) -> str:
    if not isinstance(value, str) or not value.strip():
        raise field_error(source, field_path, f"expected a topic name, got {value!r}")
    if check_name:
        _check_topic_name(value, source, field_path)
    return value


def _check_topic_name(value: str, source: str, field_path: str) -> None:
    example = value.replace("{body}", "body")
    if not TOPIC_NAME.fullmatch(example):
        raise field_error(
            source,
            field_path,
            f"{value!r} is not a valid ROS topic name (tokens of letters, digits and _, not "
            "starting with a digit, joined by single '/'; no '..', '//' or trailing '/')",
        )


def _unknown_key_note(source: str, key: object) -> str:
    close = difflib.get_close_matches(str(key), KNOWN_KEYS, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"{source}: {key}: unknown key ignored{hint}"


def _number(value: object, source: str, field_path: str) -> float:
    if isinstance(value, str):
        try:  # YAML 1.1 reads 1.0e9 (no sign in the exponent) as a string
            float(value)
        except ValueError:
            pass
        else:
            raise field_error(
                source,
                field_path,
                f"expected a number, got the string {value!r} (YAML 1.1 needs a sign in the "
                "exponent, e.g. 1.0e+9, or write it without quotes and exponent)",
            )
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise field_error(source, field_path, f"expected a number, got {value!r}")
    return float(value)


def parse_scene(data: Mapping[str, Any], source: str) -> tuple[Scene, list[str]]:
    """Validate a parsed scene mapping; returns the scene and one warning per unknown key."""
    notes = [_unknown_key_note(source, key) for key in data if key not in KNOWN_KEYS]

    if "rate_hz" not in data:
        raise field_error(source, "rate_hz", "missing (the nominal frame rate in Hz)")
    rate = _number(data["rate_hz"], source, "rate_hz")
    if not math.isfinite(rate) or not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise field_error(
            source,
            "rate_hz",
            f"must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, got {data['rate_hz']!r}",
        )

    if "pose_topic" not in data:
        raise field_error(source, "pose_topic", 'missing (e.g. "/mocap/{body}/pose")')
    pose_topic = _topic(data["pose_topic"], source, "pose_topic", check_name=False)
    if "{body}" not in pose_topic:
        raise field_error(source, "pose_topic", f'{pose_topic!r} must contain "{{body}}"')
    try:
        pose_topic.format(body="x")
    except (KeyError, IndexError, ValueError) as error:
        raise field_error(
            source, "pose_topic", f'{pose_topic!r}: only the placeholder "{{body}}" is allowed'
        ) from error
    _check_topic_name(pose_topic, source, "pose_topic")

    hands_data = data.get("hands") or {}
    if not isinstance(hands_data, dict):
        raise field_error(source, "hands", "expected a mapping hand name -> list of finger bodies")
    hands: dict[str, tuple[str, ...]] = {}
    for hand, fingers in hands_data.items():
        hand_name = _body_name(hand, source, f"hands.{hand}")
        hands[hand_name] = _body_list(fingers, source, f"hands.{hand_name}")
        if not hands[hand_name]:
            raise field_error(source, f"hands.{hand_name}", "a hand needs at least one finger")

    objects_data = data.get("objects")
    objects = () if objects_data is None else _body_list(objects_data, source, "objects")

    # Hands, fingers and objects share one name space (phases name hands and bodies alike).
    first_use: dict[str, str] = {}
    uses = [(hand, f"hands.{hand}") for hand in hands]
    uses += [
        (finger, f"hands.{hand}[{i}]")
        for hand, fingers in hands.items()
        for i, finger in enumerate(fingers)
    ]
    uses += [(name, f"objects[{i}]") for i, name in enumerate(objects)]
    for name, field_path in uses:
        if name in first_use:
            raise field_error(
                source, field_path, f"{name!r} is named twice (first at {first_use[name]})"
            )
        first_use[name] = field_path
    if len(first_use) > MAX_BODIES:
        raise field_error(
            source, "objects", f"{len(first_use)} names: at most {MAX_BODIES} bodies and hands"
        )

    topics: dict[str, str | None] = {}
    for key in OPTIONAL_TOPIC_KEYS:
        value = data.get(key)
        topics[key] = None if value is None else _topic(value, source, key)

    special: dict[str, str | None] = {}
    for key in ("glove_body", "end_effector"):
        value = data.get(key)
        special[key] = None if value is None else _body_name(value, source, key)
        if special[key] is not None and special[key] in hands:
            raise field_error(source, key, f"{special[key]!r} is a hand, not a tracked body")
    tracked = {*first_use, *(b for b in special.values() if b)}
    if not tracked:
        # A kinesthetic scene may name only the end effector: the world is then the only
        # reference frame.
        raise field_error(source, "objects", "the scene names no body (no hands, no objects)")
    body_topics_data = data.get("body_topics") or {}
    if not isinstance(body_topics_data, dict):
        raise field_error(source, "body_topics", "expected a mapping body name -> topic")
    body_topics: dict[str, str] = {}
    for body, topic in body_topics_data.items():
        name = _body_name(body, source, f"body_topics.{body}")
        if name not in tracked or name in hands:
            raise field_error(
                source, f"body_topics.{name}", f"{name!r} is not a tracked body of the scene"
            )
        body_topics[name] = _topic(topic, source, f"body_topics.{name}")

    pose_type = data.get("pose_type", "PoseStamped")
    if not isinstance(pose_type, str) or pose_type not in POSE_TYPES:
        close = difflib.get_close_matches(str(pose_type), list(POSE_TYPES), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise field_error(
            source,
            "pose_type",
            f"{pose_type!r} is not a pose message type; expected one of "
            f"{', '.join(POSE_TYPES)}{hint}",
        )
    if topics["tf_topic"] and "pose_type" in data:
        raise field_error(
            source,
            "pose_type",
            f"poses come as TFMessage on tf_topic {topics['tf_topic']!r}; pose_type applies "
            "only to per-body pose topics",
        )

    point_bodies = _point_bodies(data.get("markers"), source, hands, tracked)
    scene = Scene(
        rate_hz=float(rate),
        pose_topic=pose_topic,
        hands=hands,
        objects=objects,
        wrench_topic=topics["wrench_topic"],
        tactile_topic=topics["tactile_topic"],
        joint_state_topic=topics["joint_state_topic"],
        tf_topic=topics["tf_topic"],
        body_topics=body_topics,
        glove_body=special["glove_body"],
        end_effector=special["end_effector"],
        pose_type=str(pose_type),
        point_bodies=point_bodies,
    )
    for_other_methods = scene.glove_body or scene.end_effector or scene.joint_state_topic
    no_pairs = not (scene.fingers and scene.objects) and len(scene.objects) < 2
    if no_pairs and not (for_other_methods or scene.wrench_topic):
        notes.append(f"{source}: {NO_PAIRS} (it needs a finger and an object, or two objects)")
    return scene, notes


def _point_bodies(
    value: object, source: str, hands: Mapping[str, tuple[str, ...]], tracked: set[str]
) -> tuple[str, ...]:
    """The bodies `markers:` marks as `point` (a hand's entry stands for all its fingers),
    in the order they are named."""
    if value is None:
        return ()
    if not isinstance(value, dict):
        raise field_error(
            source, "markers", "expected a mapping body (or hand) name -> point or rigid"
        )
    points: dict[str, None] = {}
    for name, kind in value.items():
        body = _body_name(name, source, f"markers.{name}")
        if kind not in MARKER_KINDS:
            raise field_error(
                source,
                f"markers.{body}",
                f"expected one of {', '.join(MARKER_KINDS)}, got {kind!r}",
            )
        if body not in tracked and body not in hands:
            raise field_error(
                source, f"markers.{body}", f"{body!r} is not a body or hand of the scene"
            )
        if kind == "point":
            points.update(dict.fromkeys(hands.get(body, (body,))))
    return tuple(points)


def read_scene(path: str | Path) -> tuple[Scene, list[str]]:
    """Load a scene file; return it with the warnings instead of issuing them."""
    return parse_scene(load_yaml_mapping(path), str(path))


def load_scene_for_phases(path: str | Path) -> Scene:
    """`load_scene` for interaction phases: a scene without a pair of bodies is an error
    (naming the keys it ignored, e.g. a misspelt ``objects``), not an empty analysis."""
    scene, notes = read_scene(path)
    issue_warnings([note for note in notes if NO_PAIRS not in note])
    if any(NO_PAIRS in note for note in notes) or not (
        (scene.fingers and scene.objects) or len(scene.objects) >= 2
    ):
        ignored = [note.split(": ", 1)[1] for note in notes if "unknown key ignored" in note]
        hint = f"; {'; '.join(ignored)}" if ignored else ""
        raise FileFormatError(
            f"{path}: {NO_PAIRS} (it needs a finger and an object, or two objects){hint}"
        )
    return scene


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file; unknown keys issue a `FileFormatWarning` each."""
    scene, notes = read_scene(path)
    issue_warnings(notes)
    return scene


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The scene as the mapping written to a file (optional topics only when set)."""
    # Plain python types only: yaml.safe_dump refuses numpy scalars (e.g. an np.float64 rate).
    rate_hz = float(scene.rate_hz)
    data: dict[str, Any] = {
        "rate_hz": int(rate_hz) if rate_hz.is_integer() else rate_hz,
        "pose_topic": str(scene.pose_topic),
        "hands": {str(hand): [str(f) for f in fingers] for hand, fingers in scene.hands.items()},
        "objects": [str(name) for name in scene.objects],
    }
    for key in (*OPTIONAL_TOPIC_KEYS, "glove_body", "end_effector"):
        value = getattr(scene, key)
        if value is not None:
            data[key] = str(value)
    if scene.body_topics:
        data["body_topics"] = {str(b): str(t) for b, t in scene.body_topics.items()}
    if scene.pose_type != "PoseStamped":
        data["pose_type"] = scene.pose_type
    if scene.point_bodies:
        data["markers"] = {str(b): "point" for b in scene.point_bodies}
    return data


def save_scene(scene: Scene, path: str | Path) -> None:
    """Write `scene` as YAML (validated first, so we never write a file we cannot read)."""
    data = scene_to_dict(scene)
    parse_scene(data, str(path))
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)
    write_text_atomic(path, text)


def scene_next_to(bag: Path) -> Path:
    """The scene file next to a bag: NAME.scene.yaml beside it (as `simulate` writes them),
    scene.yaml inside a bag folder, or scene.yaml beside the bag. A `UserFacingError` names
    what was looked for (or that the bag itself does not exist)."""
    if not bag.exists():
        raise UserFacingError(f"{bag}: no such bag (file or directory)")
    name = bag.stem if bag.is_file() else bag.name
    candidates = [bag.parent / f"{name}.scene.yaml"]
    if bag.is_dir():
        candidates.append(bag / "scene.yaml")
    candidates.append(bag.parent / "scene.yaml")
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise UserFacingError(
        f"{bag}: no --scene given and no scene file next to the bag (looked for "
        f"{', '.join(str(c) for c in candidates)})"
    )
