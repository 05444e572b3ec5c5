"""Fuzzing the file readers (scene YAML, labels JSON, model JSON) with hypothesis.

Whatever the bytes, the only exceptions that may escape are the documented ones:
`FileFormatError` (one line naming the file and field; the CLI prints it and exits 2). Files
that do parse must describe something usable (a scene with bodies, intervals with t0 <= t1,
a model that loads back equal).
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.io.labels import load_results
from interaction_segmenter.io.scene import KNOWN_KEYS, load_scene
from interaction_segmenter.phases.model_file import default_model_path, load_model, model_to_dict

# Unknown keys and the like are warnings by design; here only the exceptions matter.
pytestmark = pytest.mark.filterwarnings(
    "ignore::interaction_segmenter.common.errors.FileFormatWarning"
)
FUZZ = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
names = st.one_of(
    st.sampled_from(["hand", "right_index", "box", "9lives", "a b", "", "x" * 300, "ok_1"]),
    st.text(max_size=12),
)
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    names,
)
json_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=10), inner, max_size=5)
    ),
    max_leaves=20,
)


def scene_like() -> st.SearchStrategy[dict]:
    """Mappings near a real scene: known keys with any value, plus stray keys."""
    known = st.dictionaries(st.sampled_from(KNOWN_KEYS), json_values, max_size=len(KNOWN_KEYS))
    good = st.fixed_dictionaries(
        {
            "rate_hz": st.one_of(st.floats(1, 1e4), json_values),
            "pose_topic": st.sampled_from(["/mocap/{body}/pose", "/{x}", "/{body}/{body}", "nope"]),
            "hands": st.dictionaries(names, st.lists(names, max_size=4), max_size=3),
            "objects": st.lists(names, max_size=5),
        }
    )
    return st.one_of(known, good, st.dictionaries(st.text(max_size=8), json_values, max_size=4))


@FUZZ
@given(data=scene_like())
def test_scene_reader_raises_only_file_format_errors(tmp_path: Path, data: dict) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    try:
        scene = load_scene(path)
    except FileFormatError as error:
        assert str(error).startswith(str(path)) and "\n" not in str(error)
        return
    assert scene.tracked_bodies and 1 <= scene.rate_hz <= 1e4
    assert all(
        scene.topic_of(b).startswith("/") or "{" not in scene.topic_of(b) for b in scene.bodies
    )


@FUZZ
@given(text=st.text(max_size=200))
def test_scene_reader_on_arbitrary_text(tmp_path: Path, text: str) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        load_scene(path)
    except FileFormatError as error:
        assert str(error).startswith(str(path))


def labels_like() -> st.SearchStrategy[object]:
    interval = st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=3)
    phase = st.fixed_dictionaries(
        {"a": names, "b": names, "intervals": st.lists(interval, max_size=3)}
    )
    constraint = st.fixed_dictionaries(
        {
            "parent": names,
            "child": names,
            "translation": st.lists(st.floats(allow_nan=True), max_size=4),
            "rotation": st.lists(st.floats(allow_nan=True), max_size=5),
        }
    )
    document = st.fixed_dictionaries(
        {},
        optional={
            "phases": st.one_of(st.lists(phase, max_size=3), json_values),
            "constraints": st.one_of(st.lists(constraint, max_size=2), json_values),
            "assembly_order": st.one_of(st.lists(names, max_size=3), json_values),
        },
    )
    return st.one_of(document, json_values)


@FUZZ
@given(data=labels_like())
def test_labels_reader_raises_only_file_format_errors(tmp_path: Path, data: object) -> None:
    path = tmp_path / "labels.json"
    path.write_text(json.dumps(data, allow_nan=True), encoding="utf-8")
    try:
        results = load_results(path)
    except FileFormatError as error:
        assert str(error).startswith(str(path))
        return
    for phase in results.phases:
        for t0, t1 in phase.intervals:
            assert math.isfinite(t0) and math.isfinite(t1) and t0 <= t1


MODEL = model_to_dict(load_model(default_model_path()))
MODEL_FIELDS = [
    ("features", "windows_s"),
    ("features", "decimation"),
    ("features", "transform"),
    ("features", "scale"),
    ("crfs", "finger_object"),
    ("decision", "threshold"),
    ("decision", "release_threshold"),
    ("decision", "smoothing_lag_s"),
    ("decision", "vote_rule"),
    ("decision", "object_phases"),
    ("attachment", "patience_s"),
    ("format_version", None),
]


@FUZZ
@given(field=st.sampled_from(MODEL_FIELDS), value=json_values)
def test_model_reader_raises_only_file_format_errors(
    tmp_path: Path, field: tuple[str, str | None], value: object
) -> None:
    data = json.loads(json.dumps(MODEL))
    section, key = field
    if key is None:
        data[section] = value
    else:
        data[section][key] = value
    path = tmp_path / "model.json"
    path.write_text(json.dumps(data, allow_nan=True), encoding="utf-8")
    try:
        model = load_model(path)
    except FileFormatError as error:
        assert str(error).startswith(str(path))
        return
    assert 0 <= model.smoothing_lag_s <= 60 and 1 <= model.decimation <= 1000
    assert all(math.isfinite(float(v)) for v in model.feature_scale)


# --- motion-capture exports and label exchange files (io/mocap_files.py, io/label_exchange.py)

_MOTIVE_HEAD = (
    "Format Version,1.24,Export Frame Rate,120,Rotation Type,Quaternion,Length Units,Meters\n\n"
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n"
    ",Name,A,A,A,A,A,A,A\n,ID,1,1,1,1,1,1,1\n"
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position\n"
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z\n"
)
_VICON_HEAD = "Trajectories\n100\n,,S:M,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n"
cells = st.one_of(
    st.sampled_from(["", "0", "1", "-1", "nan", "inf", "1e308", "0.5", "x", '"', "1,2"]),
    st.text(max_size=6),
)
rows = st.lists(st.lists(cells, max_size=12).map(",".join), max_size=8).map("\n".join)


@FUZZ
@given(body=rows, head=st.sampled_from([_MOTIVE_HEAD, _VICON_HEAD, ""]))
def test_mocap_readers_raise_only_file_format_errors(tmp_path: Path, body: str, head: str) -> None:
    from interaction_segmenter.common.errors import UserFacingError
    from interaction_segmenter.io.mocap_files import read_mocap
    from interaction_segmenter.io.mocap_import import ImportOptions, to_bodies

    path = tmp_path / "take.csv"
    path.write_text(head + body, encoding="utf-8")
    try:
        take = read_mocap(path)
        imported = to_bodies(take, ImportOptions())
    except UserFacingError:
        return  # FileFormatError included: one line for the user
    for samples in imported.bodies.values():  # what goes into a bag is finite and ordered
        assert np.isfinite(samples.positions).all() and np.isfinite(samples.quaternions).all()
        assert np.all(np.diff(samples.stamps) > 0)
        norms = np.linalg.norm(samples.quaternions, axis=1)
        assert np.allclose(norms, 1.0)


@FUZZ
@given(body=rows)
def test_label_csv_reader_raises_only_file_format_errors(tmp_path: Path, body: str) -> None:
    from interaction_segmenter.io.label_exchange import labels_of, read_annotations

    path = tmp_path / "labels.csv"
    path.write_text("tier,t_start,t_end,label\n" + body, encoding="utf-8")
    try:
        tiers = read_annotations(path)
        for kind in ("phases", "actions", "controller"):
            with contextlib.suppress(FileFormatError):
                labels_of(kind, tiers, str(path))
    except FileFormatError:
        return
    for items in tiers.values():
        for a in items:
            assert math.isfinite(a.t_start) and a.t_start <= a.t_end
