"""Parameters of the live controller node (the table is data, without ROS; see
`common.params`). Loaded from config/controller_node.yaml."""

from __future__ import annotations

from interaction_segmenter.common.params import Param, at_least, one_of, positive

NODE_NAME = "controller_node"
BRIDGES = ("topic", "fzi")
FZI_PARAMETERS = (
    "stiffness.trans_x",
    "stiffness.trans_y",
    "stiffness.trans_z",
    "stiffness.rot_x",
    "stiffness.rot_y",
    "stiffness.rot_z",
)

PARAMETERS = (
    Param("controller_file", "", "controller.json written by learn-controller (required)"),
    Param("scene_file", "", "scene YAML of the robot set-up: end effector, objects, topics"),
    Param(
        "rate_hz",
        100.0,
        "setpoint rate (Hz): at most this often, driven by the wrench "
        "stream; a timer keeps it while the wrench is silent",
        positive,
    ),
    Param(
        "reliability",
        "best_effort",
        "input QoS: best_effort or reliable",
        one_of("best_effort", "reliable"),
    ),
    Param("stale_timeout_s", 0.2, "no pose or wrench for longer: the safe stiffness", positive),
    Param("safe_stiffness_translation", 300.0, "N/m while inputs are stale", at_least(0.0)),
    Param("safe_stiffness_rotation", 20.0, "Nm/rad while inputs are stale", at_least(0.0)),
    Param("k_min_translation", 50.0, "clamp, N/m", at_least(0.0)),
    Param("k_max_translation", 1500.0, "clamp, N/m", at_least(0.0)),
    Param("k_min_rotation", 5.0, "clamp, Nm/rad", at_least(0.0)),
    Param("k_max_rotation", 60.0, "clamp, Nm/rad", at_least(0.0)),
    Param("max_rate_translation", 2000.0, "ramp limit, N/m per second", positive),
    Param("max_rate_rotation", 100.0, "ramp limit, Nm/rad per second", positive),
    Param("world_frame", "world", "frame_id of setpoints referenced to the world"),
    Param(
        "wrench_frame_id",
        "",
        "frame_id the wrench must come in (the F/T sensor frame, aligned with the end "
        "effector); others are dropped and counted. Empty: the first frame_id seen",
    ),
    Param(
        "bridge",
        "topic",
        "topic (CartesianStiffness only) or fzi (also set the FZI "
        "cartesian_compliance_controller's stiffness parameters)",
        one_of(*BRIDGES),
    ),
    Param(
        "fzi_controller",
        "/cartesian_compliance_controller",
        "node whose stiffness.* parameters the fzi bridge sets",
    ),
    Param(
        "bridge_rate_hz",
        10.0,
        "fzi bridge: at most this many set_parameters calls per second",
        positive,
    ),
    Param("diagnostics_period", 1.0, "seconds between /diagnostics reports", positive),
)
