"""Labels / results files: round trip, and one malformed file per validation error class."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.errors import FileFormatError, FileFormatWarning
from interaction_segmenter.common.types import ConstraintEstimate, PairPhases, Results, Scene
from interaction_segmenter.io.labels import (
    check_against_scene,
    load_results,
    read_results,
    save_results,
)


def sample_results() -> Results:
    rng = np.random.default_rng(3)
    return Results(
        phases=[
            PairPhases("right_hand", "handle", [(0.1, 2.5), (2.5, 4.0), (7.25, 9.125)]),
            PairPhases("long_side_1", "handle", [(3.3, 12.0)]),
            PairPhases("left_hand", "short_side_1", []),
        ],
        constraints=[
            ConstraintEstimate(
                parent="long_side_1",
                child="handle",
                translation=rng.normal(size=3),
                rotation=Rotation.random(random_state=4).as_quat(),
                translation_spread=0.0012,
                rotation_spread=0.021,
                sample_count=411,
                time_established=3.3,
            )
        ],
        assembly_order=["long_side_1", "handle"],
    )


def write(tmp_path: Path, value: object, name: str = "labels.json") -> Path:
    path = tmp_path / name
    path.write_text(value if isinstance(value, str) else json.dumps(value), encoding="utf-8")
    return path


def test_save_then_load_reproduces_every_field(tmp_path: Path) -> None:
    original = sample_results()
    path = tmp_path / "results.json"
    save_results(original, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = load_results(path)
    assert loaded.phases == original.phases
    assert loaded.assembly_order == original.assembly_order
    (got,), (want,) = loaded.constraints, original.constraints
    assert (got.parent, got.child) == (want.parent, want.child)
    np.testing.assert_array_equal(got.translation, want.translation)
    np.testing.assert_allclose(got.rotation, want.rotation, rtol=0, atol=1e-15)
    assert (got.translation_spread, got.rotation_spread) == (0.0012, 0.021)
    assert (got.sample_count, got.time_established) == (411, 3.3)


def test_label_file_with_only_phases(tmp_path: Path) -> None:
    path = write(tmp_path, {"phases": [{"a": "h", "b": "o", "intervals": [[1, 2]]}]})
    results = load_results(path)
    assert results.phases == [PairPhases("h", "o", [(1.0, 2.0)])]
    assert results.constraints == [] and results.assembly_order == []


def test_constraint_optional_fields_default_and_rotation_is_normalised(tmp_path: Path) -> None:
    quaternion = [0.0, 0.0, 0.6, 0.8 * 1.005]  # hand-typed, slightly off unit norm
    path = write(
        tmp_path,
        {
            "constraints": [
                {"parent": "p", "child": "c", "translation": [1, 2, 3], "rotation": quaternion}
            ]
        },
    )
    (constraint,) = load_results(path).constraints
    assert np.linalg.norm(constraint.rotation) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(
        constraint.rotation, np.array(quaternion) / np.linalg.norm(quaternion)
    )
    assert constraint.sample_count == 0 and constraint.translation_spread == 0.0


def test_unknown_keys_warn_with_their_path(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        {"phases": [{"a": "h", "b": "o", "intervals": [], "confidence": 1}], "annotator": "me"},
    )
    with pytest.warns(FileFormatWarning) as record:
        load_results(path)
    messages = sorted(str(w.message) for w in record)
    assert len(messages) == 2
    assert messages[0].endswith("annotator: unknown key ignored")
    assert "phases[0].confidence: unknown key" in messages[1]
    assert len(read_results(path)[1]) == 2


PHASE = {"a": "h", "b": "o", "intervals": [[0, 1]]}
CONSTRAINT = {"parent": "p", "child": "c", "translation": [0, 0, 0], "rotation": [0, 0, 0, 1]}


def with_phase(**changes: object) -> dict[str, object]:
    return {"phases": [PHASE, {**PHASE, "b": "o2", **changes}]}


def with_constraint(**changes: object) -> dict[str, object]:
    return {"constraints": [{**CONSTRAINT, **changes}]}


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ('{"phases": [\n  {"a": "h",, }]}', r"malformed JSON: line 2, column"),
        ([1, 2], r"labels.json: expected an object"),
        ({"nothing": 1}, r"holds none of"),
        ({"phases": {"a": 1}}, r"phases: expected a list"),
        ({"phases": [3]}, r"phases\[0\]: expected an object"),
        ({"phases": [{"a": "h", "b": "o"}]}, r"phases\[0\].intervals: missing"),
        (with_phase(a=""), r"phases\[1\].a: expected a non-empty name"),
        (with_phase(b=5), r"phases\[1\].b: expected a non-empty name"),
        (with_phase(b="h"), r"phases\[1\]: a and b are the same"),
        (with_phase(intervals="0-1"), r"phases\[1\].intervals: expected a list"),
        (with_phase(intervals=[[0, 1, 2]]), r"phases\[1\].intervals\[0\]: expected \[t0, t1\]"),
        (with_phase(intervals=[[0, "1"]]), r"phases\[1\].intervals\[0\]\[1\]: expected a number"),
        (with_phase(intervals=[[0, True]]), r"phases\[1\].intervals\[0\]\[1\]: expected a number"),
        ('{"phases": [{"a": "h", "b": "o", "intervals": [[0, NaN]]}]}', r"finite"),
        (
            with_phase(intervals=[[0, 1], [3, 2]]),
            r"labels.json: phases\[1\].intervals\[1\]: t0 > t1",
        ),
        (
            with_phase(intervals=[[0, 2], [1, 3]]),
            r"phases\[1\].intervals\[1\]: starts at 1.0 before",
        ),
        (with_phase(b="o"), r"phases\[1\]: pair h – o is listed twice"),
        ({"constraints": {}}, r"constraints: expected a list"),
        (with_constraint(child=None), r"constraints\[0\].child: expected"),
        ({"constraints": [{"parent": "p"}]}, r"constraints\[0\].child: missing"),
        (with_constraint(child="p"), r"constraints\[0\]: parent and child are the same"),
        (
            with_constraint(translation=[0, 0]),
            r"constraints\[0\].translation: expected a list of 3",
        ),
        (with_constraint(rotation=[0, 0, 0, 0]), r"constraints\[0\].rotation: not a unit"),
        (with_constraint(rotation=[0, 0, 0, 2]), r"constraints\[0\].rotation: not a unit"),
        (with_constraint(translation_spread=-1), r"constraints\[0\].translation_spread: negative"),
        (with_constraint(sample_count=2.5), r"constraints\[0\].sample_count: expected a count"),
        (with_constraint(time_established="x"), r"constraints\[0\].time_established: expected"),
        ({"assembly_order": "a"}, r"assembly_order: expected a list"),
        ({"assembly_order": ["a", "b", "a"]}, r"assembly_order\[2\]: 'a' is listed twice"),
    ],
)
def test_malformed_labels_name_file_and_field(tmp_path: Path, value: object, expected: str) -> None:
    path = write(tmp_path, value)
    with pytest.raises(FileFormatError, match=expected) as error:
        load_results(path)
    assert str(error.value).startswith(str(path))


def test_save_refuses_invalid_results(tmp_path: Path) -> None:
    bad = Results(phases=[PairPhases("h", "o", [(2.0, 1.0)])])
    with pytest.raises(FileFormatError, match=r"phases\[0\].intervals\[0\]: t0 > t1"):
        save_results(bad, tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


SCENE = Scene(
    rate_hz=120,
    pose_topic="/mocap/{body}/pose",
    hands={"right_hand": ("right_thumb", "right_index"), "left_hand": ("left_thumb",)},
    objects=("long_side_1", "short_side_1", "handle"),
)


def test_results_that_match_the_scene_pass() -> None:
    check_against_scene(sample_results(), SCENE, "results.json")
    finger_phase = Results(phases=[PairPhases("right_index", "handle", [(0.0, 1.0)])])
    check_against_scene(finger_phase, SCENE, "labels.json")


@pytest.mark.parametrize(
    ("results", "expected"),
    [
        (
            Results(phases=[PairPhases("right_hand", "handel")]),
            r"labels.json: phases\[0\].b: 'handel' is not an object of the scene",
        ),
        (
            Results(phases=[PairPhases("handle", "right_hand")]),
            r"phases\[0\].b: 'right_hand' is not an object",
        ),
        (
            Results(phases=[PairPhases("third_hand", "handle")]),
            r"phases\[0\].a: 'third_hand' is not a hand, finger or object",
        ),
        (
            Results(constraints=[ConstraintEstimate("handle", "lid", np.zeros(3), np.eye(4)[3])]),
            r"constraints\[0\].child: 'lid'",
        ),
        (Results(assembly_order=["handle", "right_thumb"]), r"assembly_order\[1\]: 'right_thumb'"),
    ],
)
def test_names_missing_from_the_scene_are_errors(results: Results, expected: str) -> None:
    with pytest.raises(FileFormatError, match=expected):
        check_against_scene(results, SCENE, "labels.json")


def test_saved_file_is_one_item_per_line_and_plain_json(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    save_results(sample_results(), path)
    text = path.read_text()
    assert json.loads(text) == json.loads(json.dumps(json.loads(text)))  # valid JSON
    phase_lines = [line for line in text.splitlines() if line.strip().startswith('{"a"')]
    assert len(phase_lines) == 3
    assert '"assembly_order": ["long_side_1", "handle"]' in text
