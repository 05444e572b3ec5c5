"""`interaction-segmenter analyze` on one bag: output checks before the work, a bag whose
header stamps jump (an error, or analysed part by part with --split-on-time-jump), the time
origin and metadata of the results, and finding the scene by the bag."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from support.bags import jumped_copy

from interaction_segmenter.cli import main
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.io.labels import SCHEMA_VERSION, load_results

BAG = paths.bags_dir() / "assembly_s5_brisk"
SCENE = paths.bags_dir() / "assembly_s5_brisk.scene.yaml"


def test_unusable_out_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    started = time.monotonic()
    for out in (a_file, a_file / "under"):
        assert main(["analyze", "--scene", str(SCENE), "--bag", str(BAG), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "is a file, not a folder" in err and "Traceback" not in err
    assert time.monotonic() - started < 5  # refused at once, not after reading the bag
    existing = tmp_path / "done"
    existing.mkdir()
    (existing / "results.json").write_text("{}")
    args = ["analyze", "--scene", str(SCENE), "--bag", str(BAG), "--out", str(existing)]
    assert main(args) == 2
    assert "exists (use --force to overwrite)" in capsys.readouterr().err


def test_a_bag_with_a_stamp_jump_is_analysed_part_by_part_on_request(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = jumped_copy(BAG, tmp_path / "jumped", shift_s=60)
    shutil.copy(SCENE, tmp_path / "jumped.scene.yaml")
    args = ["analyze", "--scene", str(SCENE), "--bag", str(bag), "--no-plots"]
    assert main([*args, "--out", str(tmp_path / "refused")]) == 2
    err = capsys.readouterr().err
    assert "jump from" in err and "--split-on-time-jump" in err
    out = tmp_path / "parts"
    assert main([*args, "--out", str(out), "--split-on-time-jump"]) == 0
    first = json.loads((out / "segment_0" / "results.json").read_text())
    second = json.loads((out / "segment_1" / "results.json").read_text())
    ends = [iv[1] for p in first["phases"] for iv in p["intervals"]]
    starts = [iv[0] for p in second["phases"] for iv in p["intervals"]]
    assert ends and starts and min(starts) > max(ends)  # the second part is 60 s later
    assert (out / "segment_1" / "results.mcap").is_file()


def test_an_epoch_stamped_bag_gets_one_time_origin_and_its_scene_from_the_bag_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Stamps on the epoch clock: results.json keeps the bag clock with t0 (and the schema
    version, units, quaternion order) in its metadata; the table prints t - t0. No --scene:
    the scene.yaml inside the bag folder is found, as `run` finds it."""
    epoch = 1_700_000_000
    bag = jumped_copy(BAG, tmp_path / "epoch", shift_s=epoch, after=-1.0)  # every stamp
    shutil.copy(SCENE, bag / "scene.yaml")
    out = tmp_path / "out"
    assert main(["analyze", "--bag", str(bag), "--out", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / "results.json").read_text())
    metadata = data["metadata"]
    assert metadata["schema_version"] == SCHEMA_VERSION
    assert metadata["t0"] == pytest.approx(epoch, abs=0.01)  # the first frame, bag clock
    assert "x y z w" in metadata["units"]["rotation"]
    assert metadata["bag"] == "epoch" and metadata["scene"] == "scene.yaml"
    t0 = metadata["t0"]
    assert f"times in s since t0 = {t0:.3f} s" in printed
    hand = next(p for p in data["phases"] if p["a"] == "right_hand" and p["intervals"])
    first, last = hand["intervals"][0]
    assert first > epoch  # the file keeps the bag clock, as the labels do
    row = next(
        line for line in printed.splitlines() if line.startswith(f"right_hand – {hand['b']}")
    )
    assert f"{first - t0:.2f}-{last - t0:.2f}" in row  # the table: seconds since t0
    assert "q (x, y, z, w) = (" in printed
    loaded = load_results(out / "results.json")  # the file reads back, metadata included
    assert loaded.metadata["t0"] == t0


def test_results_files_of_a_newer_schema_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"metadata": {"schema_version": SCHEMA_VERSION + 1}, "phases": []}))
    with pytest.raises(FileFormatError, match="newer than this interaction_segmenter reads"):
        load_results(path)
    path.write_text(json.dumps({"metadata": {"t0": "soon"}, "phases": []}))
    with pytest.raises(FileFormatError, match=r"metadata.t0: expected a number"):
        load_results(path)


def test_a_missing_bag_is_named_as_such_not_as_a_missing_scene(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for command in (["analyze", "--out", str(tmp_path / "o")], ["run"]):
        assert main([*command, "--bag", str(tmp_path / "nope")]) == 2
        err = capsys.readouterr().err
        assert "nope: no such bag" in err and "scene" not in err, err


def test_two_processes_write_the_files_of_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--processes 2` (the pairs split, results.mcap written in a child beside the plots)
    gives byte-identical files; `--processes 0` is refused."""
    args = ["analyze", "--scene", str(SCENE), "--bag", str(BAG)]
    for processes in (1, 2):
        out = tmp_path / str(processes)
        assert main([*args, "--out", str(out), "--processes", str(processes)]) == 0
    for name in ("results.json", "results.mcap", "foxglove_layout.json"):
        assert (tmp_path / "1" / name).read_bytes() == (tmp_path / "2" / name).read_bytes(), name
    assert (tmp_path / "2" / "phases.png").stat().st_size > 0
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "0"), "--processes", "0"]) == 2
    assert "--processes must be >= 1" in capsys.readouterr().err


def test_processes_per_bag_leaves_cores_to_the_workers() -> None:
    from interaction_segmenter.phases.batch import processes_per_bag

    cores = len(os.sched_getaffinity(0))
    assert processes_per_bag(None, 1, cluster=False) == (2 if cores >= 2 else 1)
    assert processes_per_bag(None, cores, cluster=False) == 1  # every core runs a bag already
    assert processes_per_bag(None, 1, cluster=True) == 1
    assert processes_per_bag(3, 8, cluster=False) == 3  # asked for: given


def test_the_paper_decoder_writes_the_paper_preset_s_results(tmp_path: Path) -> None:
    from interaction_segmenter.phases.analysis import analyze_tracks
    from interaction_segmenter.phases.pipeline import analyze_bag
    from interaction_segmenter.phases.settings import decoder_preset

    out = tmp_path / "paper"
    args = ["analyze", "--scene", str(SCENE), "--bag", str(BAG), "--out", str(out)]
    assert main([*args, "--decoder", "paper", "--no-plots", "--no-mcap"]) == 0
    written = load_results(out / "results.json")
    shipped = analyze_bag(SCENE, BAG)
    paper, _ = analyze_tracks(shipped.tracks, shipped.scene, decoder_preset(shipped.model, "paper"))
    assert [(p.a, p.b) for p in written.phases] == [(p.a, p.b) for p in paper.phases]
    for ours, theirs in zip(written.phases, paper.phases, strict=True):
        assert len(ours.intervals) == len(theirs.intervals), (ours.a, ours.b)
        np.testing.assert_allclose(
            np.reshape(ours.intervals, (-1, 2)), np.reshape(theirs.intervals, (-1, 2)), atol=1e-6
        )
    # Not the shipped decision: the object pairs come from their CRF, not the rigid tracker.
    assert any(
        p.intervals != q.intervals
        for p, q in zip(paper.phases, shipped.results.phases, strict=True)
    )
