"""Bag reader: exact round trips through rosbags-written bags, and every robustness case."""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation
from support.bags import damaged_copy

from interaction_segmenter.common.errors import FileFormatError, FileFormatWarning
from interaction_segmenter.common.frame_stream import FrameAssembler, tracks_from_frames
from interaction_segmenter.common.frames import FrameClock
from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.bag_reader import read_recording, read_segments, read_tracks
from interaction_segmenter.io.cdr import (
    decode_plain_pose,
    decode_plain_poses,
    decode_pose_stamped,
    decode_stamped_doubles,
    decode_transform_stamped,
)
from interaction_segmenter.io.scene import load_scene

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types
POSE = "geometry_msgs/msg/PoseStamped"
TRANSFORM = "geometry_msgs/msg/TransformStamped"
PLAIN_POSE = "geometry_msgs/msg/Pose"
BASE_SEC = 1_700_000_000
REPO = Path(__file__).resolve().parents[2]


@dataclass
class Out:
    """One message to write: topic, type, receive time (ns), message object or raw bytes."""

    topic: str
    msgtype: str
    receive_ns: int
    message: Any


def header(seconds: float, frame_id: str = "world") -> Any:
    sec = int(np.floor(seconds))
    nanosec = round((seconds - sec) * 1e9)
    if nanosec == 1_000_000_000:
        sec, nanosec = sec + 1, 0
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=BASE_SEC + sec, nanosec=nanosec),
        frame_id=frame_id,
    )


