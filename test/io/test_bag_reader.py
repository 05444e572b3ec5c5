"""Bag reader: exact round trips through rosbags-written bags (MCAP and sqlite3, every pose
type, TF, streams), and the bulk decoders against rosbags' deserialiser."""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin
from scipy.spatial.transform import Rotation
from support.bag_messages import (
    BASE_SEC,
    PLAIN_POSE,
    POSE,
    SCENE,
    TRANSFORM,
    TYPESTORE,
    Out,
    T,
    expected_seconds,
    header,
    make_truth,
    pose_message,
    pose_messages,
    receive_ns,
    transform_message,
    write_bag,
)

from interaction_segmenter.common.errors import FileFormatError, FileFormatWarning
from interaction_segmenter.common.frame_stream import FrameAssembler, tracks_from_frames
from interaction_segmenter.common.frames import FrameClock
from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.bag_reader import read_recording, read_tracks
from interaction_segmenter.io.cdr import (
    decode_plain_pose,
    decode_plain_poses,
    decode_pose_stamped,
    decode_stamped_doubles,
    decode_transform_stamped,
)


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
