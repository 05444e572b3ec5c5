"""A Foxglove layout for the results.mcap of a scene (`analyze` writes it beside the file).

Foxglove layouts are JSON (Foxglove docs, "Layouts"): ``configById`` maps panel ids
("Type!id") to panel settings and ``layout`` arranges the ids in nested row / column splits.
This one has:

* a 3D panel following the world frame, showing /tf, the body, pair and constraint markers
  (constraint frames come from /tf_static);
* a Plot of every hand-object pair's probability (``/hand_phases``) and every object-object
  pair's (``/interaction_phases``), picked out by body names with message-path filters
  (``phases[:]{a=="right_hand"}{b=="handle"}.probability``);
* a State Transitions panel of the same pairs' ``active`` flags;
* a Raw Messages panel on ``/constraints``.

The pairs depend on the scene, so the layout is generated per scene;
``config/foxglove_layout.json`` is the one of the shipped demo (bags/assembly_demo), and a
test checks it is what this module makes and that every topic it names is in the file.
"""

from __future__ import annotations

import json
from typing import Any

from interaction_segmenter.common.types import Scene
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.results_bag import (
    BODY_MARKERS_TOPIC,
    CONSTRAINT_MARKERS_TOPIC,
    CONSTRAINTS_TOPIC,
    HAND_PHASES_TOPIC,
    PAIR_MARKERS_TOPIC,
    PHASES_TOPIC,
)

THREE_D = "3D!scene"
PLOT = "Plot!probabilities"
STATES = "StateTransitions!phases"
RAW = "RawMessages!constraints"


def _pair_path(topic: str, a: str, b: str, field: str) -> str:
    return f'{topic}.phases[:]{{a=="{a}"}}{{b=="{b}"}}.{field}'


def _series(scene: Scene) -> list[tuple[str, str, str, str]]:
    """(topic, a, b, label) of every pair the plots show: hand-object, then object-object."""
    layout = PairLayout.for_scene(scene)
    names = layout.names
    series = [(HAND_PHASES_TOPIC, h, o, f"{h} – {o}") for h, o in layout.hand_pairs]
    for k in layout.object_pairs:
        a, b = names[int(k)]
        series.append((PHASES_TOPIC, a, b, f"{a} – {b}"))
    return series


def foxglove_layout(scene: Scene, world_frame: str = "world") -> dict[str, Any]:
    """The layout (a JSON-ready dict) for results.mcap files of `scene`."""
    series = _series(scene)
    three_d = {
        "followTf": world_frame,
        "followMode": "follow-none",
        "scene": {"transforms": {"showLabel": True, "axisScale": 0.1}},
        "cameraState": {
            "distance": 1.5,
            "perspective": True,
            "phi": 50,
            "thetaOffset": 45,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.01,
            "far": 100,
        },
        "transforms": {},
        "topics": {
            BODY_MARKERS_TOPIC: {"visible": True},
            PAIR_MARKERS_TOPIC: {"visible": True},
            CONSTRAINT_MARKERS_TOPIC: {"visible": True},
        },
        "layers": {
            "grid": {
                "layerId": "foxglove.Grid",
                "instanceId": "grid",
                "label": "Grid",
                "visible": True,
                "frameLocked": True,
                "size": 2,
                "divisions": 20,
                "lineWidth": 1,
                "color": "#248eff",
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
                "order": 1,
            }
        },
    }
    plot = {
        "title": "pair probabilities",
        "paths": [
            {
                "value": _pair_path(topic, a, b, "probability"),
                "label": label,
                "enabled": True,
                "timestampMethod": "receiveTime",
            }
            for topic, a, b, label in series
        ],
        "minYValue": 0,
        "maxYValue": 1,
        "showLegend": True,
        "legendDisplay": "left",
        "showPlotValuesInLegend": True,
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }
    states = {
        "title": "phases (active)",
        "paths": [
            {
                "value": _pair_path(topic, a, b, "active"),
                "label": label,
                "enabled": True,
                "timestampMethod": "receiveTime",
            }
            for topic, a, b, label in series
        ],
        "isSynced": True,
    }
    raw = {
        "title": "constraints",
        "topicPath": CONSTRAINTS_TOPIC,
        "diffEnabled": False,
        "diffMethod": "custom",
        "diffTopicPath": "",
        "showFullMessageForDiff": False,
    }
    return {
        "configById": {THREE_D: three_d, PLOT: plot, STATES: states, RAW: raw},
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": THREE_D,
            "second": {
                "direction": "column",
                "first": PLOT,
                "second": {
                    "direction": "column",
                    "first": STATES,
                    "second": RAW,
                    "splitPercentage": 65,
                },
                "splitPercentage": 40,
            },
            "splitPercentage": 50,
        },
    }


def foxglove_layout_json(scene: Scene, world_frame: str = "world") -> str:
    """The layout as the JSON text `analyze` writes (and config/foxglove_layout.json holds)."""
    return json.dumps(foxglove_layout(scene, world_frame), indent=2, ensure_ascii=False) + "\n"
