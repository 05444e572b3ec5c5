"""Model JSON: round trip, validation naming file and field, the default model."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.phases.crf import CrfParameters
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.model_file import (
    default_model_path,
    load_model,
    model_to_dict,
    save_model,
)


def make_model() -> InteractionModel:
    rng = np.random.default_rng(0)
    return InteractionModel(
        windows_s=(0.1, 0.4),
        feature_scale=rng.uniform(0.1, 2.0, 36),
        crfs={
            "finger_object": CrfParameters(rng.normal(size=36), rng.normal(size=(2, 2))),
            "object_object": CrfParameters(rng.normal(size=36), rng.normal(size=(2, 2))),
        },
        feature_transform="sqrt",
        smoothing_lag_s=0.25,
        vote_rule="any",
        object_phases="rigid",
        metadata={"command": "interaction-segmenter train ..."},
    )


def test_round_trip_is_exact(tmp_path) -> None:
    model = make_model()
    path = tmp_path / "model.json"
    save_model(model, path)
    loaded = load_model(path)
    assert loaded.windows_s == model.windows_s
    np.testing.assert_array_equal(loaded.feature_scale, model.feature_scale)
    for kind in model.crfs:
        np.testing.assert_array_equal(loaded.crfs[kind].to_vector(), model.crfs[kind].to_vector())
    assert (loaded.smoothing_lag_s, loaded.vote_rule, loaded.feature_transform) == (
        0.25,
        "any",
        "sqrt",
    )
    assert loaded.metadata == model.metadata
    assert loaded.object_phases == "rigid" and loaded.attachment == model.attachment


def write(tmp_path, data) -> str:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return str(path)


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda d: d.update(format="pickle"), "format", "expected"),
        (lambda d: d.update(format_version=2), "format_version", "unsupported"),
        (lambda d: d["features"].update(windows_s=[]), "features.windows_s", "positive"),
        (lambda d: d["features"].update(decimation=0), "features.decimation", "from 1 to"),
        (lambda d: d["features"].update(decimation=10**12), "features.decimation", "from 1 to"),
        (
            lambda d: d["decision"].update(smoothing_lag_s=1e6),
            "decision.smoothing_lag_s",
            "expected 0 to 60 s",
        ),
        (
            lambda d: d["crfs"]["finger_object"]["state_weights"].__setitem__(0, 1e308),
            "crfs.finger_object.state_weights",
            "overflow",
        ),
        (
            lambda d: d["crfs"]["object_object"].update(transition=[[-1e308, 0], [0, 0]]),
            "crfs.object_object.transition",
            "overflow",
        ),
        (lambda d: d["features"]["scale"].pop(), "features.scale", "expected 36 numbers"),
        (lambda d: d["features"].update(transform="exp"), "features.transform", "one of"),
        (
            lambda d: d["crfs"]["finger_object"]["state_weights"].__setitem__(3, "x"),
            "crfs.finger_object.state_weights[3]",
            "number",
        ),
        (
            lambda d: d["crfs"]["object_object"].update(transition=[[1, 2]]),
            "crfs.object_object.transition",
            "2 x 2",
        ),
        (lambda d: d["crfs"].pop("object_object"), "crfs.object_object", "missing"),
        (lambda d: d["decision"].update(threshold=1.5), "decision.threshold", "0 < threshold"),
        (lambda d: d["decision"].update(vote_rule="most"), "decision.vote_rule", "one of"),
        (
            lambda d: d["decision"].update(threshold=0.5, release_threshold=0.7),
            "decision.release_threshold",
            "release_threshold <= threshold",
        ),
        (lambda d: d["decision"].update(object_phases="hmm"), "decision.object_phases", "one of"),
        (lambda d: d["attachment"].update(patience_s=0), "attachment.patience_s", "> 0"),
    ],
)
def test_bad_fields_name_file_and_field(tmp_path, edit, field, message) -> None:
    data = model_to_dict(make_model())
    edit(data)
    path = write(tmp_path, data)
    with pytest.raises(FileFormatError) as error:
        load_model(path)
    assert str(error.value).startswith(f"{path}: {field}: ")
    assert message in str(error.value)


def test_not_json_and_missing_file(tmp_path) -> None:
    path = tmp_path / "model.json"
    path.write_text("{'python': 'literal'}")
    with pytest.raises(FileFormatError, match="malformed JSON: line 1, column 2"):
        load_model(path)
    with pytest.raises(FileFormatError, match="cannot read"):
        load_model(tmp_path / "absent.json")


def test_unknown_keys_warn(tmp_path) -> None:
    data = model_to_dict(make_model())
    data["comment"] = "from another tool"
    path = write(tmp_path, data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_model(path)
    assert any("comment: unknown key" in str(w.message) for w in caught)


def test_default_model_loads() -> None:
    model = load_model(default_model_path())
    assert default_model_path().name == "default_model.json"
    assert model.n_features == 18 * len(model.windows_s)
    assert "command" in model.metadata