def pose_message(
    seconds: float, position: Iterable[float], quaternion: Iterable[float], frame_id: str = "world"
) -> Any:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    return T[POSE](
        header=header(seconds, frame_id),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def receive_ns(seconds: float) -> int:
    return (BASE_SEC * 1_000_000_000) + round(seconds * 1e9)


def write_bag(path: Path, messages: list[Out], storage: StoragePlugin = StoragePlugin.MCAP) -> Path:
    with Writer(path, version=9, storage_plugin=storage) as writer:
        connections: dict[str, Any] = {}
        for out in messages:
            if out.topic not in connections:
                connections[out.topic] = writer.add_connection(
                    out.topic, out.msgtype, typestore=TYPESTORE
                )
            data = (
                out.message
                if isinstance(out.message, bytes | memoryview)
                else TYPESTORE.serialize_cdr(out.message, out.msgtype)
            )
            writer.write(connections[out.topic], out.receive_ns, bytes(data))
    return path


SCENE = Scene(
    rate_hz=100.0,
    pose_topic="/mocap/{body}/pose",
    hands={"right_hand": ("thumb", "index")},
    objects=("handle",),
)


@dataclass
class Truth:
    stamps: dict[str, np.ndarray]  # seconds since BASE_SEC
    positions: dict[str, np.ndarray]
    quaternions: dict[str, np.ndarray]  # as written (any sign, maybe not unit)


def make_truth(seed: int, n: int = 60, scene: Scene = SCENE) -> Truth:
    """Asynchronous bodies at ~100 Hz with jitter; smooth motion; random quaternion signs."""
    rng = np.random.default_rng(seed)
    stamps, positions, quaternions = {}, {}, {}
    for b, body in enumerate(scene.tracked_bodies):
        t = 0.5 + np.arange(n) / 100 + b * 0.0013 + rng.uniform(-0.002, 0.002, n)
        t = np.round(t, 9)
        stamps[body] = t
        positions[body] = np.column_stack([np.sin(t + b), 0.1 * t, np.cos(2 * t)])
        q = Rotation.from_rotvec(np.outer(t, [0.2, 0.5, -0.4 + b])).as_quat()
        quaternions[body] = q * rng.choice([-1.0, 1.0], size=(n, 1))
    return Truth(stamps, positions, quaternions)


def pose_messages(
    truth: Truth, scene: Scene = SCENE, frame_ids: Iterable[str] = ("world",)
) -> list[Out]:
    frame_id_cycle = list(frame_ids)
    out = []
    for body, stamps in truth.stamps.items():
        for i, t in enumerate(stamps):
            message = pose_message(
                t,
                truth.positions[body][i],
                truth.quaternions[body][i],
                frame_id_cycle[i % len(frame_id_cycle)],
            )
            out.append(Out(scene.topic_of(body), POSE, receive_ns(t + 0.003), message))
    out.sort(key=lambda o: o.receive_ns)
    return out


def expected_seconds(t: np.ndarray) -> np.ndarray:
    """The float64 stamps the reader must produce for the header stamps written by `header`."""
    sec = np.floor(t).astype(np.int64)
    nanosec = np.round((t - sec) * 1e9).astype(np.int64)
    return stamp_seconds(BASE_SEC + sec, nanosec)


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_pose_stamped_round_trip_is_exact(tmp_path: Path, storage: StoragePlugin) -> None:
    truth = make_truth(seed=1)
    # frame_id lengths 0..9 cross the 8-byte alignment of the pose: several layouts in one bag
    frame_ids = ["", "w", "ab", "abc", "world", "camera", "mocap_w", "mocap_wo", "mocap_wor"]
    bag = write_bag(tmp_path / "bag", pose_messages(truth, frame_ids=frame_ids), storage)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean bag must not warn
        recording, report = read_recording(bag, SCENE, expected_frame_id=None)  # any frame
    assert report.warnings == [] and report.messages_dropped == 0
    for body in SCENE.bodies:
        samples = recording.bodies[body]
        np.testing.assert_array_equal(samples.stamps, expected_seconds(truth.stamps[body]))
        np.testing.assert_array_equal(samples.positions, truth.positions[body])
        # unit quaternions of the sign that was sent
        np.testing.assert_allclose(samples.quaternions, truth.quaternions[body], rtol=0, atol=1e-15)
        assert report.bodies[body].kept == report.bodies[body].messages == 60


def test_end_effector_and_glove_body_on_their_own_topics_are_read(tmp_path: Path) -> None:
    """Bodies named only as end_effector / glove_body are tracked; body_topics routes them."""
    scene = Scene(
        rate_hz=100.0,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=("grater",),
        body_topics={"ee": "/robot/ee_pose"},
        glove_body="hand",
        end_effector="ee",
    )
    truth = make_truth(seed=4, scene=scene)
    messages = pose_messages(truth, scene)
    assert {m.topic for m in messages} == {
        "/mocap/grater/pose",
        "/robot/ee_pose",
        "/mocap/hand/pose",
    }
    bag = write_bag(tmp_path / "bag", messages)
    recording, report = read_recording(bag, scene)
    assert report.warnings == []
    for body in ("grater", "ee", "hand"):
        np.testing.assert_array_equal(recording.bodies[body].positions, truth.positions[body])
    tracks, _ = read_tracks(bag, scene)
    assert tracks.bodies == ("grater", "hand", "ee")  # scene.tracked_bodies order


def test_receive_stamps_are_selectable(tmp_path: Path) -> None:
    truth = make_truth(seed=2)
    bag = write_bag(tmp_path / "bag", pose_messages(truth))
    recording, _ = read_recording(bag, SCENE, stamps="receive")
    for body in SCENE.bodies:
        ns = np.array([receive_ns(t + 0.003) for t in truth.stamps[body]])
        want = stamp_seconds(ns // 1_000_000_000, ns % 1_000_000_000)
        np.testing.assert_array_equal(recording.bodies[body].stamps, want)
    with pytest.raises(ValueError, match="stamps"):
        read_recording(bag, SCENE, stamps="bag")  # type: ignore[arg-type]


def test_big_endian_messages_go_through_rosbags(tmp_path: Path) -> None:
    truth = make_truth(seed=3, n=10)
    out = pose_messages(truth)
    for o in out[::2]:
        o.message = TYPESTORE.serialize_cdr(o.message, POSE, little_endian=False)
    recording, report = read_recording(write_bag(tmp_path / "bag", out), SCENE)
    assert report.messages_dropped == 0
    for body in SCENE.bodies:
        np.testing.assert_array_equal(recording.bodies[body].positions, truth.positions[body])


def test_bulk_decoder_agrees_with_rosbags_deserialiser() -> None:
    rng = np.random.default_rng(4)
    raws, messages = [], []
    for _ in range(200):
        message = pose_message(
            rng.uniform(0, 100),
            rng.normal(size=3),
            rng.normal(size=4),
            "f" * int(rng.integers(0, 20)),
        )
        messages.append(message)
        raws.append(TYPESTORE.serialize_cdr(message, POSE))
    raws.append(b"\x00\x01\x00\x00garbage")  # too short
    raws.append(bytes(raws[0])[:-1])  # one byte short: size disagrees with the string length
    decoded = decode_stamped_doubles(raws, 7)
    np.testing.assert_array_equal(decoded.decoded, [True] * 200 + [False, False])
    for i, message in enumerate(messages):
        p, q = message.pose.position, message.pose.orientation
        np.testing.assert_array_equal(decoded.values[i], [p.x, p.y, p.z, q.x, q.y, q.z, q.w])
        assert (decoded.sec[i], decoded.nanosec[i]) == (
            message.header.stamp.sec,
            message.header.stamp.nanosec,
        )


def test_single_pose_decoder_agrees_with_rosbags_deserialiser() -> None:
    rng = np.random.default_rng(5)
    for length in range(0, 20):
        message = pose_message(
            rng.uniform(0, 100), rng.normal(size=3), rng.normal(size=4), "w" * length
        )
        decoded = decode_pose_stamped(TYPESTORE.serialize_cdr(message, POSE))
        assert decoded is not None
        p, q = message.pose.position, message.pose.orientation
        assert decoded.position == (p.x, p.y, p.z)
        assert decoded.orientation == (q.x, q.y, q.z, q.w)
        assert decoded.frame_id == message.header.frame_id
        assert (decoded.sec, decoded.nanosec) == (
            message.header.stamp.sec,
            message.header.stamp.nanosec,
        )
    raw = bytes(TYPESTORE.serialize_cdr(message, POSE))
    assert decode_pose_stamped(raw[:-1]) is None  # size disagrees with the string length
    assert decode_pose_stamped(b"\x00\x01\x00\x00garbage") is None
    big_endian = TYPESTORE.serialize_cdr(message, POSE, little_endian=False)
    assert decode_pose_stamped(big_endian) is None  # left to the general deserialiser


def transform_message(pose: Any, child_frame_id: str) -> Any:
    """The TransformStamped carrying the same stamp, frame and pose as PoseStamped `pose`."""
    p, q = pose.pose.position, pose.pose.orientation
    return T[TRANSFORM](
        header=pose.header,
        child_frame_id=child_frame_id,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p.x, y=p.y, z=p.z),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q.x, y=q.y, z=q.z, w=q.w),
        ),
    )


