"""simulate -> bag (bag_writer) -> reader (bag_reader) reproduces the simulator's arrays."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from interaction_segmenter.common.types import BodySamples, StreamSamples
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.labels import load_results
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.sim import STYLES, SimulatedAssembly, simulate_assembly
from interaction_segmenter.sim.bags import write_assembly, write_glove, write_kinesthetic
from interaction_segmenter.sim.glove import JOINT_NAMES, JOINT_STATE_TOPIC, simulate_glove
from interaction_segmenter.sim.kinesthetic import KinestheticStyle, simulate_kinesthetic


def assert_same_samples(read: BodySamples, written: BodySamples) -> None:
    np.testing.assert_array_equal(read.stamps, written.stamps)  # exact
    np.testing.assert_array_equal(read.positions, written.positions)  # float64 in CDR
    # Quaternions up to sign (the reader may normalise; the simulator's are unit already).
    dots = np.abs(np.sum(read.quaternions * written.quaternions, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


@pytest.fixture(scope="module")
def assembly() -> SimulatedAssembly:
    return simulate_assembly(3, STYLES["brisk"], n_parts=3)


def test_assembly_round_trip(assembly: SimulatedAssembly, tmp_path: Path) -> None:
    sim = assembly
    files = write_assembly(sim, tmp_path, "assembly_s3")
    assert files.bag == tmp_path / "assembly_s3"
    assert any(files.bag.glob("*.mcap"))
    scene = load_scene(files.scene)
    assert scene == sim.scene
    recording, report = read_recording(files.bag, scene, warn=False)
    assert report.warnings == []
    for body, written in sim.samples.items():
        assert_same_samples(recording.bodies[body], written)
    labels = load_results(files.truth)
    assert labels.phases == sim.labels.phases
    assert labels.assembly_order == sim.labels.assembly_order
    assert len(labels.constraints) == len(sim.labels.constraints)
    for read, written in zip(labels.constraints, sim.labels.constraints, strict=True):
        np.testing.assert_array_equal(read.translation, written.translation)
        assert abs(abs(float(read.rotation @ written.rotation)) - 1.0) < 1e-12


def test_receive_time_is_stamp_plus_a_small_delay(
    assembly: SimulatedAssembly, tmp_path: Path
) -> None:
    sim = assembly
    body = sim.scene.objects[0]
    bag = write_bag(tmp_path / "bag", sim.scene, {body: sim.samples[body]})
    recording, _ = read_recording(bag, sim.scene, stamps="receive", warn=False)
    delay = recording.bodies[body].stamps - sim.samples[body].stamps
    assert delay.min() >= 0.0005 - 1e-9
    assert delay.max() < 0.01
    with pytest.raises(FileExistsError, match="exists"):
        write_bag(bag, sim.scene, {body: sim.samples[body]})


def assert_same_stream(read: StreamSamples, written: StreamSamples) -> None:
    np.testing.assert_array_equal(read.stamps, written.stamps)
    np.testing.assert_array_equal(read.values, written.values)


def test_kinesthetic_round_trip(tmp_path: Path) -> None:
    sim = simulate_kinesthetic(2, KinestheticStyle(n_demonstrations=2))
    files = write_kinesthetic(sim, tmp_path, "kinesthetic_s2")
    assert [f.bag.name for f in files] == ["kinesthetic_s2_demo0", "kinesthetic_s2_demo1"]
    for demo, demo_files in zip(sim.demonstrations, files, strict=True):
        scene = load_scene(demo_files.scene)
        assert scene == sim.scene
        recording, report = read_recording(demo_files.bag, scene, warn=False)
        assert report.warnings == []
        for body, written in demo.samples.items():
            assert_same_samples(recording.bodies[body], written)
        for topic, written in demo.streams.items():
            assert_same_stream(recording.streams[topic], written)
        truth = json.loads(demo_files.truth.read_text())
        assert truth == json.loads(json.dumps(demo.truth_dict()))
        assert truth["boundaries"] == demo.boundaries


def test_glove_round_trip(tmp_path: Path) -> None:
    sim = simulate_glove(4)
    files = write_glove(sim, tmp_path, "glove_s4")
    scene = load_scene(files.scene)
    assert scene == sim.scene
    recording, report = read_recording(files.bag, scene, warn=False)
    assert report.warnings == []
    for body, written in sim.samples.items():
        assert_same_samples(recording.bodies[body], written)
    joints = recording.streams[JOINT_STATE_TOPIC]
    assert_same_stream(joints, sim.streams[JOINT_STATE_TOPIC])
    assert joints.names == JOINT_NAMES
    truth = json.loads(files.truth.read_text())
    assert truth["frames"]["label"] == sim.frame_labels
    assert truth["frames"]["times"] == joints.stamps.tolist()


def test_sqlite3_bags_round_trip_too(assembly: SimulatedAssembly, tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "bag", assembly.scene, assembly.samples, storage="sqlite3")
    assert any(bag.glob("*.db3"))
    recording, report = read_recording(bag, assembly.scene, warn=False)
    assert report.warnings == []
    for body, written in assembly.samples.items():
        assert_same_samples(recording.bodies[body], written)
    with pytest.raises(ValueError, match="storage"):
        write_bag(tmp_path / "other", assembly.scene, assembly.samples, storage="rosbag1")
