"""`interaction-segmenter train` and `evaluate` end to end on simulated bags, and their errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from interaction_segmenter.cli import main
from interaction_segmenter.phases.model_file import load_model


@pytest.fixture(scope="module")
def demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demos")
    for seed in (51, 52):
        args = ["simulate", "--family", "assembly", "--seed", str(seed), "--style", "brisk"]
        assert main([*args, "--parts", "3", "--out", str(out)]) == 0
    return out


def triple(folder: Path, seed: int) -> list[str]:
    name = folder / f"assembly_s{seed}"
    return ["--scene", f"{name}.scene.yaml", "--bag", str(name), "--labels", f"{name}.labels.json"]


def test_train_then_evaluate_on_an_unseen_bag(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model_path = tmp_path / "model.json"
    options = ["--window", "0.1", "--lag", "1.0", "--threshold", "0.6"]
    options += ["--release-threshold", "0.2", "--max-iterations", "60"]
    assert main(["train", *triple(demos, 51), *options, "--out", str(model_path)]) == 0
    model = load_model(model_path)
    assert model.windows_s == (0.1,) and model.smoothing_lag_s == 1.0
    assert model.threshold == 0.6 and model.release_threshold == 0.2
    assert model.object_phases == "rigid"
    assert "assembly_s51" in model.metadata["command"]
    assert model.metadata["training"]["finger_object"]["frames"] > 0
    capsys.readouterr()

    assert main(["evaluate", *triple(demos, 52), "--model", str(model_path)]) == 0
    out = capsys.readouterr().out
    summary = out.split("== summary", 1)[1]
    hand = next(line for line in summary.splitlines() if line.startswith("hand-object"))
    fields = hand.split()
    precision = float(fields[fields.index("precision") + 1])
    recall = float(fields[fields.index("recall") + 1])
    # one 3-part training demo: a working model, not the accuracy targets (test_accuracy.py)
    assert precision >= 0.7 and recall >= 0.9, hand
    assert "constraints" in summary


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--threshold", "1.5"], "--threshold"),
        (["--window", "0"], "--window"),
        (["--lag", "0.5", "--decimation", "2"], "--lag needs --decimation 1"),
        (["--l2", "nan"], "--l2 must be a finite number"),
        (["--lag", "nan"], "--lag must be a finite number"),
        (["--lag", "inf"], "--lag must be a finite number"),
        (["--lag", "100"], "--lag must be at most"),
        (["--window", "nan"], "--window must be a finite number"),
        (["--hand-label-em", "-1"], "--hand-label-em"),
    ],
)
def test_bad_training_options_are_one_line_errors(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    args = ["train", *triple(demos, 51), *extra, "--out", str(tmp_path / "m.json")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "m.json").exists()


def test_labels_count_must_match_the_bags(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = triple(demos, 51)
    second = triple(demos, 52)[:4]  # scene and bag, no labels
    assert main(["evaluate", *first, *second]) == 2
    assert "2 --bag but 1 --labels" in capsys.readouterr().err


def _write_labels(path: Path, phases: list[dict]) -> Path:
    import json

    path.write_text(json.dumps({"phases": phases}), encoding="utf-8")
    return path


def _train_with_labels(demos: Path, labels: Path, out: Path) -> list[str]:
    name = demos / "assembly_s51"
    return [
        "train",
        "--scene",
        f"{name}.scene.yaml",
        "--bag",
        str(name),
        "--labels",
        str(labels),
        "--max-iterations",
        "5",
        "--out",
        str(out),
    ]


@pytest.mark.parametrize(
    ("phases", "message"),
    [
        ([], "no phase is labelled"),
        ([{"a": "right_hand", "b": "left_hand", "intervals": [[1.0, 2.0]]}], "no labelled pair"),
        (
            [{"a": "right_hand", "b": "handel", "intervals": [[1.0, 2.0]]}],
            "phases[0].b: 'handel' is no hand or body of the scene",
        ),
        ([{"a": "right_hand", "b": "base_plate", "intervals": []}], "no pair of the scene has"),
        # Relative times for a bag on another clock: outside the recording.
        ([{"a": "right_hand", "b": "base_plate", "intervals": [[500.0, 510.0]]}], "outside"),
    ],
)
def test_degenerate_labels_are_errors(
    demos: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    phases: list[dict],
    message: str,
) -> None:
    labels = _write_labels(tmp_path / "labels.json", phases)
    assert main(_train_with_labels(demos, labels, tmp_path / "m.json")) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "m.json").exists()


def test_hand_level_labels_train_and_unknown_pairs_are_listed(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    truth = json.loads((demos / "assembly_s51.labels.json").read_text())
    hands = [p for p in truth["phases"] if p["a"].endswith("_hand")]
    unpaired = {"a": "right_hand", "b": "left_hand", "intervals": [[1.0, 2.0]]}
    labels = _write_labels(tmp_path / "labels.json", [*hands, unpaired])
    assert main(_train_with_labels(demos, labels, tmp_path / "m.json")) == 0
    err = capsys.readouterr().err
    assert "1 labelled pair(s) not in the scene, ignored: right_hand – left_hand" in err
    model = load_model(tmp_path / "m.json")
    counts = model.metadata["labelled_frames"]["finger_object"]
    assert counts["in_phase"] == counts["latent_in_phase"] > 0  # all inferred from hands
    assert f"{counts['in_phase']} of {counts['frames']} pair-frames labelled in a phase" in err


def test_a_ten_message_bag_does_not_train(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dataclasses import replace

    from interaction_segmenter.sim import bags, simulate_assembly
    from interaction_segmenter.sim.assembly import STYLES

    sim = simulate_assembly(3, STYLES["brisk"], n_parts=3)
    first = {body: samples for body, samples in list(sim.samples.items())}
    short = {
        body: replace(
            s, stamps=s.stamps[:1], positions=s.positions[:1], quaternions=s.quaternions[:1]
        )
        for body, s in first.items()
    }
    sim.samples = short
    bags.write_assembly(sim, tmp_path, "tiny")
    name = tmp_path / "tiny"
    args = ["train", "--scene", f"{name}.scene.yaml", "--bag", str(name)]
    args += ["--labels", f"{name}.labels.json", "--out", str(tmp_path / "m.json")]
    assert main(args) == 2
    assert "a labelled recording needs at least" in capsys.readouterr().err
