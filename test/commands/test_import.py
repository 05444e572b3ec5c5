"""`interaction-segmenter import` end to end: a Motive CSV (the published 1.24 header layout,
Y-up, mm) and a C3D written by ezc3d (three markers per body) made from the poses
of a shipped bag are imported, and `analyze` on the result finds the phases it finds on the
original bag (the truth here: the same poses, only through another program's file)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.mocap_exports import write_c3d_markers, write_glove_take, write_motive_csv

from interaction_segmenter.cli import main
from interaction_segmenter.common import paths
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.scene import load_scene

NAME = "assembly_s5_brisk"
BAG = paths.bags_dir() / NAME
SCENE = paths.bags_dir() / f"{NAME}.scene.yaml"
LABELS = paths.bags_dir() / f"{NAME}.labels.json"
HANDS = [
    "--hand", "right_hand=right_thumb,right_index,right_middle",
    "--hand", "left_hand=left_thumb,left_index,left_middle",
]  # fmt: skip
OFFSETS = np.array([[0.012, 0.0, 0.0], [0.0, 0.015, 0.0], [-0.012, -0.015, 0.01]])


def _intervals(results: Path) -> dict[tuple[str, str], list[list[float]]]:
    data = json.loads(results.read_text())
    return {(p["a"], p["b"]): p["intervals"] for p in data["phases"]}


def _assert_same_phases(found: dict, truth: dict, tolerance_s: float) -> None:
    assert found.keys() == truth.keys()
    for pair, intervals in truth.items():
        assert len(found[pair]) == len(intervals), pair
        assert np.abs(np.array(found[pair]) - np.array(intervals)).max(initial=0) <= tolerance_s


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("original") / "out"
    args = ["analyze", "--bag", str(BAG), "--labels", str(LABELS), "--out", str(out)]
    assert main([*args, "--no-plots", "--no-mcap"]) == 0
    return _intervals(out / "results.json")


def test_motive_csv_import_then_analyze(tmp_path: Path, original: dict, capsys) -> None:
    tracks, _ = read_tracks(BAG, load_scene(SCENE))
    csv_path = tmp_path / "take.csv"
    write_motive_csv(
        csv_path, list(tracks.bodies), tracks.times, tracks.positions, tracks.quaternions,
        tracks.valid, rate_hz=120.0, version="1.24",
    )  # fmt: skip
    bag = tmp_path / "take"
    start = ["--start-time", repr(float(tracks.times[0]))]
    assert main(["import", str(csv_path), "--out", str(bag), *HANDS, *start]) == 0
    printed = capsys.readouterr().out
    assert "Y-up turned to Z-up" in printed and "lengths x 0.001 to metres" in printed
    assert load_scene(tmp_path / "take.scene.yaml") == load_scene(SCENE)
    # A second import onto the same bag is refused without --force, the bag kept whole.
    assert main(["import", str(csv_path), "--out", str(bag)]) == 2
    out = tmp_path / "analyzed"
    args = ["analyze", "--bag", str(bag), "--labels", str(LABELS), "--out", str(out)]
    assert main([*args, "--no-plots", "--no-mcap"]) == 0  # the scene found beside the bag
    _assert_same_phases(_intervals(out / "results.json"), original, tolerance_s=1 / 120 + 1e-6)


def test_c3d_import_of_marker_clusters_then_analyze(tmp_path: Path, original: dict) -> None:
    tracks, _ = read_tracks(BAG, load_scene(SCENE))
    labels, columns = [], []
    for b, body in enumerate(tracks.bodies):
        quaternions = np.where(tracks.valid[b, :, None], tracks.quaternions[b], [0, 0, 0, 1.0])
        rotation = Rotation.from_quat(quaternions)
        for k, offset in enumerate(OFFSETS - OFFSETS.mean(axis=0)):
            labels.append(f"{body}_{k}")
            marker = tracks.positions[b] + rotation.apply(offset)
            columns.append(np.where(tracks.valid[b, :, None], marker, np.nan))
    c3d_path = tmp_path / "take.c3d"
    write_c3d_markers(c3d_path, labels, np.stack(columns, axis=1), 120.0)
    rigid = [
        arg
        for body in tracks.bodies
        for arg in ("--rigid", f"{body}={','.join(f'{body}_{k}' for k in range(3))}")
    ]
    bag = tmp_path / "take"
    start = ["--start-time", repr(float(tracks.times[0]))]
    assert main(["import", str(c3d_path), "--out", str(bag), *HANDS, *rigid, *start]) == 0
    out = tmp_path / "analyzed"
    args = ["analyze", "--bag", str(bag), "--labels", str(LABELS), "--out", str(out)]
    assert main([*args, "--no-plots", "--no-mcap"]) == 0
    found = _intervals(out / "results.json")
    # The bodies' axes are now those of their first complete frame (a C3D has no orientation)
    # and the positions float32 mm: the same phases, their ends within 0.25 s (the finger
    # phases' timing spread against the labels is 0.23 s on this bag).
    _assert_same_phases(found, original, tolerance_s=0.25)


GLOVE = paths.bags_dir() / "glove_s2"


def _segments(out: Path) -> tuple[np.ndarray, list[str]]:
    data = json.loads((out / "segments.json").read_text())
    return np.asarray(data["times"]), data["labels"]


def test_motive_csv_with_a_glove_csv_import_then_segment(tmp_path: Path, capsys) -> None:
    """A mocap export holds no glove stream: `import --glove` adds one from the glove's CSV,
    and `segment` on the result finds the actions it finds on the original bag."""
    scene_file = GLOVE.with_suffix(".scene.yaml")
    take, glove_csv = tmp_path / "take.csv", tmp_path / "glove.csv"
    start = write_glove_take(GLOVE, scene_file, take, glove_csv)
    glove_samples = len(glove_csv.read_text().splitlines()) - 1
    bag = tmp_path / "take"
    args = ["import", str(take), "--out", str(bag), "--glove", str(glove_csv)]
    assert main([*args, "--start-time", repr(start)]) == 2  # which body wears it?
    assert "--glove needs --glove-body" in capsys.readouterr().err
    assert main([*args, "--glove-body", "hand", "--start-time", repr(start)]) == 0
    assert f"{glove_samples} samples of 22 joints" in capsys.readouterr().out
    assert load_scene(tmp_path / "take.scene.yaml") == load_scene(scene_file)
    labels = GLOVE.with_suffix(".labels.json")
    found, truth = tmp_path / "imported", tmp_path / "original"
    for source, out in ((bag, found), (GLOVE, truth)):
        segment = ["segment", "--bag", str(source), "--labels", str(labels), "--out", str(out)]
        assert main([*segment, "--scene", str(tmp_path / "take.scene.yaml")]) == 0
    times, ours = _segments(found)
    truth_times, theirs = _segments(truth)
    np.testing.assert_allclose(times, truth_times, atol=1e-6)  # the glove clock, kept
    # The poses went through a 30 Hz frame clock and Motive's mm: the actions may differ at
    # a boundary frame or two, not more.
    agree = np.mean(np.asarray(ours) == np.asarray(theirs))
    assert agree >= 0.98, agree
    print(f"imported take: {agree:.4f} of the glove frames have the original's action")
