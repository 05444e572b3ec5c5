"""results.mcap read back with rosbags and checked against the analysis that wrote it.

Two recordings: the shipped assembly_s5_brisk (real phases, hand-object and object-object
pairs, constraints; some bodies occluded), and a small bag whose samples lie exactly on the
frame clock, so that the file's poses must be the input messages themselves (stamps and
values), an independent truth.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from interaction_segmenter.common import paths
from interaction_segmenter.common.stamps import seconds_to_nanoseconds
from interaction_segmenter.common.types import BodySamples, Scene
from interaction_segmenter.io.bag_source import count_lost_messages, opened_selection
from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.live_results import decode_constraint_array, decode_phase_arrays
from interaction_segmenter.phases.pipeline import Analysis, analyze_bag, write_outputs
from interaction_segmenter.phases.results_bag import results_topics
from interaction_segmenter.phases.visualization import constraint_frame

STORE = project_typestore()
BAG = paths.bags_dir() / "assembly_s5_brisk"


@dataclass
class Written:
    analysis: Analysis
    out: Path
    # topic -> [(log time ns, raw CDR, decoded message)] in file order
    messages: dict[str, list[tuple[int, bytes, Any]]]
    qos_latched: dict[str, bool]


def write_and_read(analysis: Analysis, out: Path) -> Written:
    write_outputs(analysis, out, None, plots=False, force=False)
    messages: dict[str, list[tuple[int, bytes, Any]]] = defaultdict(list)
    with AnyReader([out / "results.mcap"], default_typestore=STORE) as reader:
        latched = {
            c.topic: any(q.durability.name == "TRANSIENT_LOCAL" for q in c.ext.offered_qos_profiles)
            for c in reader.connections
        }
        for connection, log_ns, raw in reader.messages():
            raw = bytes(raw)
            message = STORE.deserialize_cdr(raw, connection.msgtype)
            messages[connection.topic].append((log_ns, raw, message))
    return Written(analysis, out, dict(messages), latched)


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Written:
    analysis = analyze_bag(paths.bags_dir() / "assembly_s5_brisk.scene.yaml", BAG)
    return write_and_read(analysis, tmp_path_factory.mktemp("shipped") / "out")


RATE = 120.0
GRID_SCENE = Scene(
    rate_hz=RATE, pose_topic="/grid/{body}/pose", hands={"hand": ("f1", "f2", "f3")},
    objects=("box", "plate"),
)  # fmt: skip


def grid_samples() -> dict[str, BodySamples]:
    """On the frame clock: the hand carries the box, the plate is put on the box and moves
    with it; the plate is occluded for 0.25 s (longer than the frame clock bridges)."""
    k = np.arange(int(8 * RATE)) + 12_000
    t = k / RATE  # the frame clock's own times
    s = t - t[0]
    hand = np.stack([0.3 * np.sin(1.5 * s), 0.2 * np.cos(s), 0.1 + 0.05 * np.sin(2 * s)], 1)
    carried = (s >= 1.0) & (s < 6.0)
    box = np.where(carried[:, None], hand + np.array([0.05, 0, 0]), np.nan)
    box[s < 1.0] = box[carried][0]
    box[s >= 6.0] = box[carried][-1]
    plate = np.where((s >= 2.0)[:, None], box + np.array([0, 0.06, 0.02]), [0.0, 0.5, 0.0])
    rng = np.random.default_rng(1)
    # A fixed rotation sent with random signs (q and -q are one rotation; the frame clock
    # makes the signs continuous, so the file's quaternions may differ in sign only).
    turn = np.tile([0.1, -0.3, 0.5, 0.8] / np.linalg.norm([0.1, -0.3, 0.5, 0.8]), (len(t), 1))
    turn *= rng.choice([-1.0, 1.0], size=(len(t), 1))
    still = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    samples = {}
    for i, finger in enumerate(("f1", "f2", "f3")):
        samples[finger] = BodySamples(t, hand + np.array([0.0, 0.01 * (i - 1), 0.02]), turn)
    samples["box"] = BodySamples(t, box, still)
    seen = (s < 4.0) | (s >= 4.25)
    samples["plate"] = BodySamples(t[seen], plate[seen], still[seen])
    return samples


@pytest.fixture(scope="module")
def on_the_grid(tmp_path_factory: pytest.TempPathFactory) -> tuple[Written, dict[str, BodySamples]]:
    folder = tmp_path_factory.mktemp("grid")
    samples = grid_samples()
    write_bag(folder / "bag", GRID_SCENE, samples)
    save_scene(GRID_SCENE, folder / "scene.yaml")
    analysis = analyze_bag(folder / "scene.yaml", folder / "bag")
    return write_and_read(analysis, folder / "out"), samples


def both(shipped: Written, on_the_grid: tuple[Written, Any]) -> Iterator[Written]:
    yield shipped
    yield on_the_grid[0]


def stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def frame_ns(analysis: Analysis) -> np.ndarray:
    return seconds_to_nanoseconds(analysis.tracks.times)


# --- the file ---------------------------------------------------------------------------


def test_the_results_are_one_regular_mcap_file_with_every_topic(
    shipped: Written, on_the_grid: tuple[Written, Any]
) -> None:
    for written in both(shipped, on_the_grid):
        path = written.out / "results.mcap"
        assert path.is_file() and not path.is_symlink()
        assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"
        assert sorted(p.name for p in written.out.iterdir()) == [
            "foxglove_layout.json",
            "results.json",
            "results.mcap",
        ]  # no folder, no temporary left behind
        assert set(written.messages) <= set(results_topics(written.analysis.scene))
        for topic in ("/tf", "/interaction_markers", "/tf_static", "/constraints"):
            assert written.messages[topic], topic
        # What the replay reads: every announced message is readable.
        with opened_selection(path) as selection:
            assert count_lost_messages(selection.reader, selection.topics) == {}


def test_every_message_is_logged_at_a_frame_time_equal_to_its_header_stamp(
    shipped: Written,
) -> None:
    frames = set(frame_ns(shipped.analysis).tolist())
    for topic, entries in shipped.messages.items():
        for log_ns, _raw, message in entries:
            assert log_ns in frames, topic
            headers = (
                [t.header for t in message.transforms]
                if hasattr(message, "transforms")
                else [m.header for m in message.markers]
                if hasattr(message, "markers")
                else [message.header]
            )
            for header in headers:
                if header.frame_id != "" or topic != "/constraint_markers":
                    assert stamp_ns(header) == log_ns, topic


# --- poses and tf -----------------------------------------------------------------------


def test_every_pose_the_analysis_used_is_there_with_its_stamp_and_values(
    shipped: Written,
) -> None:
    analysis = shipped.analysis
    tracks, times_ns = analysis.tracks, frame_ns(analysis)
    assert not tracks.valid.all(), "the bag should have occluded frames"
    for b, body in enumerate(tracks.bodies):
        entries = shipped.messages[analysis.scene.topic_of(body)]
        valid = np.flatnonzero(tracks.valid[b])
        assert [log for log, _, _ in entries] == times_ns[valid].tolist(), body
        assert [stamp_ns(m.header) for _, _, m in entries] == times_ns[valid].tolist()
        assert {m.header.frame_id for _, _, m in entries} == {"world"}
        position = [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for *_, m in entries]
        q = [[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
              m.pose.orientation.w] for *_, m in entries]  # fmt: skip
        np.testing.assert_array_equal(position, tracks.positions[b, valid])
        np.testing.assert_array_equal(q, tracks.quaternions[b, valid])


def test_input_samples_on_the_frame_clock_come_out_as_they_went_in(
    on_the_grid: tuple[Written, dict[str, BodySamples]],
) -> None:
    written, samples = on_the_grid
    for body, sample in samples.items():
        entries = written.messages[GRID_SCENE.topic_of(body)]
        assert [stamp_ns(m.header) for *_, m in entries] == seconds_to_nanoseconds(
            sample.stamps
        ).tolist(), body
        position = [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for *_, m in entries]
        np.testing.assert_allclose(position, sample.positions, rtol=0, atol=1e-12)
        q = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                       m.pose.orientation.w] for *_, m in entries])  # fmt: skip
        sign = np.sign(np.sum(q * sample.quaternions, axis=1))[:, None]  # q and -q: one pose
        np.testing.assert_allclose(q * sign, sample.quaternions, rtol=0, atol=1e-12)
    # The plate's 0.25 s occlusion: no pose and no transform of it in those frames.
    plate = written.messages[GRID_SCENE.topic_of("plate")]
    assert len(plate) == len(samples["plate"].stamps) < len(samples["box"].stamps)


def test_tf_holds_every_body_seen_in_a_frame_as_its_pose(
    shipped: Written, on_the_grid: tuple[Written, Any]
) -> None:
    for written in both(shipped, on_the_grid):
        analysis = written.analysis
        tracks, times_ns = analysis.tracks, frame_ns(analysis)
        entries = written.messages["/tf"]
        assert [log for log, _, _ in entries] == times_ns[tracks.valid.any(axis=0)].tolist()
        frame_of = {t: k for k, t in enumerate(times_ns.tolist())}
        for log_ns, _raw, message in entries:
            k = frame_of[log_ns]
            children = [t.child_frame_id for t in message.transforms]
            assert children == [b for i, b in enumerate(tracks.bodies) if tracks.valid[i, k]]
            for transform in message.transforms:
                b = tracks.index(transform.child_frame_id)
                assert transform.header.frame_id == "world"
                t, r = transform.transform.translation, transform.transform.rotation
                np.testing.assert_array_equal([t.x, t.y, t.z], tracks.positions[b, k])
                np.testing.assert_array_equal([r.x, r.y, r.z, r.w], tracks.quaternions[b, k])


# --- markers ----------------------------------------------------------------------------


def pair_truth(analysis: Analysis) -> dict[tuple[str, int], tuple[np.ndarray, Any]]:
    """(namespace, id) -> (states (T,), endpoints function frame -> (start, end) or None)."""
    trace, tracks, layout = analysis.trace, analysis.tracks, analysis.layout
    kinds = {0: "finger_object", 1: "object_object"}
    truth: dict[tuple[str, int], tuple[np.ndarray, Any]] = {}
    counters: dict[str, int] = defaultdict(int)

    def position(body: str, k: int) -> np.ndarray | None:
        b = tracks.index(body)
        return tracks.positions[b, k] if tracks.valid[b, k] else None

    for p, (a, b) in enumerate(trace.pairs):
        ns = kinds[int(layout.kind[p])]
        truth[ns, counters[ns]] = (
            trace.states[p],
            lambda k, a=a, b=b: (position(a, k), position(b, k)),
        )
        counters[ns] += 1
    for h, (hand, obj) in enumerate(trace.hand_pairs):
        fingers = analysis.scene.hands[hand]

        def ends(k: int, fingers=fingers, obj=obj) -> tuple[Any, Any]:
            seen = [position(f, k) for f in fingers]
            centroid = None if any(s is None for s in seen) else np.mean(seen, axis=0)
            return centroid, position(obj, k)

        truth["hand_object", h] = (trace.hand_states[h], ends)
    return truth


def test_pair_lines_are_drawn_exactly_while_the_pair_is_active_and_deleted_when_it_ends(
    shipped: Written, on_the_grid: tuple[Written, Any]
) -> None:
    for written in both(shipped, on_the_grid):
        analysis = written.analysis
        times_ns = frame_ns(analysis)
        frame_of = {t: k for k, t in enumerate(times_ns.tolist())}
        added: dict[tuple[str, int], list[int]] = defaultdict(list)
        deleted: dict[tuple[str, int], list[int]] = defaultdict(list)
        truth = pair_truth(analysis)
        for log_ns, _raw, message in written.messages["/interaction_markers"]:
            k = frame_of[log_ns]
            assert message.markers, "a marker message with nothing in it"
            for marker in message.markers:
                key = (marker.ns, marker.id)
                if marker.action == 2:  # DELETE
                    deleted[key].append(k)
                    continue
                assert marker.action == 0 and marker.type == 5  # ADD a LINE_LIST
                assert marker.header.frame_id == "world"
                assert marker.lifetime.sec + marker.lifetime.nanosec > 0
                added[key].append(k)
                start, end = truth[key][1](k)
                got = [[p.x, p.y, p.z] for p in marker.points]
                if start is not None and end is not None:
                    np.testing.assert_allclose(got, [start, end], rtol=0, atol=1e-12)
        kinds_active = set()
        for key, (states, _ends) in truth.items():
            active = np.flatnonzero(states).tolist()
            ended = np.flatnonzero(states[:-1] & ~states[1:]) + 1
            assert added.get(key, []) == active, key
            assert deleted.get(key, []) == ended.tolist(), key
            if active:
                kinds_active.add(key[0])
        assert kinds_active == {"finger_object", "hand_object", "object_object"}
        assert set(added) | set(deleted) <= set(truth)


def test_body_markers_come_first_and_every_second_in_the_bodies_frames(shipped: Written) -> None:
    analysis = shipped.analysis
    times = analysis.tracks.times
    entries = shipped.messages["/body_markers"]
    logs = np.array([log for log, _, _ in entries]) * 1e-9
    assert logs[0] == pytest.approx(times[0])
    assert np.diff(logs) == pytest.approx(np.ones(len(logs) - 1), abs=1.5 / RATE)
    assert logs[-1] >= times[-1] - 1.0
    for *_, message in entries:
        assert [m.header.frame_id for m in message.markers] == list(analysis.tracks.bodies)
        assert all(m.frame_locked and m.action == 0 for m in message.markers)


# --- constraints and the node's outputs ---------------------------------------------------


def test_constraints_are_on_tf_static_with_their_translation_and_quaternion(
    shipped: Written, on_the_grid: tuple[Written, Any]
) -> None:
    for written in both(shipped, on_the_grid):
        updates = written.analysis.trace.constraint_updates
        assert updates, "the recording should create constraints"
        statics = written.messages["/tf_static"]
        arrays = written.messages["/constraints"]
        markers = written.messages["/constraint_markers"]
        assert len(statics) == len(arrays) == len(markers) == len(updates)
        assert written.qos_latched["/tf_static"] and written.qos_latched["/constraints"]
        for update, (t_log, _, tf), (c_log, c_raw, _), (m_log, _, marker) in zip(
            updates, statics, arrays, markers, strict=True
        ):
            assert t_log == c_log == m_log == int(seconds_to_nanoseconds(update.stamp))
            constraints, _order = decode_constraint_array(c_raw)
            assert [c.parent for c in constraints] == [t.header.frame_id for t in tf.transforms]
            assert [constraint_frame(c.parent, c.child) for c in constraints] == [
                t.child_frame_id for t in tf.transforms
            ]
            by_pair = {(e.parent, e.child): e for e in update.estimates}
            assert set(by_pair) == {(c.parent, c.child) for c in constraints}
            for c, transform in zip(constraints, tf.transforms, strict=True):
                t, r = transform.transform.translation, transform.transform.rotation
                np.testing.assert_array_equal([t.x, t.y, t.z], c.translation)
                np.testing.assert_array_equal([r.x, r.y, r.z, r.w], c.rotation)
                estimate = by_pair[c.parent, c.child]
                np.testing.assert_array_equal([t.x, t.y, t.z], estimate.translation)
                np.testing.assert_array_equal([r.x, r.y, r.z, r.w], estimate.rotation)
            assert marker.markers[0].action == 3  # DELETEALL, then 3 markers per constraint
            assert len(marker.markers) == 1 + 3 * len(constraints)


def test_phase_topics_hold_the_states_the_analysis_found(shipped: Written) -> None:
    trace = shipped.analysis.trace
    pairs = decode_phase_arrays([raw for _, raw, _ in shipped.messages["/interaction_phases"]])
    hands = decode_phase_arrays([raw for _, raw, _ in shipped.messages["/hand_phases"]])
    np.testing.assert_array_equal(pairs.states, trace.states)
    np.testing.assert_array_equal(pairs.probabilities, trace.probabilities)
    np.testing.assert_array_equal(hands.states, trace.hand_states)
    np.testing.assert_array_equal(seconds_to_nanoseconds(pairs.times), frame_ns(shipped.analysis))
    assert pairs.pairs == [tuple(p) for p in trace.pairs]


# --- replay -------------------------------------------------------------------------------


@pytest.mark.ros
def test_the_file_replays_onto_dds_byte_for_byte(shipped: Written, tmp_path: Path) -> None:
    """`interaction-segmenter replay results.mcap` (the rosbag2 reader on a bare .mcap)."""
    import subprocess

    from support.raw_listener import RawListener
    from support.ros_env import VENV_PYTHON, isolated_ros_env

    topics = {
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/constraints": "interaction_segmenter_msgs/msg/ConstraintArray",
        "/constraint_markers": "visualization_msgs/msg/MarkerArray",
        "/body_markers": "visualization_msgs/msg/MarkerArray",
    }
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay"]
    command += [str(shipped.out / "results.mcap"), "--topics", *topics, "--rate", "8"]
    command += ["--wait-for-subscribers", "20", "--quiet"]
    expected = sum(len(shipped.messages[t]) for t in topics)
    with RawListener(env, topics) as listener:
        result = subprocess.run(
            command, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120
        )
        assert result.returncode == 0, result.stderr
        assert listener.wait_for(expected, 10), result.stderr
        for topic in topics:
            # DDS pads a CDR payload to a multiple of 4 bytes.
            want = [raw + bytes(-len(raw) % 4) for _, raw, _ in shipped.messages[topic]]
            assert [r.raw for r in listener.on(topic)] == want, topic


@pytest.mark.parametrize("pose_type", ["TransformStamped", "Pose"])
def test_input_poses_keep_the_scenes_pose_type(
    on_the_grid: tuple[Written, dict[str, BodySamples]], tmp_path: Path, pose_type: str
) -> None:
    """A scene reading TransformStamped or Pose gets its poses back in that type, on the same
    topics, so that the file replays into a node with the same scene."""
    import dataclasses

    from interaction_segmenter.phases.pipeline import results_content
    from interaction_segmenter.phases.results_bag import write_results_file

    written, samples = on_the_grid
    analysis = dataclasses.replace(
        written.analysis, scene=dataclasses.replace(GRID_SCENE, pose_type=pose_type)
    )
    write_results_file(tmp_path / "r.mcap", results_content(analysis))
    msgtype = f"geometry_msgs/msg/{pose_type}"
    with AnyReader([tmp_path / "r.mcap"], default_typestore=STORE) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        box = [
            (t, STORE.deserialize_cdr(raw, c.msgtype))
            for c, t, raw in reader.messages()
            if c.topic == GRID_SCENE.topic_of("box")
        ]
    assert {types[GRID_SCENE.topic_of(b)] for b in GRID_SCENE.bodies} == {msgtype}
    expected = samples["box"]
    assert [t for t, _ in box] == seconds_to_nanoseconds(expected.stamps).tolist()
    if pose_type == "TransformStamped":
        assert {m.child_frame_id for _, m in box} == {"box"}
        assert [stamp_ns(m.header) for _, m in box] == [t for t, _ in box]
        got = [[m.transform.translation.x, m.transform.translation.y, m.transform.translation.z]
               for _, m in box]  # fmt: skip
    else:
        got = [[m.position.x, m.position.y, m.position.z] for _, m in box]
    np.testing.assert_allclose(got, expected.positions, rtol=0, atol=1e-12)


@pytest.mark.parametrize("child_share", [0.5, 0.9])
def test_written_by_two_processes_the_file_is_the_same_byte_for_byte(
    shipped: Written, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, child_share: float
) -> None:
    """A forked child writes the later batches while this process runs `meanwhile` and the
    earlier ones: the file is the one-process file (constraint updates split between them)."""
    import os

    import interaction_segmenter.phases.results_bag as results_bag
    from interaction_segmenter.common.forked import can_fork
    from interaction_segmenter.phases.pipeline import results_content

    assert can_fork()  # else this would test the one-process fallback only
    monkeypatch.setattr(results_bag, "CHUNK_FRAMES", 256)  # many batches
    content = results_content(shipped.analysis)
    assert len(content.trace.constraint_updates) > 2
    results_bag.write_results_file(tmp_path / "one.mcap", content)
    ran_in: list[int] = []
    results_bag.write_results_file_beside(
        tmp_path / "two.mcap",
        content,
        lambda: ran_in.append(os.getpid()),
        child_share=child_share,
    )
    assert ran_in == [os.getpid()]
    assert (tmp_path / "two.mcap").read_bytes() == (tmp_path / "one.mcap").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.mcap", "two.mcap"]  # no part left
