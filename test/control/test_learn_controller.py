"""`learn-controller` end to end on simulated bags, and controller.json validation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from interaction_segmenter.cli import main
from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.control.model_file import controller_from_dict, load_controller
from interaction_segmenter.sim.bags import write_kinesthetic
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic


@pytest.fixture(scope="module")
def learned_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str], list]:
    root = tmp_path_factory.mktemp("learn")
    sim = simulate_kinesthetic(11, kinesthetic_style("grating", n_demonstrations=4))
    files = write_kinesthetic(sim, root, "g")
    bags = [str(f.bag) for f in files]
    args = ["learn-controller", "--scene", str(files[0].scene)]
    for bag in bags:
        args += ["--bag", bag]
    assert main([*args, "--out", str(root / "out")]) == 0
    return root / "out", bags, sim.demonstrations


def test_outputs_and_segments_on_each_bag_clock(learned_dir: tuple[Path, list[str], list]) -> None:
    out, bags, demos = learned_dir
    for name in ("aligned", "criteria", "segmentation", "stiffness"):
        assert (out / f"{name}.png").stat().st_size > 10_000
    segments = json.loads((out / "segments.json").read_text())["demos"]
    assert sorted(segments) == sorted(bags)
    for bag, demo in zip(bags, demos, strict=True):
        found = segments[bag]["segments"]
        ends = [s["t_end"] for s in found[:-1]]
        assert len(ends) == len(demo.boundaries)
        assert np.abs(np.subtract(ends, demo.boundaries)).max() < 0.1
        assert [s["axes"]["z"] for s in found] == ["position", "force", "position"]
        assert [s["reference"] for s in found] == ["grater", "grater", "bowl"]
        assert set(found[0]["stiffness"]) == {"x", "y", "z"}


def test_controller_file_round_trip(learned_dir: tuple[Path, list[str], list]) -> None:
    out, bags, _ = learned_dir
    model = load_controller(out / "controller.json")
    assert model.reference_demo in bags
    again = controller_from_dict(json.loads(json.dumps(model.to_dict())))
    assert [s.t_end for s in again.segments] == [s.t_end for s in model.segments]
    assert again.force_models[1].regressions.keys() == {"z"}
    # a SEDS field per reaching segment (the two without contact), kept by the round trip
    assert sorted(model.reaching) == sorted(again.reaching) == [0, 2]
    assert model.reference_path is not None and again.reference_path is not None
    np.testing.assert_allclose(again.reference_path, model.reference_path, atol=1e-6)
    np.testing.assert_allclose(again.reference_features, model.reference_features, atol=1e-6)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("segments"), "missing 'segments'"),
        (lambda d: d["segments"][0]["axes"].pop("x"), "segments[0].axes"),
        (lambda d: d["segments"][0].update(reference="table"), "not in references"),
        (lambda d: d["stiffness_profile"][3].__setitem__(0, float("nan")), "NaN"),
        (lambda d: d.update(version=9), "version"),
        (lambda d: d["alignment"].update(scale=[0.0] * len(d["alignment"]["scale"])), "scale"),
    ],
)
def test_malformed_controller_files_name_the_field(
    learned_dir: tuple[Path, list[str], list], edit, message: str, tmp_path: Path
) -> None:
    out, _, _ = learned_dir
    data = json.loads((out / "controller.json").read_text())
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_controller(path)


def test_command_errors_are_one_line(
    learned_dir: tuple[Path, list[str], list], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, bags, _ = learned_dir
    scene = Path(bags[0]).parent / "g_demo0.scene.yaml"
    out = tmp_path / "out"
    assert (
        main(["learn-controller", "--scene", str(scene), "--bag", bags[0], "--out", str(out)]) == 2
    )
    assert "at least two --bag" in capsys.readouterr().err
    no_ee = tmp_path / "no_ee.scene.yaml"
    text = scene.read_text().replace("end_effector: ee\n", "")
    no_ee.write_text(text.replace("body_topics: {ee: /ee/pose}\n", ""))
    assert (
        main(
            [
                "learn-controller",
                "--scene",
                str(no_ee),
                "--bag",
                bags[0],
                "--bag",
                bags[1],
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert "end_effector" in capsys.readouterr().err
    learned_out, _, _ = learned_dir  # an existing, non-empty --out needs --force
    args = ["learn-controller", "--scene", str(scene), "--bag", bags[0], "--bag", bags[1]]
    assert main([*args, "--out", str(learned_out)]) == 2
    assert "--force" in capsys.readouterr().err
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        load_controller(tmp_path / "broken.json")


def test_shipped_wiping_bags_three_demos_no_objects(tmp_path: Path) -> None:
    """Three demonstrations, no object poses, F/T at 80-100 Hz with stale stretches."""
    from interaction_segmenter.common import paths

    bags = [paths.bags_dir() / f"kinesthetic_wiping_s2_demo{i}" for i in range(3)]
    scene = paths.bags_dir() / "kinesthetic_wiping_s2_demo0.scene.yaml"
    args = ["learn-controller", "--scene", str(scene)]
    for bag in bags:
        args += ["--bag", str(bag)]
    assert main([*args, "--out", str(tmp_path), "--no-plots"]) == 0
    found = json.loads((tmp_path / "segments.json").read_text())["demos"]
    for bag in bags:
        truth = json.loads(bag.with_name(bag.name + ".truth.json").read_text())
        segments = found[str(bag)]["segments"]
        ends = [s["t_end"] for s in segments[:-1]]
        assert len(ends) == len(truth["boundaries"])
        errors = np.abs(np.subtract(ends, truth["boundaries"])) / truth["duration"]
        assert errors.max() < 0.04
        assert [s["reference"] for s in segments] == ["world"] * 3
        assert [s["axes"]["z"] for s in segments] == ["position", "force", "position"]


def test_extensions_compete_for_the_axes(
    learned_dir: tuple[Path, list[str], list], tmp_path: Path
) -> None:
    _, bags, _ = learned_dir
    scene = Path(bags[0]).parent / "g_demo0.scene.yaml"
    args = ["learn-controller", "--scene", str(scene), "--no-plots"]
    for bag in bags:
        args += ["--bag", bag]
    args += ["--extension", "torque", "--extension", "velocity", "--out", str(tmp_path / "x")]
    assert main(args) == 0
    model = load_controller(tmp_path / "x" / "controller.json")
    assert model.settings.extensions == ("torque", "velocity")
    modes = {m for s in model.segments for m in s.modes.values()}
    assert modes <= {"position", "force", "velocity"}
    # The contact is still found: the grate segment presses along z.
    assert any(s.modes["z"] == "force" for s in model.segments)
