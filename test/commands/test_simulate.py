"""`interaction-segmenter simulate`: files written, plots drawn, user errors reported."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from interaction_segmenter.cli import main
from interaction_segmenter.commands.simulate import SHIPPED_SET
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.scene import load_scene


def test_simulate_glove_with_plot(tmp_path: Path) -> None:
    assert (
        main(["simulate", "--family", "glove", "--seed", "3", "--out", str(tmp_path), "--plot"])
        == 0
    )
    png = tmp_path / "glove_s3.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 10_000
    scene = load_scene(tmp_path / "glove_s3.scene.yaml")
    recording, _ = read_recording(tmp_path / "glove_s3", scene, warn=False)
    assert len(recording.streams[scene.joint_state_topic].stamps) >= 350
    assert (tmp_path / "glove_s3.truth.json").stat().st_size > 0


def test_simulate_kinesthetic_with_plot(tmp_path: Path) -> None:
    args = ["simulate", "--family", "kinesthetic", "--seed", "2", "--demonstrations", "2"]
    assert main([*args, "--out", str(tmp_path), "--name", "k", "--plot"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["k_demo0", "k_demo1"]
    assert (tmp_path / "k.png").stat().st_size > 10_000


def test_simulate_assembly_with_plot_is_deterministic(tmp_path: Path) -> None:
    args = ["simulate", "--family", "assembly", "--seed", "2", "--style", "brisk", "--parts", "3"]
    assert main([*args, "--out", str(tmp_path / "one"), "--plot"]) == 0
    assert main([*args, "--out", str(tmp_path / "two")]) == 0
    assert (tmp_path / "one" / "assembly_s2.png").stat().st_size > 10_000
    for suffix in (".labels.json", ".scene.yaml"):
        first = (tmp_path / "one" / f"assembly_s2{suffix}").read_bytes()
        assert first == (tmp_path / "two" / f"assembly_s2{suffix}").read_bytes()
    scene = load_scene(tmp_path / "one" / "assembly_s2.scene.yaml")
    one, _ = read_recording(tmp_path / "one" / "assembly_s2", scene, warn=False)
    two, _ = read_recording(tmp_path / "two" / "assembly_s2", scene, warn=False)
    for body in scene.bodies:
        np.testing.assert_array_equal(one.bodies[body].positions, two.bodies[body].positions)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--family", "assembly", "--seed", "1", "--parts", "9"], "--parts"),
        (["--family", "glove", "--seed", "1", "--style", "brisk"], "--style"),
        (["--family", "glove", "--seed", "1", "--third-hand"], "--third-hand"),
        (["--family", "glove"], "--seed"),
        (["--shipped-set", "--family", "glove"], "--shipped-set"),
        (["--family", "kinesthetic", "--seed", "1", "--demonstrations", "0"], "--demonstrations"),
    ],
)
def test_user_errors(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", *args, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_shipped_set_names_are_unique_and_the_demo_is_first() -> None:
    names = [item.name for item in SHIPPED_SET]
    assert len(set(names)) == len(names)
    assert names[0] == "assembly_demo"
    assert {item.family for item in SHIPPED_SET} == {"assembly", "kinesthetic", "glove"}
