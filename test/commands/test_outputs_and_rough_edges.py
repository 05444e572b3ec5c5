"""The commands' files (issue rows: labels bounded and on the bag's clock, --allow-damaged
where the message suggests it, a full disk leaves the previous outputs whole, a lock on --out)
and a new user's rough edges (a misspelt scene key, the scene found next to the bag, times
since t0, no progress bars in a redirected log, one MCAP file and metadata for `segment`)."""

from __future__ import annotations

import errno
import json
from collections import Counter
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from support.bags import damaged_copy

from interaction_segmenter.cli import main
from interaction_segmenter.common import paths
from interaction_segmenter.io.outputs import out_lock
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases import batch, pipeline

BAGS = paths.bags_dir()
ASSEMBLY = BAGS / "assembly_s5_brisk"
GLOVE = BAGS / "glove_s2"
KINESTHETIC = [BAGS / f"kinesthetic_s1_demo{i}" for i in range(3)]


def test_a_misspelt_scene_key_is_named_and_analyze_fails(tmp_path: Path, capsys) -> None:
    scene = tmp_path / "typo.scene.yaml"
    text = (BAGS / "assembly_s5_brisk.scene.yaml").read_text().replace("objects:", "objcts:")
    scene.write_text(text)
    args = ["analyze", "--scene", str(scene), "--bag", str(ASSEMBLY), "--out", str(tmp_path / "o")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "no pair of bodies" in err and "objcts" in err and "did you mean 'objects'" in err
    assert not (tmp_path / "o" / "results.json").exists()


def test_a_full_disk_leaves_the_previous_results_whole(
    tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    args = ["analyze", "--bag", str(ASSEMBLY), "--out", str(out), "--processes", "1"]
    assert main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"results.json", "results.mcap", "phases.png"} <= set(before)
    capsys.readouterr()

    def disk_full(*_: object, **__: object) -> list[Path]:
        # The plots come after results.json and results.mcap: the disk fills up there.
        raise OSError(errno.ENOSPC, "No space left on device", str(out / "phases.png"))

    monkeypatch.setattr(pipeline, "plot_outputs", disk_full)
    assert main([*args, "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir() if ".staged." in p.name] == []


def test_a_second_command_on_the_same_out_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "labels.eaf"
    with out_lock(out):
        args = ["labels", str(BAGS / "glove_s1.labels.json"), "--out", str(out)]
        assert main(args) == 2
        assert "another interaction-segmenter command is writing it" in capsys.readouterr().err
    assert main(args) == 0 and out.is_file()


def test_allow_damaged_is_accepted_where_the_message_suggests_it(tmp_path: Path, capsys) -> None:
    # 4 KB flipped at a third of the demo bag: rosbags skips the damaged chunk without a word.
    bag = damaged_copy(BAGS / "assembly_demo", tmp_path / "demo")
    (tmp_path / "demo.scene.yaml").write_text((BAGS / "assembly_demo.scene.yaml").read_text())
    args = ["analyze", "--bag", str(bag), "--out", str(tmp_path / "o"), "--no-plots", "--no-mcap"]
    assert main(args) == 2
    assert "--allow-damaged reads the rest" in capsys.readouterr().err
    assert main([*args, "--allow-damaged"]) == 0
    assert "LOST (damaged bag)" in capsys.readouterr().out
    for command in ("segment", "learn-controller"):
        with pytest.raises(SystemExit) as parsed:
            main([command, "--allow-damaged", "--help"])
        assert parsed.value.code == 0
        assert "--allow-damaged" in capsys.readouterr().out


def test_segment_finds_its_scene_writes_one_mcap_and_metadata(tmp_path: Path, capsys) -> None:
    out = tmp_path / "seg"
    assert main(["segment", "--bag", str(GLOVE), "--out", str(out)]) == 0
    assert "\r" not in capsys.readouterr().err  # no progress bar in a redirected log
    content = json.loads((out / "segments.json").read_text())
    assert content["metadata"]["schema_version"] >= 1
    assert content["metadata"]["t0"] == content["times"][0]
    assert (out / "segments.mcap").is_file()  # one file, not a rosbag2 folder
    with AnyReader([out / "segments.mcap"]) as reader:
        counts = Counter(c.topic for c, _, _ in reader.messages())
        segments = [c for c in reader.connections if c.topic == "/action_segments"]
        last = None
        for connection, _, raw in reader.messages(connections=segments):
            last = reader.deserialize(raw, connection.msgtype)
    assert counts["/glove/joint_states"] == counts["/action_label"] == len(content["times"])
    assert counts["/mocap/hand/pose"] > 0
    assert last is not None
    assert [s.label for s in last.segments] == [s["label"] for s in content["segments"]]


def test_labels_on_another_clock_or_too_long_are_refused(tmp_path: Path, capsys) -> None:
    labels = tmp_path / "labels.json"
    labels.write_text(json.dumps({"segments": [{"t_start": 1e6, "t_end": 1e6 + 1, "label": "a"}]}))
    args = ["segment", "--bag", str(GLOVE), "--labels", str(labels), "--out", str(tmp_path / "o")]
    assert main(args) == 2
    assert "lies outside the recording" in capsys.readouterr().err
    labels.write_text(json.dumps({"segments": [{"t_start": 1, "t_end": 2, "label": "x" * 10**6}]}))
    assert main([*args, "--force"]) == 2
    assert "at most 200" in capsys.readouterr().err


def test_learn_controller_finds_scenes_and_prints_times_since_t0(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ctl"
    args = ["learn-controller", *(a for b in KINESTHETIC for a in ("--bag", str(b)))]
    assert main([*args, "--out", str(out), "--no-plots"]) == 0
    captured = capsys.readouterr()
    assert "\r" not in captured.err
    metadata = json.loads((out / "segments.json").read_text())["metadata"]
    t0 = metadata["t0"]
    assert f"times in s since t0 = {t0:.3f} s" in captured.out
    first_row = next(line for line in captured.out.splitlines() if line.strip().startswith("0 "))
    assert first_row.split()[1] == "0.00"
    assert set(metadata["t0_per_bag"]) == {str(b) for b in KINESTHETIC}
    # controller.mcap: each bag's streams under its name, and its segments' stiffness.
    demos = json.loads((out / "segments.json").read_text())["demos"]
    with AnyReader([out / "controller.mcap"]) as reader:
        topics = {c.topic for c in reader.connections}
        for bag in KINESTHETIC:
            assert f"/{bag.name}/ee/pose" in topics and f"/{bag.name}/ft_sensor/wrench" in topics
            stiffness = [c for c in reader.connections if c.topic == f"/{bag.name}/stiffness"]
            found = [
                (ns / 1e9, list(reader.deserialize(raw, c.msgtype).stiffness[:3]))
                for c, ns, raw in reader.messages(stiffness)
            ]
            expected = [
                (s["t_start"], [s["stiffness"][a] for a in "xyz"])
                for s in demos[str(bag)]["segments"]
            ]
            assert [t for t, _ in found] == pytest.approx([t for t, _ in expected], abs=1e-9)
            assert [k for _, k in found] == [k for _, k in expected]


def test_results_carry_detection_times_and_the_summaries_name_their_rule(
    tmp_path: Path, capsys
) -> None:
    out = tmp_path / "out"
    labels = BAGS / "assembly_s5_brisk.labels.json"
    args = ["analyze", "--bag", str(ASSEMBLY), "--labels", str(labels), "--out", str(out)]
    assert main([*args, "--no-plots", "--no-mcap"]) == 0
    printed = capsys.readouterr().out
    assert "transitions matched by the block rule alone" in printed
    results = json.loads((out / "results.json").read_text())
    detection = results["metadata"]["detection"]
    lag = detection["smoothing_lag_s"]
    published = {(p["a"], p["b"]): p["start_published"] for p in detection["phases"]}
    objects = set(load_scene(BAGS / "assembly_s5_brisk.scene.yaml").objects)
    object_latencies = []
    for phase in results["phases"]:
        starts = [start for start, _ in phase["intervals"]]
        times = published[(phase["a"], phase["b"])]
        if phase["a"] in objects:  # confirmed once the attachment is known, then one lag
            assert all(t >= s + lag - 1e-9 for t, s in zip(times, starts, strict=True))
            object_latencies += [t - s for t, s in zip(times, starts, strict=True)]
        else:  # finger- and hand-object: exactly one smoothing lag after the dated start
            assert times == pytest.approx([s + lag for s in starts])
    # The printed table's maximum is the same figure as the file's.
    assert f"max {max(object_latencies):.2f}" in printed
    assert "at most 1 s apart" in batch.batch_table([])[0]


def test_segmentation_plot_legend_names_every_mode_it_draws(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from interaction_segmenter.control import plots

    legends: dict[str, set[str]] = {}
    save = plots._save

    def recording_save(figure, path: Path) -> Path:  # type: ignore[no-untyped-def]
        legends[Path(path).name] = {
            text.get_text() for axes in figure.axes if axes.get_legend()
            for text in axes.get_legend().get_texts()
        }  # fmt: skip
        return save(figure, path)

    monkeypatch.setattr(plots, "_save", recording_save)
    out = tmp_path / "ctl"
    args = ["learn-controller", *(a for b in KINESTHETIC for a in ("--bag", str(b)))]
    assert main([*args, "--out", str(out)]) == 0
    demos = json.loads((out / "segments.json").read_text())["demos"]
    used = {m for d in demos.values() for s in d["segments"] for m in s["axes"].values()}
    assert "force" in used  # grating presses along z
    assert used <= legends["segmentation.png"]
