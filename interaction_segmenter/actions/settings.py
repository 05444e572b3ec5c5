"""Parameters of the action node as data (no ROS import); config/action_node.yaml documents them."""

from __future__ import annotations

from interaction_segmenter.common.params import Param, at_least, one_of, positive

NODE_NAME = "action_node"


def _window(value: int) -> str | None:
    return None if value >= 10 else "must be >= 10 frames"


def _every(value: int) -> str | None:
    return None if value >= 1 else "must be >= 1 frame"


PARAMETERS = (
    Param("scene_file", "", "scene YAML with joint_state_topic, glove_body and objects (required)"),
    Param("model_file", "", "CLM model JSON; empty: config/default_clm_model.json"),
    Param("window_frames", 400, "the CLM runs on the last N glove frames", _window),
    Param("update_every", 10, "re-solve the window every M new glove frames", _every),
    Param(
        "max_gap", 0.2, "longest pose gap (s) bridged by interpolation; also the latency", positive
    ),
    Param(
        "idle_flush",
        1.0,
        "s without glove messages after which the pending frames are "
        "segmented (end of a recording)",
        at_least(0.0),
    ),
    Param("reliability", "best_effort", "input QoS", one_of("best_effort", "reliable")),
    Param(
        "reliable_queue_depth",
        100,
        "reliability reliable: the input queues' depth (a deeper queue loses nothing to a "
        "node that falls behind, but its backlog is old data); [1, 100000]",
        lambda v: None if 1 <= v <= 100_000 else "must be in [1, 100000]",
    ),
    Param("stamp_source", "header", "sample time", one_of("header", "receive")),
    Param("diagnostics_period", 1.0, "s between /diagnostics reports", positive),
)
