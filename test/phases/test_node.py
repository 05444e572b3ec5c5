"""The live interaction node against bad input, on a real DDS graph (node in its own process).

The truth is the same pipeline run in this process (frame assembler + tracker + encoder)
on the messages the node should keep: a node that drops exactly the bad messages publishes
exactly those bytes, for every pair — the pairs of the bodies that got bad messages included.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseStamped, TransformStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context
from tf2_msgs.msg import TFMessage

from interaction_segmenter.common.frame_stream import FrameAssembler
from interaction_segmenter.common.frames import FrameClock
from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.phases.frame_outputs import PhaseOutputs
from interaction_segmenter.phases.live_results import decode_phase_arrays
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.recorder import PhaseRecorder
from interaction_segmenter.phases.tracker import InteractionTracker
from interaction_segmenter.ros.graph import BackgroundSpinner

pytestmark = pytest.mark.ros

RATE = 120.0
SCENE = Scene(
    rate_hz=RATE,
    pose_topic="/robust/{body}/pose",
    hands={"hand": ("f1", "f2", "f3")},
    objects=("box", "plate", "ghost"),  # ghost never appears
)
PUBLISHED = ("f1", "f2", "f3", "box", "plate")


def motion(seconds: float = 4.0) -> dict[str, list[tuple[float, tuple, tuple]]]:
    """Per body (stamp, position, quaternion): the fingers carry the box during [1, 2.5] s."""
    stamps = np.arange(int(seconds * RATE)) / RATE + 100.0
    hand = np.stack([0.3 * np.sin(stamps), 0.2 * np.cos(0.7 * stamps), 0.1 + 0.0 * stamps], 1)
    carried = (stamps >= 101.0) & (stamps < 102.5)
    box = np.where(carried[:, None], hand + np.array([0.05, 0.0, 0.0]), np.array([0.35, 0.0, 0.1]))
    box[stamps >= 102.5] = box[carried][-1]
    unit = (0.0, 0.0, 0.0, 1.0)
    samples: dict[str, list[tuple[float, tuple, tuple]]] = {}
    for i, finger in enumerate(("f1", "f2", "f3")):
        offset = np.array([0.0, 0.01 * (i - 1), 0.02])
        samples[finger] = [(t, tuple(p + offset), unit) for t, p in zip(stamps, hand, strict=True)]
    samples["box"] = [(t, tuple(p), unit) for t, p in zip(stamps, box, strict=True)]
    samples["plate"] = [(t, (0.0, 0.5, 0.0), unit) for t in stamps]
    return samples


GARBAGE = "<raw bytes that are not a PoseStamped>"


def message_stream() -> tuple[list[tuple[str, float, tuple, tuple, str]], list[int]]:
    """All messages in send order, with the bad ones, and the indices of the bad ones."""
    clean = motion()
    stream: list[tuple[str, float, tuple, tuple, str]] = []
    bad: list[int] = []
    n = len(clean["box"])
    for k in range(n):
        for body in PUBLISHED:
            stamp, position, quat = clean[body][k]
            stream.append((body, stamp, position, quat, "world"))
            if body == "f3" and 200 <= k < 260:  # a burst at 10x the rate: valid, kept
                for j in range(1, 10):
                    stream.append((body, stamp + j / (10 * RATE), position, quat, "world"))
        if k == 150:
            for sample in [
                ("plate", stamp + 1e-4, (math.nan, 0.0, 0.0), quat, "world"),  # NaN
                ("plate", stamp + 2e-4, (0.0, 0.5, 0.0), (0.0, 0.0, 0.0, 0.0), "world"),  # zero q
                ("plate", stamp, (0.0, 0.5, 0.0), quat, "world"),  # duplicate stamp
                ("plate", stamp - 0.5, (0.0, 0.5, 0.0), quat, "world"),  # out of order
                ("box", stamp + 3e-4, (9.0, 9.0, 9.0), quat, "camera"),  # unexpected frame_id
                ("box", stamp + 4e-4, (9.0, 9.0, 9.0), quat, GARBAGE),  # not a PoseStamped
            ]:
                bad.append(len(stream))
                stream.append(sample)
    return stream, bad


def to_time(stamp: float) -> tuple[int, int]:
    total = round(stamp * 1e9)
    return total // 1_000_000_000, total % 1_000_000_000


def expected_messages(stream, bad) -> dict[int, bytes]:
    model = load_model(default_model_path())
    tracker = InteractionTracker(SCENE, model)
    assembler = FrameAssembler(SCENE.bodies, FrameClock(RATE))
    outputs = PhaseOutputs(tracker)
    index = {body: i for i, body in enumerate(SCENE.bodies)}
    out = {}
    skip = set(bad)
    for i, (body, stamp, position, quat, _frame) in enumerate(stream):
        if i in skip:
            continue
        seconds = float(stamp_seconds(*to_time(stamp)))  # as the node reads the header
        for frame in assembler.push(index[body], seconds, position, quat):
            result = tracker.update(frame.positions, frame.quaternions, frame.valid, frame.time)
            messages = outputs.after_update(frame, result)
            if messages is not None:
                out[messages.frame_index] = messages.pairs
    return out


def start_node(env: dict[str, str], scene_file: Path, *extra: str) -> subprocess.Popen:
    # Reliable input with queues deep enough for what the test sends ahead of the node (see
    # `keep_pace`): the test decides every sample the node gets, however busy the machine.
    command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    command += ["-p", f"scene_file:={scene_file}", "-p", "reliability:=reliable"]
    command += ["-p", "reliable_queue_depth:=5000", *extra]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def keep_pace(
    recorder: PhaseRecorder, frames_sent: int, ahead: int, node: subprocess.Popen
) -> None:
    """Wait until the node has computed all but `ahead` of the frames sent (each computed frame
    is one `hand_phases_filtered` message): a sender paced by the node's own output never
    runs further ahead than its input queues hold, on an idle machine or a loaded one."""
    deadline = time.monotonic() + 60
    while len(recorder.filtered_hand_phases) < frames_sent - ahead:
        assert node.poll() is None, "the node died"
        assert time.monotonic() < deadline, f"the node computed no frame for 60 s ({frames_sent})"
        time.sleep(0.002)


def test_node_survives_bad_input_and_keeps_every_pair_correct(tmp_path: Path) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    stream, bad = message_stream()
    expected = expected_messages(stream, bad)

    env = isolated_ros_env()
    node = start_node(env, scene_file, "-p", "diagnostics_period:=0.5")
    context = joined_context(env)
    try:
        recorder = PhaseRecorder("robust_recorder", context=context)
        diagnostics: list[DiagnosticArray] = []
        recorder.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
        qos = QoSProfile(
            depth=2000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
        )
        publishers = {
            b: recorder.create_publisher(PoseStamped, SCENE.topic_of(b), qos) for b in PUBLISHED
        }
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(recorder)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() == 0 for p in publishers.values()):
            assert time.monotonic() < deadline, "the node never subscribed"
            assert node.poll() is None, node.stdout.read().decode()
            time.sleep(0.1)
        # The publishers see the node's readers; give the readers the same moment to see the
        # publishers (discovery runs both ways), or the first samples may be lost.
        time.sleep(1.0)
        per_frame = len(PUBLISHED)
        for i, (body, stamp, position, quat, frame_id) in enumerate(stream):
            msg = PoseStamped()
            msg.header.frame_id = frame_id
            msg.header.stamp.sec, msg.header.stamp.nanosec = to_time(stamp)
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
            (
                msg.pose.orientation.x,
                msg.pose.orientation.y,
                msg.pose.orientation.z,
                msg.pose.orientation.w,
            ) = quat
            publishers[body].publish(msg if frame_id != GARBAGE else b"\x00\x01\x00\x00junk")
            if i % per_frame == 0:
                # The never-seen body holds each frame back by max_frame_skew (12 frames).
                keep_pace(recorder, round((stamp - 100.0) * RATE), 30, node)
        # Every decided frame but the last max_frame_skew (not complete when the input stops),
        # then two more reports for the counts of the whole run.
        deadline = time.monotonic() + 60
        while len(recorder.phases) < len(expected) - int(0.1 * RATE) - 2:
            assert node.poll() is None, "the node died"
            assert time.monotonic() < deadline, "the node stopped publishing"
            time.sleep(0.01)
        reports = len(diagnostics)
        while len(diagnostics) < reports + 2:
            assert time.monotonic() < deadline + 10, "no /diagnostics"
            time.sleep(0.01)
        assert node.poll() is None, "the node died"
        received = {}
        for raw in recorder.phases:
            received.setdefault(_frame_index(raw), raw)
        status = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        node.wait(timeout=20)

    # Compared decoded: DDS pads serialized messages to 4 bytes, rosbags does not.
    got = decode_phase_arrays(list(received.values()))
    want = decode_phase_arrays(list(expected.values()))
    # Every decided frame but the last max_frame_skew (not complete when the input stopped).
    assert len(got.frame_indices) >= len(want.frame_indices) - int(0.1 * RATE) - 2
    n = len(got.frame_indices)
    np.testing.assert_array_equal(got.frame_indices, want.frame_indices[:n])
    np.testing.assert_array_equal(got.times, want.times[:n])
    assert got.pairs == want.pairs
    np.testing.assert_array_equal(got.probabilities, want.probabilities[:, :n])
    np.testing.assert_array_equal(got.states, want.states[:, :n])
    np.testing.assert_array_equal(got.observed, want.observed[:, :n])
    assert want.states.any(), "the scenario must contain interaction phases"
    assert status["samples_invalid"] == "2"
    assert status["samples_out_of_order"] == "2"
    assert status["samples_foreign_frame"] == "1"
    assert status["bodies_never_seen"] == "ghost"
    assert status["samples_undecodable"] == "1"  # the bytes that are not a PoseStamped
    assert status["callback_errors"] == "0"


def _frame_index(raw: bytes) -> int:
    return int(decode_phase_arrays([raw]).frame_indices[0])


@pytest.mark.parametrize("content", [None, "{not json", '{"format_version": 999}'])
def test_missing_or_malformed_model_is_a_clear_error_at_start(tmp_path: Path, content) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    model = tmp_path / "model.json"
    if content is not None:
        model.write_text(content)
    node = start_node(isolated_ros_env(), scene_file, "-p", f"model_file:={model}")
    output = node.communicate(timeout=30)[0].decode()
    assert node.returncode == 2, output
    assert "error" in output and str(model) in output, output
    assert "Traceback" not in output, output


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (("-p", "max_frame_skw:=0.2"), "max_frame_skw (did you mean max_frame_skew?)"),
        (("-p", "scene_file:=''"), "scene_file is required"),
        (("-p", "max_frame_skew:=0.01"), "max_frame_skew = 0.01 s"),  # below the tolerance
    ],
)
def test_misconfigured_node_stops_at_start_with_one_clear_line(
    tmp_path: Path, extra: tuple[str, ...], expected: str
) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(dataclasses.replace(SCENE, rate_hz=20.0), scene_file)
    node = start_node(isolated_ros_env(), scene_file, *extra)
    output = node.communicate(timeout=30)[0].decode()
    assert node.returncode == 2, output
    assert expected in output and "Traceback" not in output, output


# A pose stamped a day ahead (issue 13, item 1). Before the stamp gate, that one sample made the
# frame assembler emit every frame up to it inside one callback: RSS went from 119 MB to 5 GB in
# 35 s and nothing else was published.
DAY_S = 86400.0


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def pose_stamped(stamp: float, position: tuple, quat: tuple) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.header.stamp.sec, msg.header.stamp.nanosec = to_time(stamp)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = quat
    return msg


@dataclasses.dataclass
class NodeSession:
    """A live interaction node on a scene, with a recorder of its outputs and a publisher per
    input topic (reliable, so the test controls every sample)."""

    node: subprocess.Popen
    recorder: PhaseRecorder
    publishers: dict[str, object]
    reports: list[DiagnosticArray]
    output: str = ""  # the node's log, once the session has ended

    def status(self) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.reports[-1].status[0].values}

    def send(self, body: str, stamp: float, position: tuple, quat: tuple) -> None:
        self.publishers[body].publish(pose_stamped(stamp, position, quat))

    def settle(self, frames_sent: int) -> None:
        """Wait until the node has computed every frame sent (the last one may wait for more
        input) and reported twice since: its last report then counts the whole run."""
        keep_pace(self.recorder, frames_sent - 1, 0, self.node)
        reports = len(self.reports)
        deadline = time.monotonic() + 30
        while len(self.reports) < reports + 2:
            assert self.node.poll() is None, "the node died"
            assert time.monotonic() < deadline, "no /diagnostics"
            time.sleep(0.01)


@contextlib.contextmanager
def node_session(tmp_path: Path, scene: Scene) -> Iterator[NodeSession]:
    """Start the node on `scene` (diagnostics every 0.25 s), wait until it subscribes, yield;
    then stop it (its log in `output`)."""
    scene_file = (
        tmp_path / f"{scene.pose_topic.strip('/').split('/')[0]}_{bool(scene.tf_topic)}.yaml"
    )
    save_scene(scene, scene_file)
    env = isolated_ros_env()
    node = start_node(env, scene_file, "-p", "diagnostics_period:=0.25")
    context = joined_context(env)
    spinner = None
    try:
        recorder = PhaseRecorder("input_recorder", context=context)
        reports: list[DiagnosticArray] = []
        recorder.create_subscription(DiagnosticArray, "/diagnostics", reports.append, 10)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        if scene.tf_topic:
            publishers = {"tf": recorder.create_publisher(TFMessage, scene.tf_topic, qos)}
        else:
            message_class = {
                "PoseStamped": PoseStamped,
                "TransformStamped": TransformStamped,
                "Pose": Pose,
            }[scene.pose_type]
            publishers = {
                b: recorder.create_publisher(message_class, scene.topic_of(b), qos)
                for b in PUBLISHED
            }
        spinner = BackgroundSpinner(recorder, context)
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() == 0 for p in publishers.values()):
            assert time.monotonic() < deadline and node.poll() is None, "the node never subscribed"
            time.sleep(0.1)
        time.sleep(1.0)  # discovery both ways
        session = NodeSession(node, recorder, publishers, reports)
        yield session
    finally:
        if spinner is not None:
            spinner.stop()
        context.try_shutdown()
        node.terminate()
        log = node.communicate(timeout=20)[0]
    session.output = log.decode() if log else ""


def test_a_pose_stamped_a_day_ahead_is_dropped_and_the_node_goes_on(tmp_path: Path) -> None:
    # Without the never-seen body every frame is complete (and published) when its last
    # sample arrives, instead of max_frame_skew later.
    samples = motion(seconds=4.0)
    with node_session(tmp_path, dataclasses.replace(SCENE, objects=("box", "plate"))) as session:
        recorder = session.recorder
        n_frames = len(samples["box"])
        outlier_at = n_frames // 2
        rss_before = delay = None
        for k in range(n_frames):
            if k == outlier_at:
                keep_pace(recorder, k, 0, session.node)
                rss_before = rss_mb(session.node.pid)
                stamp, position, quat = samples["box"][k]
                session.send("box", stamp + DAY_S, position, quat)  # the outlier
                seen = len(recorder.phases)
            for body in PUBLISHED:
                session.send(body, *samples[body][k])
            if k == outlier_at:
                sent = time.monotonic()
                while len(recorder.phases) == seen and time.monotonic() < sent + 30.0:
                    time.sleep(0.0005)
                delay = recorder.arrivals[seen] - sent if len(recorder.phases) > seen else None
            keep_pace(recorder, k + 1, 5, session.node)
        session.settle(n_frames)
        rss_after = rss_mb(session.node.pid)
        status = session.status()
    print(
        f"\nnext frame published {1e3 * (delay or math.nan):.1f} ms after its samples; "
        f"RSS {rss_before:.1f} -> {rss_after:.1f} MB"
    )
    assert status["samples_outlier_stamp"] == "1"
    assert status["time_jumps"] == "0"
    # Published with no further input, not after a day of frames (how soon: test/bench).
    assert delay is not None
    assert rss_after - rss_before < 5.0
    assert int(status["frames"]) >= n_frames - 20


def test_header_stamps_jumping_back_start_a_new_segment(tmp_path: Path) -> None:
    """The header clock of the driver jumps 30 s back (no /clock involved): after ten
    agreeing samples the node resets and goes on from the new time, counted in diagnostics."""
    samples = motion(seconds=3.0)
    with node_session(tmp_path, dataclasses.replace(SCENE, objects=("box", "plate"))) as session:
        n = len(samples["box"])
        for k in range(n):
            shift = -30.0 if k >= n // 2 else 0.0
            for body in PUBLISHED:
                stamp, position, quat = samples[body][k]
                session.send(body, stamp + shift, position, quat)
            time.sleep(1.0 / (2 * RATE))
        time.sleep(1.0)
        assert session.node.poll() is None, "the node died"
        status = session.status()
        times = decode_phase_arrays(list(session.recorder.phases)).times
    assert status["time_jumps"] == "1" and status["resets_on_time_jump"] == "1"
    assert status["samples_outlier_stamp"] == "0"  # the held samples started the new segment
    assert "header stamps jumped" in session.output
    start = samples["box"][0][0]
    assert times.max() > start + 0.3 and times.min() < start - 25  # both segments published


def _run_node_on(
    tmp_path: Path, scene: Scene, send_frame, speed: float | None = None
) -> tuple[object, dict[str, str]]:
    """Start the node on `scene`, call `send_frame(publishers, k)` for every frame of the
    motion (`speed` x real time; None: as fast as the node computes them), return the decoded
    phases and the last diagnostics."""
    frames = int(3.0 * RATE)
    with node_session(tmp_path, scene) as session:
        start = time.monotonic()
        for k in range(frames):
            send_frame(session.publishers, k)
            if speed is None:
                keep_pace(session.recorder, k + 1, 5, session.node)
            else:
                time.sleep(max(0.0, start + (k + 1) / (speed * RATE) - time.monotonic()))
        # Stamped on arrival, a timed run may merge a few samples into one frame.
        session.settle(frames if speed is None else int(0.9 * frames))
        assert session.node.poll() is None, "the node died"
        return decode_phase_arrays(list(session.recorder.phases)), session.status()


def test_tf_and_transform_stamped_input_give_the_same_phases_as_pose_stamped_input(
    tmp_path: Path,
) -> None:
    samples = motion(seconds=3.0)
    scene = dataclasses.replace(SCENE, objects=("box", "plate"))

    def pose(body: str, k: int) -> tuple:
        stamp, position, quat = samples[body][k]
        return to_time(stamp), position, quat

    def send_poses(publishers, k: int) -> None:
        for body in PUBLISHED:
            publishers[body].publish(pose_stamped(*samples[body][k]))

    def transform(body: str, k: int, child_frame_id: str) -> TransformStamped:
        (sec, nanosec), position, quat = pose(body, k)
        message = TransformStamped()
        message.header.frame_id = "world"
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        message.child_frame_id = child_frame_id
        t = message.transform.translation
        t.x, t.y, t.z = position
        r = message.transform.rotation
        r.x, r.y, r.z, r.w = quat
        return message

    def send_tf(publishers, k: int) -> None:
        message = TFMessage()
        for body in (*PUBLISHED, "not_in_the_scene"):
            child = f"/{body}" if body == "box" else body  # a leading / too
            message.transforms.append(transform(body if body in samples else "box", k, child))
        publishers["tf"].publish(message)

    def send_transforms(publishers, k: int) -> None:
        for body in PUBLISHED:
            publishers[body].publish(transform(body, k, body))

    # Paced by the node's output: the runs must agree sample for sample, and a node that fell
    # behind on a loaded machine would lose samples in its queues.
    by_pose, pose_status = _run_node_on(tmp_path, scene, send_poses)
    tf_scene = dataclasses.replace(scene, tf_topic="/tf")
    by_tf, tf_status = _run_node_on(tmp_path, tf_scene, send_tf)
    # natnet_ros2's layout: TransformStamped on /<body>/pose_stamped.
    natnet = dataclasses.replace(
        scene, pose_topic="/{body}/pose_stamped", pose_type="TransformStamped"
    )
    by_transforms, transforms_status = _run_node_on(tmp_path, natnet, send_transforms)
    for other, status in ((by_tf, tf_status), (by_transforms, transforms_status)):
        assert pose_status["samples_accepted"] == status["samples_accepted"] == str(5 * 360)
        n = min(len(by_pose.frame_indices), len(other.frame_indices))
        assert n > 200
        np.testing.assert_array_equal(other.frame_indices[:n], by_pose.frame_indices[:n])
        np.testing.assert_array_equal(other.states[:, :n], by_pose.states[:, :n])
        np.testing.assert_array_equal(other.probabilities[:, :n], by_pose.probabilities[:, :n])
    assert by_pose.states.any()


def test_header_less_pose_input_is_stamped_on_arrival(tmp_path: Path) -> None:
    """geometry_msgs/Pose has no stamp: the node stamps samples when they arrive (its clock),
    so sent at real time they form the motion's frames and its phases."""
    samples = motion(seconds=3.0)
    scene = dataclasses.replace(SCENE, objects=("box", "plate"))

    def send_poses(publishers, k: int) -> None:
        for body in PUBLISHED:
            publishers[body].publish(pose_stamped(*samples[body][k]))

    def send_plain(publishers, k: int) -> None:
        for body in PUBLISHED:
            publishers[body].publish(pose_stamped(*samples[body][k]).pose)

    by_pose, _ = _run_node_on(tmp_path, scene, send_poses, speed=1.0)
    plain = dataclasses.replace(scene, pose_topic="/plain/{body}", pose_type="Pose")
    by_plain, status = _run_node_on(tmp_path, plain, send_plain, speed=1.0)
    share_pose = by_pose.states.mean(axis=1)
    share_plain = by_plain.states.mean(axis=1)
    print(
        f"\nPose input: {status['samples_accepted']} of {5 * 360} samples accepted, "
        f"{len(by_plain.frame_indices)} frames (PoseStamped {len(by_pose.frame_indices)}); "
        f"shares in phase {share_plain.round(3)} (PoseStamped {share_pose.round(3)})"
    )
    assert int(status["samples_accepted"]) >= 0.9 * 5 * 360  # arrival jitter may merge some
    assert status["callback_errors"] == "0"
    assert abs(len(by_plain.frame_indices) - len(by_pose.frame_indices)) < 0.1 * 360
    # The same motion, so the same share of frames in a phase per pair (timing jitter aside).
    assert share_pose.max() > 0.2
    np.testing.assert_allclose(share_plain, share_pose, atol=0.1)
