"""Bag reader robustness: out-of-order, duplicate, invalid, foreign-frame and outlier samples,
missing or mistyped topics, truncated, damaged and non-bag files, time jumps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from support.bag_messages import (
    BASE_SEC,
    POSE,
    SCENE,
    TYPESTORE,
    Out,
    T,
    expected_seconds,
    header,
    jumped_messages,
    make_truth,
    pose_message,
    pose_messages,
    receive_ns,
    write_bag,
)
from support.bags import damaged_copy

from interaction_segmenter.common.errors import FileFormatError, FileFormatWarning
from interaction_segmenter.common.paths import bags_dir
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.bag_reader import read_recording, read_segments, read_tracks
from interaction_segmenter.io.scene import load_scene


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
    bag = damaged_copy(bags_dir() / "assembly_demo", tmp_path / "bag")
    scene = load_scene(bags_dir() / "assembly_demo.scene.yaml")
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
