"""The shipped Foxglove layout: what `analyze` writes for the demo scene, naming only what the
demo's results.mcap holds (topics, and pairs present in its phase messages)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from interaction_segmenter.common import paths
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.foxglove_layout import foxglove_layout_json
from interaction_segmenter.phases.pipeline import analyze_bag, write_outputs

DEMO = paths.bags_dir() / "assembly_demo"
DEMO_SCENE = paths.bags_dir() / "assembly_demo.scene.yaml"
# A Foxglove message path: /topic.field[:]{a=="x"}{b=="y"}.field
PATH = re.compile(r"^(?P<topic>/[^.{\[]+)(?P<rest>.*)$")
FILTER = re.compile(r'\{(\w+)=="([^"]*)"\}')


def panel_ids(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return panel_ids(node["first"]) + panel_ids(node["second"])


def named_paths(layout: dict[str, Any]) -> list[str]:
    """Every message path or topic a panel of the layout reads."""
    names: list[str] = []
    for panel, config in layout["configById"].items():
        kind = panel.split("!")[0]
        if kind == "3D":
            names += list(config["topics"])
        elif kind in ("Plot", "StateTransitions"):
            names += [p["value"] for p in config["paths"]]
        elif kind == "RawMessages":
            names.append(config["topicPath"])
        else:
            raise AssertionError(f"unexpected panel {panel}")
    return names


def test_the_shipped_layout_is_the_demo_scenes_and_names_only_what_its_results_hold(
    tmp_path: Path,
) -> None:
    shipped_text = (paths.share_dir() / "config" / "foxglove_layout.json").read_text("utf-8")
    assert shipped_text == foxglove_layout_json(load_scene(DEMO_SCENE))
    layout = json.loads(shipped_text)
    assert sorted(panel_ids(layout["layout"])) == sorted(layout["configById"])
    assert {p.split("!")[0] for p in layout["configById"]} == {
        "3D", "Plot", "StateTransitions", "RawMessages"
    }  # fmt: skip

    analysis = analyze_bag(DEMO_SCENE, DEMO)
    write_outputs(analysis, tmp_path, None, plots=False, force=False)
    # analyze writes the same layout beside the file.
    assert (tmp_path / "foxglove_layout.json").read_text("utf-8") == shipped_text
    store = project_typestore()
    first: dict[str, Any] = {}
    with AnyReader([tmp_path / "results.mcap"], default_typestore=store) as reader:
        topics = {c.topic for c in reader.connections if c.msgcount}
        for connection, _t, raw in reader.messages():
            if connection.topic not in first:
                first[connection.topic] = store.deserialize_cdr(raw, connection.msgtype)
    frame = layout["configById"]["3D!scene"]["followTf"]
    assert any(t.header.frame_id == frame for t in first["/tf"].transforms)

    names = named_paths(layout)
    assert len(names) > 10
    for name in names:
        match = PATH.match(name)
        assert match, name
        assert match["topic"] in topics, name
        filters = dict(FILTER.findall(match["rest"]))
        if filters:  # a pair chosen by body names: it must be in the topic's phase list
            pairs = {(p.a, p.b) for p in first[match["topic"]].phases}
            assert (filters["a"], filters["b"]) in pairs, name
