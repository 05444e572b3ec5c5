"""train-clm and segment on the shipped glove bags, scored against their ground truth."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from interaction_segmenter.actions.files import load_model, read_labels
from interaction_segmenter.actions.layers import permutation_accuracy
from interaction_segmenter.cli import main
from interaction_segmenter.common.paths import bags_dir, config_path

BAGS = bags_dir()


def test_train_then_segment_a_new_bag(tmp_path: Path) -> None:
    model_path = tmp_path / "model.json"
    assert (
        main(
            [
                "train-clm",
                "--scene",
                str(BAGS / "glove_s1.scene.yaml"),
                "--bag",
                str(BAGS / "glove_s1"),
                "--labels",
                str(BAGS / "glove_s1.labels.json"),
                "--prototypes",
                "120",
                "--out",
                str(model_path),
            ]
        )
        == 0
    )
    model = load_model(model_path)
    low, high = model.lam_bounds
    assert low < model.lam < high and len(model.prototypes) == 120
    out = tmp_path / "out"
    assert (
        main(
            [
                "segment",
                "--scene",
                str(BAGS / "glove_s2.scene.yaml"),
                "--bag",
                str(BAGS / "glove_s2"),
                "--model",
                str(model_path),
                "--labels",
                str(BAGS / "glove_s2.labels.json"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    result = json.loads((out / "segments.json").read_text())
    truth = read_labels(BAGS / "glove_s2.truth.json", np.array(result["times"]))
    assert len(result["times"]) == len(result["labels"]) == len(truth)
    layers = [
        next(s["layer"] for s in result["segments"] if s["t_start"] <= t <= s["t_end"])
        for t in result["times"]
    ]
    assert permutation_accuracy(np.array(layers), truth, model.n_layers) >= 0.9
    assert {"t_start", "t_end", "label", "layer", "confidence"} <= set(result["segments"][0])
    assert (out / "segments.png").stat().st_size > 10_000
    assert (out / "segments.mcap").exists()


def test_default_model_is_used_without_model(tmp_path: Path) -> None:
    assert config_path("default_clm_model.json").is_file()
    assert (
        main(
            [
                "segment",
                "--scene",
                str(BAGS / "glove_s2.scene.yaml"),
                "--bag",
                str(BAGS / "glove_s2"),
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert json.loads((tmp_path / "segments.json").read_text())["segments"]


@pytest.mark.parametrize(
    "content, message",
    [
        ("{not json", "malformed JSON"),
        ('{"format": "other"}', "not a CLM model file"),
        ('{"format": "interaction_segmenter/clm_model", "version": 2}', "missing field"),
        # a model of before the distance columns: its columns would not match the features
        ('{"format": "interaction_segmenter/clm_model", "version": 1}', "model version 1 != 2"),
    ],
)
def test_bad_model_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    code = main(
        [
            "segment",
            "--scene",
            str(BAGS / "glove_s2.scene.yaml"),
            "--bag",
            str(BAGS / "glove_s2"),
            "--model",
            str(bad),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2
    assert message in capsys.readouterr().err


def test_bad_labels_are_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "labels.json"
    bad.write_text('{"segments": [{"t_start": 3, "t_end": 1, "label": "cup"}]}')
    code = main(
        [
            "train-clm",
            "--scene",
            str(BAGS / "glove_s1.scene.yaml"),
            "--bag",
            str(BAGS / "glove_s1"),
            "--labels",
            str(bad),
            "--out",
            str(tmp_path / "m.json"),
        ]
    )
    assert code == 2 and "t_start <= t_end" in capsys.readouterr().err


def test_segment_labels_format_reads_frames_outside_as_empty(tmp_path: Path) -> None:
    path = tmp_path / "l.json"
    path.write_text('{"segments": [{"t_start": 1.0, "t_end": 2.0, "label": "cup"}]}')
    assert read_labels(path, np.array([0.5, 1.0, 1.5, 2.5])) == ["empty", "cup", "cup", "empty"]


def test_segment_refuses_a_non_empty_out_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "old.txt").write_text("keep me")
    args = [
        "segment",
        "--scene",
        str(BAGS / "glove_s2.scene.yaml"),
        "--bag",
        str(BAGS / "glove_s2"),
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0
    assert (tmp_path / "segments.json").is_file() and (tmp_path / "old.txt").is_file()


def test_segment_accepts_a_bag_whose_first_joint_state_has_21_joints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 25 row 17: the width is voted over the first second, not fixed by message 0."""
    from support.glove_features import rewrite_joint_states

    def first_short(k: int, message: Any) -> Any:
        if k == 0:
            message.name = message.name[:-1]
            message.position = message.position[:-1]
        return message

    bag = rewrite_joint_states(BAGS / "glove_s2", tmp_path / "bag", first_short)
    out = tmp_path / "out"
    code = main(
        [
            "segment",
            "--scene",
            str(BAGS / "glove_s2.scene.yaml"),
            "--bag",
            str(bag),
            "--labels",
            str(BAGS / "glove_s2.labels.json"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    written = json.loads((out / "segments.json").read_text())
    truth = json.loads((BAGS / "glove_s2.labels.json").read_text())
    assert written["times"] == truth["times"][1:]  # every frame but the 21-joint one
    assert "accuracy after the optimal permutation" in capsys.readouterr().out