def test_transform_stamped_decoders_agree_with_rosbags_deserialiser() -> None:
    """Every combination of frame_id and child_frame_id length (alignment cases 0-7 of both),
    in bulk and one by one; malformed sizes are left to the general deserialiser."""
    rng = np.random.default_rng(6)
    raws, messages = [], []
    for frame_length in range(0, 10):
        for child_length in range(0, 10):
            pose = pose_message(
                rng.uniform(0, 100), rng.normal(size=3), rng.normal(size=4), "w" * frame_length
            )
            message = transform_message(pose, "c" * child_length)
            messages.append(message)
            raws.append(TYPESTORE.serialize_cdr(message, TRANSFORM))
    pose_sized = TYPESTORE.serialize_cdr(pose_message(1.0, [1, 2, 3], [0, 0, 0, 1]), POSE)
    malformed = [bytes(raws[0])[:-8], bytes(raws[5]) + bytes(8), bytes(pose_sized)]
    big_endian = TYPESTORE.serialize_cdr(messages[3], TRANSFORM, little_endian=False)
    decoded = decode_stamped_doubles([*raws, *malformed, big_endian], 7, child_frame=True)
    np.testing.assert_array_equal(decoded.decoded, [True] * len(raws) + [False] * 4)
    for i, message in enumerate(messages):
        t, r = message.transform.translation, message.transform.rotation
        expected = [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
        np.testing.assert_array_equal(decoded.values[i], expected)
        stamp = (message.header.stamp.sec, message.header.stamp.nanosec)
        assert (decoded.sec[i], decoded.nanosec[i]) == stamp
        one = decode_transform_stamped(raws[i])
        assert one is not None
        assert (*one.position, *one.orientation) == tuple(expected)
        assert (one.sec, one.nanosec, one.frame_id) == (*stamp, message.header.frame_id)
    for bad in [*malformed, big_endian, b"\x00\x01\x00\x00garbage"]:
        assert decode_transform_stamped(bad) is None


def test_transform_stamped_topics_read_as_their_pose_stamped_twins(tmp_path: Path) -> None:
    truth = make_truth(seed=8)
    poses = pose_messages(truth)
    transforms = [
        Out(o.topic, TRANSFORM, o.receive_ns, transform_message(o.message, o.topic.split("/")[2]))
        for o in poses
    ]
    for o in transforms[::3]:  # big-endian ones go through rosbags
        o.message = TYPESTORE.serialize_cdr(o.message, TRANSFORM, little_endian=False)
    by_pose, pose_report = read_recording(write_bag(tmp_path / "poses", poses), SCENE)
    scene = dataclasses.replace(SCENE, pose_type="TransformStamped")
    by_tf, tf_report = read_recording(write_bag(tmp_path / "transforms", transforms), scene)
    assert tf_report.frame_id == pose_report.frame_id == "world"
    for body in SCENE.tracked_bodies:
        for field in ("stamps", "positions", "quaternions"):
            np.testing.assert_array_equal(
                getattr(by_tf.bodies[body], field), getattr(by_pose.bodies[body], field)
            )
    # Read with the default scene, the type mismatch says which setting reads it.
    with pytest.raises(FileFormatError, match="pose_type: TransformStamped"):
        read_recording(tmp_path / "transforms", SCENE)


def test_header_less_poses_are_read_with_their_receive_times(tmp_path: Path) -> None:
    """geometry_msgs/Pose (no header): the same samples as the PoseStamped twins read with
    receive stamps, bulk-decoded or (big-endian) through rosbags; garbage is counted."""
    truth = make_truth(seed=9)
    poses = pose_messages(truth)
    plain = [Out(o.topic, PLAIN_POSE, o.receive_ns, o.message.pose) for o in poses]
    for o in plain[::4]:
        o.message = TYPESTORE.serialize_cdr(o.message, PLAIN_POSE, little_endian=False)
    plain.append(Out(plain[0].topic, PLAIN_POSE, plain[-1].receive_ns + 1, b"\x00\x01\x00\x00"))
    by_pose, _ = read_recording(write_bag(tmp_path / "poses", poses), SCENE, stamps="receive")
    scene = dataclasses.replace(SCENE, pose_type="Pose")
    with pytest.warns(FileFormatWarning, match="1 undecodable"):
        by_plain, report = read_recording(write_bag(tmp_path / "plain", plain), scene)
    assert report.stamps == "receive"
    assert report.bodies[plain[0].topic.split("/")[2]].undecodable == 1
    for body in SCENE.tracked_bodies:
        for field in ("stamps", "positions", "quaternions"):
            np.testing.assert_array_equal(
                getattr(by_plain.bodies[body], field), getattr(by_pose.bodies[body], field)
            )
    one = TYPESTORE.serialize_cdr(poses[0].message.pose, PLAIN_POSE)
    p, q = poses[0].message.pose.position, poses[0].message.pose.orientation
    assert decode_plain_pose(one) == (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    assert decode_plain_pose(bytes(one)[:-1]) is None
    values, decoded = decode_plain_poses([one, bytes(one) + b"x"])
    assert decoded.tolist() == [True, False]
    np.testing.assert_array_equal(values[0], [p.x, p.y, p.z, q.x, q.y, q.z, q.w])


def test_missing_samples_and_sign_flips_on_the_frame_clock(tmp_path: Path) -> None:
    truth = make_truth(seed=5, n=100)
    body = "index"
    t = truth.stamps[body]
    occluded = (t > 0.8) & (t < 1.0)  # 200 ms occlusion: must not be bridged
    dropped = np.zeros(t.size, dtype=bool)
    dropped[[10, 11, 40]] = True  # short dropouts: bridged (gaps <= 30 ms)
    keep = ~(occluded | dropped)
    for field in ("stamps", "positions", "quaternions"):
        getattr(truth, field)[body] = getattr(truth, field)[body][keep]
    bag = write_bag(tmp_path / "bag", pose_messages(truth))
    clock = FrameClock(rate_hz=100, max_gap=0.035)
    tracks, report = read_tracks(bag, SCENE, clock=clock)
    assert report.bodies[body].kept == keep.sum()
    b = tracks.index(body)
    times = tracks.times - BASE_SEC
    inside = (times > 0.8 + 0.01) & (times < 1.0 - 0.01)
    assert not tracks.valid[b, inside].any()
    span = (times > t[0] + 0.01) & (times < t[-1] - 0.01) & ~((times > 0.79) & (times < 1.01))
    assert tracks.valid[b, span].all()
    # sign flips are gone: consecutive valid quaternions point the same way
    q = tracks.quaternions[b, tracks.valid[b]]
    assert (np.einsum("ij,ij->i", q[1:], q[:-1]) > 0).all()
    # ...and the rotation is the true one
    true_rotation = Rotation.from_rotvec(np.outer(times[tracks.valid[b]], [0.2, 0.5, -0.4 + 1]))
    angle = (true_rotation.inv() * Rotation.from_quat(q)).magnitude()
    assert angle.max() < 0.01  # within the stamp jitter x angular speed


def test_out_of_order_and_duplicate_messages(tmp_path: Path) -> None:
    truth = make_truth(seed=6, n=30)
    out = pose_messages(truth)
    topic = SCENE.topic_of("handle")
    handle = [o for o in out if o.topic == topic]
    others = [o for o in out if o.topic != topic]
    # receive order scrambled against the header stamps; two messages sent twice
    receive = sorted(o.receive_ns for o in handle)
    rng = np.random.default_rng(0)
    order = rng.permutation(len(handle))
    scrambled = [Out(topic, POSE, receive[i], handle[j].message) for i, j in enumerate(order)]
    scrambled.append(Out(topic, POSE, receive[-1] + 1, handle[3].message))
    scrambled.append(Out(topic, POSE, receive[-1] + 2, handle[7].message))
    bag = write_bag(tmp_path / "bag", sorted(others + scrambled, key=lambda o: o.receive_ns))
    with pytest.warns(FileFormatWarning, match="handle: dropped 2 of 32"):
        recording, report = read_recording(bag, SCENE)
    counts = report.bodies["handle"]
    assert (counts.messages, counts.kept, counts.dropped_duplicate) == (32, 30, 2)
    assert counts.reordered > 10
    samples = recording.bodies["handle"]
    np.testing.assert_array_equal(samples.stamps, expected_seconds(truth.stamps["handle"]))
    np.testing.assert_array_equal(samples.positions, truth.positions["handle"])


def test_invalid_samples_are_dropped_counted_and_quaternions_normalised(tmp_path: Path) -> None:
    truth = make_truth(seed=7, n=20)
    truth.quaternions["thumb"][2] = [0, 0, 0, 0]
    truth.quaternions["thumb"][5] = [np.nan, 0, 0, 1]
    truth.positions["thumb"][9] = [0, np.inf, 0]
    truth.quaternions["thumb"][12] *= 3.0  # not unit: normalised, kept
    bag = write_bag(tmp_path / "bag", pose_messages(truth))
    with pytest.warns(FileFormatWarning, match="thumb: dropped 3 of 20 messages \\(3 invalid"):
        recording, report = read_recording(bag, SCENE)
    assert report.bodies["thumb"].dropped_invalid == 3
    samples = recording.bodies["thumb"]
    keep = np.ones(20, dtype=bool)
    keep[[2, 5, 9]] = False
    np.testing.assert_array_equal(samples.stamps, expected_seconds(truth.stamps["thumb"][keep]))
    np.testing.assert_allclose(np.linalg.norm(samples.quaternions, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(
        samples.quaternions[9], truth.quaternions["thumb"][12] / 3.0, atol=1e-15
    )


def test_unknown_topic_is_ignored_and_reported(tmp_path: Path) -> None:
    out = pose_messages(make_truth(seed=8, n=10))
    out += [
        Out(
            "/camera/pose",
            POSE,
            receive_ns(0.6 + i / 10),
            pose_message(0.6, [0, 0, 0], [0, 0, 0, 1]),
        )
        for i in range(4)
    ]
    recording, report = read_recording(write_bag(tmp_path / "bag", out), SCENE)
    assert report.ignored_topics == {"/camera/pose": 4}
    assert "/camera/pose (4)" in report.summary()
    assert set(recording.bodies) == set(SCENE.bodies) and report.warnings == []


def test_truncated_bag_is_a_clear_error(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", pose_messages(make_truth(seed=9, n=30)))
    (mcap,) = bag.glob("*.mcap")
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(
        FileFormatError, match=r"bag: not a readable rosbag2 \(not a bag, truncated or corrupt\)"
    ) as error:
        read_recording(bag, SCENE)
    assert str(error.value).startswith(str(bag))


def test_truncated_sqlite_bag_is_a_clear_error(tmp_path: Path) -> None:
    bag = write_bag(
        tmp_path / "bag", pose_messages(make_truth(seed=9, n=200)), StoragePlugin.SQLITE3
    )
    (db,) = bag.glob("*.db3")
    db.write_bytes(db.read_bytes()[:5000])
    with pytest.raises(FileFormatError, match=r"not a readable rosbag2") as error:
        read_recording(bag, SCENE)
    assert str(error.value).startswith(str(bag))


def test_missing_bag_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match=r"nothing: no such bag"):
        read_recording(tmp_path / "nothing", SCENE)


def test_bag_lacking_some_scene_topics(tmp_path: Path) -> None:
    out = [o for o in pose_messages(make_truth(seed=10)) if "thumb" not in o.topic]
    bag = write_bag(tmp_path / "bag", out)
    with pytest.warns(FileFormatWarning) as record:
        tracks, report = read_tracks(bag, SCENE)
    messages = [str(w.message) for w in record]
    assert any("lacks the scene topics /mocap/thumb/pose" in m for m in messages)
    assert report.missing_topics == ["/mocap/thumb/pose"] and report.never_seen == ["thumb"]
    b = tracks.index("thumb")
    assert not tracks.valid[b].any()
    assert tracks.valid[tracks.index("index")].mean() > 0.9


def test_bag_lacking_all_scene_topics_is_an_error(tmp_path: Path) -> None:
    out = [Out("/other", POSE, receive_ns(1.0), pose_message(1.0, [0, 0, 0], [0, 0, 0, 1]))]
    bag = write_bag(tmp_path / "bag", out)
    with pytest.raises(
        FileFormatError, match=r"none of the scene's pose topics.*topics in the bag: /other"
    ):
        read_recording(bag, SCENE)


def test_scene_topic_with_another_type_is_an_error(tmp_path: Path) -> None:
    point = T["geometry_msgs/msg/PointStamped"](
        header=header(1.0), point=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0)
    )
    out = pose_messages(make_truth(seed=11, n=5))
    out.append(Out("/mocap/handle2/pose", "geometry_msgs/msg/PointStamped", receive_ns(2.0), point))
    scene = Scene(
        rate_hz=100, pose_topic="/mocap/{body}/pose", hands={}, objects=("handle", "handle2")
    )
    with pytest.raises(
        FileFormatError, match=r"/mocap/handle2/pose: message type geometry_msgs/msg/PointStamped"
    ):
        read_recording(write_bag(tmp_path / "bag", out), scene)


def test_undecodable_messages_are_dropped_and_counted(tmp_path: Path) -> None:
    out = pose_messages(make_truth(seed=12, n=10))
    out.append(Out(SCENE.topic_of("handle"), POSE, receive_ns(5.0), b"\x00\x01\x00\x00\x01\x02"))
    with pytest.warns(FileFormatWarning, match="1 undecodable"):
        recording, report = read_recording(write_bag(tmp_path / "bag", out), SCENE)
    assert report.bodies["handle"].undecodable == 1 and recording.bodies["handle"].stamps.size == 10


def test_tf_bag(tmp_path: Path) -> None:
    scene = Scene(
        rate_hz=100,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=("cup", "lid"),
        tf_topic="/tf",
    )
    rng = np.random.default_rng(13)
    truth = {
        name: (
            np.sort(rng.uniform(0, 1, 20)),
            rng.normal(size=(20, 3)),
            Rotation.random(20, random_state=i).as_quat(),
        )
        for i, name in enumerate(scene.objects)
    }
    out = []
    for name, (stamps, positions, quaternions) in truth.items():
        for i, t in enumerate(stamps):
            parent = "camera" if name == "cup" and i % 5 == 4 else "world"  # 4 of 20 foreign
            frames = [
                (("/" if i % 2 else "") + name, positions[i], quaternions[i], parent),
                ("camera_link", [0, 0, 0], [0, 0, 0, 1], "world"),
            ]
            transforms = [
                T["geometry_msgs/msg/TransformStamped"](
                    header=header(t, frame),
                    child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=T["geometry_msgs/msg/Vector3"](
                            x=float(p[0]), y=float(p[1]), z=float(p[2])
                        ),
                        rotation=T["geometry_msgs/msg/Quaternion"](
                            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
                        ),
                    ),
                )
                for child, p, q, frame in frames
            ]
            out.append(
                Out(
                    "/tf",
                    "tf2_msgs/msg/TFMessage",
                    receive_ns(t),
                    T["tf2_msgs/msg/TFMessage"](transforms=transforms),
                )
            )
    out.sort(key=lambda o: o.receive_ns)
    bag = write_bag(tmp_path / "bag", out)
    recording, report = read_recording(bag, scene, warn=False)
    assert report.ignored_frames == {"camera_link": 40}
    # Transforms in another parent frame are dropped and counted, as PoseStamped ones.
    assert report.frame_id == "world"
    assert report.bodies["cup"].dropped_foreign_frame == 4
    assert report.bodies["cup"].messages == 20 and report.bodies["lid"].dropped == 0
    in_world = {"cup": np.arange(20) % 5 != 4, "lid": np.ones(20, dtype=bool)}
    for name, (stamps, positions, quaternions) in truth.items():
        keep = in_world[name]
        np.testing.assert_array_equal(recording.bodies[name].stamps, expected_seconds(stamps[keep]))
        np.testing.assert_array_equal(recording.bodies[name].positions, positions[keep])
        np.testing.assert_allclose(
            recording.bodies[name].quaternions, quaternions[keep], atol=1e-15
        )
    _, unchecked = read_recording(bag, scene, warn=False, expected_frame_id=None)
    assert unchecked.bodies["cup"].kept == 20


def test_wrench_tactile_and_joint_state_streams(tmp_path: Path) -> None:
    scene = Scene(
        rate_hz=30,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=("ee",),
        wrench_topic="/ft",
        tactile_topic="/tactile",
        joint_state_topic="/glove",
    )
    rng = np.random.default_rng(14)
    n = 12
    stamps = 0.1 + np.arange(n) / 30
    wrench = rng.normal(size=(n, 6))
    tactile = rng.uniform(0, 1, size=(n, 4)).astype(np.float32)
    joints = rng.normal(size=(n, 22))
    names = [f"joint_{i}" for i in range(22)]
    out = [
        Out("/mocap/ee/pose", POSE, receive_ns(t), pose_message(t, [0, 0, 0], [0, 0, 0, 1]))
        for t in stamps
    ]
    for i, t in enumerate(stamps):
        f, tq = wrench[i, :3], wrench[i, 3:]
        vec = T["geometry_msgs/msg/Vector3"]
        out.append(
            Out(
                "/ft",
                "geometry_msgs/msg/WrenchStamped",
                receive_ns(t + 0.001),
                T["geometry_msgs/msg/WrenchStamped"](
                    header=header(t),
                    wrench=T["geometry_msgs/msg/Wrench"](
                        force=vec(x=f[0], y=f[1], z=f[2]), torque=vec(x=tq[0], y=tq[1], z=tq[2])
                    ),
                ),
            )
        )
        data = tactile[i] if i != 5 else tactile[i, :3]  # one message with the wrong width
        layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        out.append(
            Out(
                "/tactile",
                "std_msgs/msg/Float32MultiArray",
                receive_ns(t + 0.002),
                T["std_msgs/msg/Float32MultiArray"](layout=layout, data=data),
            )
        )
        out.append(
            Out(
                "/glove",
                "sensor_msgs/msg/JointState",
                receive_ns(t + 0.003),
                T["sensor_msgs/msg/JointState"](
                    header=header(t),
                    name=names,
                    position=joints[i],
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                ),
            )
        )
    out.sort(key=lambda o: o.receive_ns)
    with pytest.warns(FileFormatWarning, match="/tactile: dropped 1 of 12"):
        recording, report = read_recording(write_bag(tmp_path / "bag", out), scene)
    ft = recording.streams["/ft"]
    np.testing.assert_array_equal(ft.values, wrench)
    np.testing.assert_array_equal(ft.stamps, expected_seconds(stamps))
    assert ft.names[0] == "force.x" and len(ft.names) == 6
    touch = recording.streams["/tactile"]
    keep = np.arange(n) != 5
    np.testing.assert_array_equal(touch.values, tactile[keep].astype(np.float64))
    ns = np.array([receive_ns(t + 0.002) for t in stamps[keep]])
    np.testing.assert_array_equal(touch.stamps, stamp_seconds(ns // 10**9, ns % 10**9))  # no header
    glove = recording.streams["/glove"]
    np.testing.assert_array_equal(glove.values, joints)
    assert glove.names == tuple(names)
    assert report.streams["/tactile"].dropped_invalid == 1


def test_live_assembly_of_the_bag_messages_equals_read_tracks(tmp_path: Path) -> None:
    """What the live node does (deserialise each message, push in stamp order) == offline."""
    truth = make_truth(seed=15, n=80)
    body = "index"
    keep = np.ones(80, dtype=bool)
    keep[30:50] = False  # a long occlusion so that frames are released by max_skew
    for field in ("stamps", "positions", "quaternions"):
        getattr(truth, field)[body] = getattr(truth, field)[body][keep]
    out = pose_messages(truth)
    for o in out[::7]:  # tracker quaternions are seldom exactly unit
        o.message.pose.orientation.w *= 1.0000001
    bag = write_bag(tmp_path / "bag", out)
    clock = FrameClock(rate_hz=SCENE.rate_hz)
    offline, _ = read_tracks(bag, SCENE, clock=clock)

    assembler = FrameAssembler(SCENE.bodies, clock)
    index_of = {SCENE.topic_of(b): i for i, b in enumerate(SCENE.bodies)}
    events = []
    for o in out:
        m = TYPESTORE.deserialize_cdr(TYPESTORE.serialize_cdr(o.message, POSE), POSE)
        stamp = float(stamp_seconds(m.header.stamp.sec, m.header.stamp.nanosec))
        p, q = m.pose.position, m.pose.orientation
        events.append((stamp, index_of[o.topic], (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))
    frames = []
    for stamp, b, position, quaternion in sorted(events):
        frames += assembler.push(b, stamp, position, quaternion)
    frames += assembler.flush()
    live = tracks_from_frames(SCENE.bodies, frames)
    assert assembler.stats.frames_by_skew > 0
    np.testing.assert_array_equal(live.times, offline.times)
    np.testing.assert_array_equal(live.valid, offline.valid)
    np.testing.assert_array_equal(live.positions, offline.positions)
    np.testing.assert_array_equal(live.quaternions, offline.quaternions)


def test_single_mcap_file_path_is_accepted(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", pose_messages(make_truth(seed=16, n=5)))
    (mcap,) = bag.glob("*.mcap")
    alone = tmp_path / "alone.mcap"
    shutil.copy(mcap, alone)
    recording, _ = read_recording(alone, SCENE)
    assert recording.bodies["handle"].stamps.size == 5


def test_missing_stream_topic_warns_and_default_clock_runs_at_the_scene_rate(
    tmp_path: Path,
) -> None:
    scene = Scene(
        rate_hz=50.0,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=("handle",),
        wrench_topic="/ft",
    )
    truth = make_truth(seed=17, n=40, scene=scene)
    bag = write_bag(tmp_path / "bag", pose_messages(truth, scene=scene))
    with pytest.warns(FileFormatWarning, match="lacks the scene topics /ft"):
        tracks, report = read_tracks(bag, scene)
    assert report.missing_topics == ["/ft"] and report.never_seen == []
    np.testing.assert_allclose(np.diff(tracks.times), 1 / 50.0, atol=1e-6)  # ulp at 1.7e9 s
    # samples every ~10 ms, frames every 20 ms: every frame has its nearest sample
    assert tracks.valid.all()
    recording, _ = read_recording(bag, scene, warn=False)
    assert recording.streams == {}


def test_topic_present_without_messages_counts_as_never_seen(tmp_path: Path) -> None:
    out = pose_messages(make_truth(seed=18, n=10))
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for o in out:
            if o.topic not in connections:
                connections[o.topic] = writer.add_connection(o.topic, POSE, typestore=TYPESTORE)
            if "thumb" not in o.topic:
                writer.write(
                    connections[o.topic], o.receive_ns, TYPESTORE.serialize_cdr(o.message, POSE)
                )
    with pytest.warns(FileFormatWarning, match="no sample of thumb"):
        recording, report = read_recording(bag, SCENE)
    assert report.missing_topics == [] and report.never_seen == ["thumb"]
    assert recording.bodies["thumb"].stamps.shape == (0,)
    assert recording.bodies["thumb"].quaternions.shape == (0, 4)


def test_a_file_that_is_not_a_bag_is_a_clear_error(tmp_path: Path) -> None:
    not_a_bag = tmp_path / "scene.yaml"
    not_a_bag.write_text("rate_hz: 120\n")
    with pytest.raises(FileFormatError, match=r"scene.yaml: not a readable rosbag2"):
        read_recording(not_a_bag, SCENE)
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    with pytest.raises(FileFormatError, match=r"empty: not a readable rosbag2"):
        read_recording(empty_dir, SCENE)


def test_an_outlier_stamp_is_dropped_and_counted_not_spanned(tmp_path: Path) -> None:
    """One pose stamped ~1.7e9 s off (sec = 0) must not make a clock of 1.7e9 s (TiBs)."""
    truth = make_truth(seed=5)
    messages = pose_messages(truth)
    good = messages[40]
    bogus = pose_message(-BASE_SEC, [0, 0, 0], [0, 0, 0, 1])  # header sec 0
    messages.insert(41, Out(good.topic, POSE, good.receive_ns + 1, bogus))
    bag = write_bag(tmp_path / "bag", messages)
    tracks, report = read_tracks(bag, SCENE, warn=False)
    body = next(b for b in SCENE.bodies if SCENE.topic_of(b) == good.topic)
    assert report.bodies[body].dropped_outlier == 1
    assert report.time_jumps == [] and tracks.n_frames < 100  # ~0.6 s of data at 100 Hz
    assert any("1 outlier stamps" in w for w in report.warnings)


def jumped_messages(seed: int, back_s: float) -> list[Out]:
    """60 frames, then the header clock jumps back by `back_s` for 60 more (arrival keeps on)."""
    first, second = make_truth(seed=seed), make_truth(seed=seed + 1)
    messages = pose_messages(first)
    end_ns = max(m.receive_ns for m in messages)
    shifted = []
    for out in pose_messages(second):
        out.message.header.stamp.sec -= int(back_s)  # stamps 0.5..1.1 s - back_s
        shifted.append(Out(out.topic, POSE, out.receive_ns + end_ns - receive_ns(0.5), out.message))
    return messages + shifted


def test_a_time_jump_is_an_error_and_read_segments_splits_there(tmp_path: Path) -> None:
    messages = jumped_messages(seed=6, back_s=10)
    bag = write_bag(tmp_path / "bag", messages)
    with pytest.raises(FileFormatError, match=r"jump from .* --split-on-time-jump"):
        read_recording(bag, SCENE, warn=False)
    recordings, report = read_segments(bag, SCENE, warn=False)
    assert len(recordings) == 2 and len(report.time_jumps) == 1
    before, after = report.time_jumps[0]
    assert before - after == pytest.approx(10 + 0.6, abs=0.05)  # ~1.1 s, then ~0.5 - 10 s
    for recording in recordings:  # each segment holds its own 60 samples per body, none lost
        assert all(s.stamps.size == 60 for s in recording.bodies.values())
    assert recordings[1].bodies["handle"].stamps.max() < recordings[0].bodies["handle"].stamps.min()
    assert sum(c.dropped for c in report.bodies.values()) == 0


def test_a_damaged_bag_is_an_error_unless_allowed(tmp_path: Path) -> None:
    """4 KB flipped at a third of the shipped demo bag: rosbags skips the damaged part without
    a word (it yields 71 130 of 71 256 messages), so the reader checks the index's counts."""
    bag = damaged_copy(REPO / "bags" / "assembly_demo", tmp_path / "bag")
    scene = load_scene(REPO / "bags" / "assembly_demo.scene.yaml")
    with pytest.raises(FileFormatError, match=r"damaged bag: \d+ of the messages"):
        read_recording(bag, scene, warn=False)
    _, report = read_recording(bag, scene, warn=False, allow_damaged=True)
    lost = sum(report.lost_messages.values())
    read = sum(c.messages for c in report.bodies.values())
    assert lost > 0 and "LOST (damaged bag)" in report.summary()
    assert read + lost == 71256  # every announced message is either read or counted lost


def test_poses_in_another_frame_are_dropped_as_the_live_node_drops_them(tmp_path: Path) -> None:
    truth = make_truth(seed=8)
    # every 7th message of every body in "camera"; the first message decides: "world"
    messages = pose_messages(truth, frame_ids=["world"] * 6 + ["camera"])
    bag = write_bag(tmp_path / "bag", messages)
    recording, report = read_recording(bag, SCENE, warn=False)
    assert report.frame_id == "world"
    for body in SCENE.bodies:
        foreign = len(range(6, 60, 7))
        assert report.bodies[body].dropped_foreign_frame == foreign
        assert recording.bodies[body].stamps.size == 60 - foreign
    _, named = read_recording(bag, SCENE, warn=False, expected_frame_id="camera")
    assert all(c.kept == len(range(6, 60, 7)) for c in named.bodies.values())
