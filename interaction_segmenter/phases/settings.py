"""Parameters of the interaction node, as data (no ROS import).

The live node declares them (phases/node.py); `analyze` reads the same table
from the same params file and builds its frame clock and model with the same two helpers
below, so offline runs use the live settings. Defaults and meanings are documented in
config/interaction_node.yaml.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from interaction_segmenter.common.frames import FrameClock
from interaction_segmenter.common.params import Param, ParameterError, at_least, one_of, positive
from interaction_segmenter.common.types import Scene
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.voting import VOTE_RULES

NODE_NAME = "interaction_node"

PARAMETERS = (
    Param("scene_file", "", "scene YAML (bodies, hands, topic pattern); required"),
    Param("model_file", "", "CRF model JSON; empty: config/default_model.json"),
    Param(
        "window_s",
        -1.0,
        "feature window (s) instead of the model's (single-window models); < 0: the model's",
    ),
    Param(
        "vote_rule",
        "majority",
        "hand phase from its fingers (changeable while running: phases reset)",
        one_of(*VOTE_RULES),
        live=True,
    ),
    Param(
        "smoothing_lag_s",
        -1.0,
        "fixed-lag smoothing (s): states decided this late; 0: filtering; < 0: the model's "
        "(changeable while running: phases reset)",
        at_least(-1.0),
        live=True,
    ),
    Param("reliability", "best_effort", "input QoS", one_of("best_effort", "reliable")),
    Param(
        "reliable_queue_depth",
        100,
        "reliability reliable: each input queue's depth (deeper loses nothing to a stalled "
        "node, but its backlog is old data); [1, 100000]",
        lambda v: None if 1 <= v <= 100_000 else "must be in [1, 100000]",
    ),
    Param("stamp_source", "header", "sample time", one_of("header", "receive")),
    Param("max_frame_skew", 0.1, "s a frame waits for a silent body", positive),
    Param("frame_tolerance", 0.0, "s a sample may be off its frame; 0: half a period", at_least(0)),
    Param("max_gap", 0.05, "longest gap (s) bridged by interpolation; 0: never", at_least(0)),
    Param("expected_frame_id", "", "poses must be in this frame; empty: the first one seen"),
    Param("constraint_period", 1.0, "s between updates of running constraint estimates", positive),
    Param("diagnostics_period", 1.0, "s between /diagnostics reports", positive),
    Param(
        "max_stamp_jump",
        5.0,
        "s: a stamp this far from the recent ones is an outlier (dropped); ten agreeing in a "
        "row are a time jump (state reset)",
        positive,
    ),
    Param(
        "max_backlog",
        1.0,
        "s: a frame due this much later than max_frame_skew behind the newest sample is shed "
        "(not computed, counted in frames_shed): a node that fell behind resumes at the present",
        positive,
    ),
    Param(
        "input_timeout", 2.0, "s of silence of a delivering body before health is ERROR", positive
    ),
    Param(
        "publish_tf",
        False,
        "world -> body transforms on /tf per frame (off: a mocap driver often publishes them)",
    ),
    Param("publish_markers", False, "a frame-locked marker per body on body_markers, 1 Hz"),
    Param("world_frame", "world", "parent frame of the /tf transforms (the poses' frame)"),
)


def frame_clock(scene: Scene, settings: dict[str, Any]) -> FrameClock:
    """The frame clock the live node builds from the same settings (checked: a clear error
    names the parameters when they do not fit the scene's rate)."""
    try:
        return FrameClock(
            rate_hz=scene.rate_hz,
            tolerance=settings["frame_tolerance"] or None,
            max_gap=settings["max_gap"],
            max_skew=settings["max_frame_skew"],
        )
    except ValueError as error:
        raise ParameterError(
            f"{NODE_NAME}: max_frame_skew = {settings['max_frame_skew']} s, frame_tolerance = "
            f"{settings['frame_tolerance']} s, max_gap = {settings['max_gap']} s at the scene's "
            f"{scene.rate_hz:g} Hz: {error}"
        ) from error


def prepare_model(model_path: Path | None, settings: dict[str, Any]) -> InteractionModel:
    """The model with the node's overrides (vote rule, smoothing lag) applied."""
    path = model_path or default_model_path()
    model = load_model(path)
    overrides: dict[str, Any] = {"vote_rule": settings["vote_rule"]}
    if settings["smoothing_lag_s"] >= 0:
        overrides["smoothing_lag_s"] = settings["smoothing_lag_s"]
    if settings["window_s"] >= 0:
        if len(model.windows_s) != 1 or settings["window_s"] == 0:
            raise ParameterError(
                f"window_s = {settings['window_s']}: {path} uses the windows {model.windows_s} s; "
                "only a single-window model can take another (positive) window"
            )
        overrides["windows_s"] = (float(settings["window_s"]),)
    return dataclasses.replace(model, **overrides)


# `analyze --decoder`: 'model' decides as the model file says; 'paper' reproduces Baisero et
# al.: the MAP sequence of every pair's CRF (finger and object pairs alike), the majority vote,
# and no layer of this project on top (no stillness gate, no rigid attachment tracker).
DECODER_PRESETS = ("model", "paper")


def decoder_preset(model: InteractionModel, preset: str) -> InteractionModel:
    """The model decided by a preset of DECODER_PRESETS (the smoothing lag, the live one,
    kept)."""
    if preset == "model":
        return model
    if preset == "paper":
        return dataclasses.replace(
            model, decoder="viterbi", object_phases="crf", stillness=None, vote_rule="majority"
        )
    raise ValueError(f"unknown decoder preset {preset!r}; expected one of {DECODER_PRESETS}")
