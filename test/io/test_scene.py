"""Scene files: round trip, and one malformed file per validation error class."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from interaction_segmenter.common.errors import FileFormatError, FileFormatWarning
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import load_scene, read_scene, save_scene

GOOD = """\
rate_hz: 120
pose_topic: "/mocap/{body}/pose"
hands:
  right_hand: [right_thumb, right_index, right_middle]
  left_hand:  [left_thumb, left_index, left_middle]
objects: [long_side_1, short_side_1, handle]
"""


def write(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_design_example_loads(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean file must not warn
        scene = load_scene(write(tmp_path, GOOD))
    assert scene.rate_hz == 120.0
    assert scene.hands["left_hand"] == ("left_thumb", "left_index", "left_middle")
    assert scene.objects == ("long_side_1", "short_side_1", "handle")
    assert scene.bodies[:3] == ("right_thumb", "right_index", "right_middle")
    assert scene.topic_of("handle") == "/mocap/handle/pose"
    assert scene.tf_topic is None and scene.wrench_topic is None


def test_save_then_load_gives_equal_scene(tmp_path: Path) -> None:
    scene = Scene(
        rate_hz=29.97,
        pose_topic="/vrpn/{body}/pose",
        hands={"glove": ("glove_palm",)},
        objects=("grater", "bowl"),
        wrench_topic="/ft/wrench",
        tactile_topic="/tactile",
        joint_state_topic="/glove/joint_states",
        tf_topic="/tf",
    )
    path = tmp_path / "out.yaml"
    save_scene(scene, path)
    assert load_scene(path) == scene
    transforms = Scene(
        rate_hz=120.0,
        pose_topic="/{body}/pose_stamped",
        hands={},
        objects=("a", "b"),
        pose_type="TransformStamped",
    )
    save_scene(transforms, path)
    assert load_scene(path) == transforms
    assert transforms.pose_msgtype == "geometry_msgs/msg/TransformStamped"


def test_unknown_keys_warn_once_each_and_are_counted(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD + "colour: red\nvendor_calibration: {a: 1}\n")
    with pytest.warns(FileFormatWarning) as record:
        scene = load_scene(path)
    messages = sorted(str(w.message) for w in record)
    assert len(messages) == 2
    assert "colour: unknown key" in messages[0] and str(path) in messages[0]
    assert "vendor_calibration" in messages[1]
    assert scene.objects == ("long_side_1", "short_side_1", "handle")
    _, notes = read_scene(path)
    assert len(notes) == 2


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # malformed YAML: file, line and column
        ("rate_hz: 120\nobjects: [a, b\n", r"malformed YAML: line 3"),
        ("rate_hz: 120\nrate_hz: 60\npose_topic: x{body}\nobjects: [a]\n", r"line 2.*twice"),
        ("- just\n- a list\n", r"expected a mapping"),
        ("", r"empty file"),
        # rate_hz
        ("pose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: missing"),
        ("rate_hz: fast\npose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: expected a number"),
        ("rate_hz: true\npose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: expected a number"),
        ("rate_hz: -5\npose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: must be between 1 and"),
        ("rate_hz: .nan\npose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: must be between"),
        (
            "rate_hz: 1e9\npose_topic: '/{body}'\nobjects: [a]\n",
            r"rate_hz: expected a number, got the string '1e9' \(YAML 1.1",
        ),
        (
            "rate_hz: 1.0e+9\npose_topic: '/{body}'\nobjects: [a]\n",
            r"rate_hz: must be between 1 and 10000 Hz",
        ),
        ("rate_hz: 0.5\npose_topic: '/{body}'\nobjects: [a]\n", r"rate_hz: must be between"),
        (
            "rate_hz: 100\npose_topic: '/{body}'\nobjects: [9lives]\n",
            r"objects\[0\]: body name '9lives' is not a valid ROS name",
        ),
        ("rate_hz: 100\npose_topic: '/{body}'\nobjects: [a-b]\n", r"not a valid ROS name"),
        # pose_topic
        ("rate_hz: 1\nobjects: [a]\n", r"pose_topic: missing"),
        ("rate_hz: 1\npose_topic: /mocap/pose\nobjects: [a]\n", r"pose_topic: .*\{body\}"),
        ("rate_hz: 1\npose_topic: '/{body}/{x}'\nobjects: [a]\n", r"pose_topic: .*only"),
        ("rate_hz: 1\npose_topic: 7\nobjects: [a]\n", r"pose_topic: expected a topic"),
        # hands / objects
        (
            "rate_hz: 1\npose_topic: '/{body}'\nhands:\n  right_hand: right_thumb\n",
            r"scene.yaml: hands.right_hand: expected a list of body names",
        ),
        ("rate_hz: 1\npose_topic: '/{body}'\nhands: [a, b]\n", r"hands: expected a mapping"),
        ("rate_hz: 1\npose_topic: '/{body}'\nhands:\n  h: []\n", r"hands.h: .*at least one"),
        ("rate_hz: 1\npose_topic: '/{body}'\nobjects: [a, 3]\n", r"objects\[1\]: expected"),
        ("rate_hz: 1\npose_topic: '/{body}'\nobjects: ['a b']\n", r"objects\[0\]: .*white"),
        ("rate_hz: 1\npose_topic: '/{body}'\nobjects: a\n", r"objects: expected a list"),
        ("rate_hz: 1\npose_topic: '/{body}'\n", r"names no body"),
        # a body named twice (object/object, finger/object, hand/object)
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a, b, a]\n",
            r"objects\[2\]: 'a' is named twice",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nhands: {h: [f1, f2]}\nobjects: [f2]\n",
            r"objects\[0\]: 'f2' is named twice \(first at hands.h\[1\]\)",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nhands: {h: [f1], g: [f1]}\n",
            r"hands.g\[0\]: 'f1' is named twice",
        ),
        ("rate_hz: 1\npose_topic: '/{body}'\nhands: {h: [f1]}\nobjects: [h]\n", r"objects\[0\]"),
        # optional topics
        ("rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\ntf_topic: [x]\n", r"tf_topic: expected"),
        # per-body topics, glove body and end effector
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nbody_topics: [x]\n",
            r"body_topics: expected",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nbody_topics: {zz: /z}\n",
            r"body_topics.zz: 'zz' is not a tracked body",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nglove_body: ''\n",
            r"glove_body: expected",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nhands: {h: [f]}\nend_effector: h\n",
            r"end_effector: 'h' is a hand",
        ),
        # pose message type
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\npose_type: TransformStampd\n",
            r"pose_type: 'TransformStampd' is not a pose message type; expected one of "
            r"PoseStamped, TransformStamped, Pose \(did you mean 'TransformStamped'\?\)",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\npose_type: [x]\n",
            r"pose_type: \['x'\] is not a pose message type",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\ntf_topic: /tf\n"
            "pose_type: PoseStamped\n",
            r"pose_type: poses come as TFMessage on tf_topic '/tf'",
        ),
        # position-only bodies
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nmarkers: point\n",
            r"markers: expected a mapping body \(or hand\) name -> point or rigid",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nmarkers: {a: dot}\n",
            r"markers.a: expected one of rigid, point, got 'dot'",
        ),
        (
            "rate_hz: 1\npose_topic: '/{body}'\nobjects: [a]\nmarkers: {b: point}\n",
            r"markers.b: 'b' is not a body or hand of the scene",
        ),
    ],
)
def test_malformed_scene_names_file_and_field(tmp_path: Path, text: str, expected: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(FileFormatError, match=expected) as error:
        load_scene(path)
    assert str(error.value).startswith(str(path))


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match=r"nothing.yaml: cannot read"):
        load_scene(tmp_path / "nothing.yaml")


def test_save_refuses_an_invalid_scene(tmp_path: Path) -> None:
    bad = Scene(rate_hz=0.0, pose_topic="/{body}", hands={}, objects=("a",))
    with pytest.raises(FileFormatError, match="rate_hz"):
        save_scene(bad, tmp_path / "bad.yaml")
    assert not (tmp_path / "bad.yaml").exists()


def test_save_accepts_int_and_numpy_rates(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    for rate, written in ((120, "rate_hz: 120\n"), (np.float64(29.97), "rate_hz: 29.97\n")):
        scene = Scene(rate_hz=rate, pose_topic="/{body}", hands={}, objects=("a",))  # type: ignore[arg-type]
        save_scene(scene, path)
        assert path.read_text().startswith(written)
        assert load_scene(path).rate_hz == float(rate)


def test_tracked_bodies_and_per_body_topics(tmp_path: Path) -> None:
    """The glove body and the end effector are read without forming pairs; body_topics wins
    over the pattern; the keys survive a save / load round trip."""
    text = (
        "rate_hz: 100\npose_topic: /mocap/{body}/pose\nobjects: [grater, ee]\n"
        "end_effector: ee\nglove_body: hand\nbody_topics: {ee: /ee/pose, hand: /glove/pose}\n"
    )
    scene = load_scene(write(tmp_path, text))
    assert scene.bodies == ("grater", "ee")  # ee listed: no duplicate in tracked_bodies
    assert scene.tracked_bodies == ("grater", "ee", "hand")
    assert scene.topic_of("ee") == "/ee/pose"
    assert scene.topic_of("hand") == "/glove/pose"
    assert scene.topic_of("grater") == "/mocap/grater/pose"
    path = tmp_path / "again.yaml"
    save_scene(scene, path)
    assert load_scene(path) == scene


def test_too_many_bodies_and_files_that_are_not_scene_files(tmp_path: Path) -> None:
    names = ", ".join(f"b{i}" for i in range(1500))
    with pytest.raises(FileFormatError, match="at most 1000 bodies"):
        load_scene(write(tmp_path, f"rate_hz: 100\npose_topic: '/{{body}}'\nobjects: [{names}]\n"))
    with pytest.raises(FileFormatError, match="not a regular file"):
        load_scene("/dev/zero")
    with pytest.raises(FileFormatError, match="not a regular file"):
        load_scene(tmp_path)


def test_typo_gets_a_suggestion_and_a_scene_without_pairs_warns(tmp_path: Path) -> None:
    _, notes = read_scene(write(tmp_path, GOOD + "objcts: [x]\n"))
    assert any("did you mean 'objects'" in n for n in notes)
    _, notes = read_scene(write(tmp_path, "rate_hz: 100\npose_topic: '/{body}'\nobjects: [a]\n"))
    assert any("no pair of bodies" in n for n in notes)


@pytest.mark.parametrize(
    "topic", ["/mocap/../{body}/pose", "/mocap//{body}", "/mocap/{body}/", "/9mocap/{body}"]
)
def test_a_pose_topic_that_is_no_ros_name_is_refused_offline_and_live(
    tmp_path: Path, topic: str
) -> None:
    import subprocess
    import sys

    from support.ros_env import isolated_ros_env

    scene = tmp_path / "s.yaml"
    scene.write_text(f"rate_hz: 100\npose_topic: {topic}\nobjects: [a, b]\n")
    with pytest.raises(FileFormatError, match=r"pose_topic: .* is not a valid ROS topic name"):
        load_scene(scene)
    if topic != "/mocap/../{body}/pose":
        return  # one live start is enough: the node reads the scene with the same reader
    node = [sys.executable, "-m", "interaction_segmenter.phases.node"]
    live = subprocess.run(
        [*node, "--ros-args", "-p", f"scene_file:={scene}"],
        capture_output=True,
        text=True,
        timeout=120,
        env=isolated_ros_env(),
    )
    assert live.returncode != 0
    assert "is not a valid ROS topic name" in live.stderr and "Traceback" not in live.stderr


def test_point_markers_by_body_or_by_hand_and_their_round_trip(tmp_path: Path) -> None:
    text = (
        GOOD
        + "markers: {left_hand: point, handle: point, right_index: point, long_side_1: rigid}\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a known key
        scene = load_scene(write(tmp_path, text))
    assert scene.point_bodies == (
        "left_thumb",
        "left_index",
        "left_middle",
        "handle",
        "right_index",
    )
    path = tmp_path / "out.yaml"
    save_scene(scene, path)
    assert load_scene(path) == scene
    assert load_scene(write(tmp_path, GOOD)).point_bodies == ()
