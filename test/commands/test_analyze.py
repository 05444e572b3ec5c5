"""`interaction-segmenter analyze` on one bag: output checks before the work, and a bag whose
header stamps jump (an error, or analysed part by part with --split-on-time-jump)."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest
from support.bags import jumped_copy

from interaction_segmenter.cli import main
from interaction_segmenter.common import paths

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
