"""Parameter tables: the shipped params file matches the code, bad values are reported."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from interaction_segmenter.common import paths
from interaction_segmenter.common.params import ParameterError, load_params_file
from interaction_segmenter.phases.settings import NODE_NAME, PARAMETERS


def test_shipped_config_lists_every_parameter_with_its_default() -> None:
    config = paths.config_path("interaction_node.yaml")
    shipped = yaml.safe_load(config.read_text())[NODE_NAME]["ros__parameters"]
    assert set(shipped) == {p.name for p in PARAMETERS}
    for param in PARAMETERS:
        assert shipped[param.name] == param.default, param.name
    assert load_params_file(config, NODE_NAME, PARAMETERS) == {
        p.name: p.default for p in PARAMETERS
    }


def write(tmp_path: Path, values: dict) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": values}}))
    return path


def test_every_bad_value_is_named_in_one_error(tmp_path: Path) -> None:
    path = write(tmp_path, {"vote_rule": "most", "max_frame_skew": -1.0, "smoothing_lag_s": "3"})
    with pytest.raises(ParameterError) as error:
        load_params_file(path, NODE_NAME, PARAMETERS)
    message = str(error.value)
    assert "vote_rule = 'most': must be one of majority, any, all" in message
    assert "max_frame_skew = -1.0: must be > 0" in message
    assert "smoothing_lag_s = '3': must be of type float" in message
    assert str(path) in message


def test_integers_are_accepted_for_float_parameters(tmp_path: Path) -> None:
    values = load_params_file(write(tmp_path, {"max_frame_skew": 1}), NODE_NAME, PARAMETERS)
    assert values["max_frame_skew"] == 1.0
    assert isinstance(values["max_frame_skew"], float)


def test_unknown_parameter_and_malformed_file_are_errors(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="unknown parameters: windw"):
        load_params_file(write(tmp_path, {"windw": 3}), NODE_NAME, PARAMETERS)
    broken = tmp_path / "broken.yaml"
    broken.write_text("interaction_node: {ros__parameters: [1, 2\n")
    with pytest.raises(ParameterError, match="malformed YAML"):
        load_params_file(broken, NODE_NAME, PARAMETERS)
    with pytest.raises(ParameterError, match="cannot read"):
        load_params_file(tmp_path / "missing.yaml", NODE_NAME, PARAMETERS)


def test_model_overrides_come_from_the_parameters() -> None:
    from interaction_segmenter.phases.model_file import default_model_path, load_model
    from interaction_segmenter.phases.settings import prepare_model

    shipped = load_model(default_model_path())
    defaults = {p.name: p.default for p in PARAMETERS}
    unchanged = prepare_model(None, defaults)
    assert (unchanged.windows_s, unchanged.smoothing_lag_s) == (
        shipped.windows_s,
        shipped.smoothing_lag_s,
    )
    changed = prepare_model(None, {**defaults, "vote_rule": "any", "smoothing_lag_s": 0.0})
    assert (changed.vote_rule, changed.smoothing_lag_s) == ("any", 0.0)
    if len(shipped.windows_s) == 1:
        assert prepare_model(None, {**defaults, "window_s": 0.4}).windows_s == (0.4,)
    else:
        with pytest.raises(ParameterError, match="single-window"):
            prepare_model(None, {**defaults, "window_s": 0.4})


def test_wildcard_sections_apply_as_the_node_reads_them(tmp_path: Path) -> None:
    """`/**` applies to every node (names of other nodes ignored); the node's own section
    wins; a misspelled name in it is an error that suggests the right one."""
    path = tmp_path / "params.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "/**": {
                    "ros__parameters": {
                        "vote_rule": "bogus",
                        "max_frame_skew": 0.2,
                        "other_nodes_param": 1,
                        "use_sim_time": True,
                    }
                },
                NODE_NAME: {"ros__parameters": {"vote_rule": "any"}},
            }
        )
    )
    values = load_params_file(path, NODE_NAME, PARAMETERS)
    assert values["vote_rule"] == "any" and values["max_frame_skew"] == 0.2
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"vote_rule": "bogus"}}}))
    with pytest.raises(ParameterError, match="vote_rule = 'bogus'"):
        load_params_file(path, NODE_NAME, PARAMETERS)  # analyze refuses what the node refuses
    with pytest.raises(ParameterError, match=r"max_frame_skw \(did you mean max_frame_skew\?\)"):
        load_params_file(write(tmp_path, {"max_frame_skw": 0.2}), NODE_NAME, PARAMETERS)
