"""Parameters of the interaction node, as data (no ROS import).

The live node declares them (nodes/interaction_node.py); `analyze` reads the same table
from the same params file, so offline runs use the live settings. Defaults and meanings
are documented in config/interaction_node.yaml.
"""

from __future__ import annotations

from interaction_segmenter.params import Param, at_least, one_of, positive

NODE_NAME = "interaction_node"
DEFAULT_SCENE = "scene.yaml"

PARAMETERS = (
    Param("scene_file", "", "scene YAML (bodies, hands, topic pattern); empty: shipped demo scene"),
    Param("model_file", "", "CRF model JSON; empty: config/default_model.json"),
    Param("vote_rule", "majority", "hand phase from its fingers", one_of("majority", "any", "all")),
    Param("smoothing_lag", 0, "fixed-lag smoothing in frames (0: filtering)", at_least(0)),
    Param("reliability", "best_effort", "input QoS", one_of("best_effort", "reliable")),
    Param("stamp_source", "header", "sample time", one_of("header", "receive")),
    Param("max_frame_skew", 0.1, "s a frame waits for a silent body", positive),
    Param("frame_tolerance", 0.0, "s a sample may be off its frame; 0: half a period", at_least(0)),
    Param("max_gap", 0.05, "longest gap (s) bridged by interpolation; 0: never", at_least(0)),
    Param("expected_frame_id", "", "poses must be in this frame; empty: the first one seen"),
    Param("diagnostics_period", 1.0, "s between /diagnostics reports", positive),
)
