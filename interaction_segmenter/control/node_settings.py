"""Parameters of the live controller node (the table is data, without ROS; see
`common.params`). Loaded from config/controller_node.yaml."""

from __future__ import annotations

from interaction_segmenter.common.params import Check, Param, one_of

# Hard bounds of every numeric parameter (documented in config/controller_node.yaml): finite,
# and far beyond any robot this runs on, so that a typo (an extra zero, .inf, .nan) is refused.
K_TRANSLATION_MAX = 1e5  # N/m
K_ROTATION_MAX = 1e4  # Nm/rad


def within(low: float, high: float, low_open: bool = False) -> Check:
    """A finite number in [low, high] ((low, high] with low_open); NaN and infinity fail."""

    def check(value: float) -> str | None:
        inside = (low < value if low_open else low <= value) and value <= high
        return None if inside else f"must be in {'(' if low_open else '['}{low:g}, {high:g}]"

    return check


positive_up_to = lambda high: within(0.0, high, low_open=True)  # noqa: E731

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
        "stream; a timer keeps it while the wrench is silent; (0, 1000]",
        positive_up_to(1000.0),
    ),
    Param(
        "reliability",
        "best_effort",
        "input QoS: best_effort or reliable",
        one_of("best_effort", "reliable"),
    ),
    Param(
        "reliable_queue_depth",
        100,
        "reliability reliable: the input queues' depth (a deeper queue loses nothing to a "
        "stalled node, but its backlog is old data); [1, 100000]",
        lambda v: None if 1 <= v <= 100_000 else "must be in [1, 100000]",
    ),
    Param(
        "stale_timeout_s",
        0.2,
        "no pose or wrench for longer (steady clock): the safe stiffness; (0, 10]",
        positive_up_to(10.0),
    ),
    Param(
        "safe_stiffness_translation",
        300.0,
        "N/m while inputs are stale, on a fault and when deactivated; [0, 1e5]",
        within(0.0, K_TRANSLATION_MAX),
    ),
    Param(
        "safe_stiffness_rotation",
        20.0,
        "Nm/rad while inputs are stale, on a fault and when deactivated; [0, 1e4]",
        within(0.0, K_ROTATION_MAX),
    ),
    Param("k_min_translation", 50.0, "clamp, N/m; [0, 1e5]", within(0.0, K_TRANSLATION_MAX)),
    Param("k_max_translation", 1500.0, "clamp, N/m; [0, 1e5]", within(0.0, K_TRANSLATION_MAX)),
    Param("k_min_rotation", 5.0, "clamp, Nm/rad; [0, 1e4]", within(0.0, K_ROTATION_MAX)),
    Param("k_max_rotation", 60.0, "clamp, Nm/rad; [0, 1e4]", within(0.0, K_ROTATION_MAX)),
    Param(
        "max_rate_translation",
        2000.0,
        "ramp limit, N/m per second (steady clock); (0, 1e6]",
        positive_up_to(1e6),
    ),
    Param(
        "max_rate_rotation",
        100.0,
        "ramp limit, Nm/rad per second (steady clock); (0, 1e5]",
        positive_up_to(1e5),
    ),
    Param(
        "compliance_frame",
        "end_effector",
        "frame the robot controller applies the stiffness in: end_effector (the scene's), "
        "world, or one of the controller's objects; the stiffness is rotated into it",
    ),
    Param(
        "pose_gate",
        True,
        "drop end-effector positions further from the last accepted one than "
        "max_speed_mps * dt + pose_tolerance_m (tracking glitches)",
    ),
    Param(
        "max_speed_mps",
        1.0,
        "pose gate: fastest plausible motion, m/s; (0, 10]",
        positive_up_to(10.0),
    ),
    Param("pose_tolerance_m", 0.005, "pose gate: noise allowance, m; [0, 0.5]", within(0.0, 0.5)),
    Param(
        "pose_reanchor_s",
        0.25,
        "pose gate: a new place held this long is accepted (s); (0, 5]",
        positive_up_to(5.0),
    ),
    Param(
        "max_force_n",
        200.0,
        "wrench samples with |force| above (N) are dropped as out of range; (0, 1e4]",
        positive_up_to(1e4),
    ),
    Param(
        "max_torque_nm",
        20.0,
        "wrench samples with |torque| above (Nm) are dropped; (0, 1e3]",
        positive_up_to(1e3),
    ),
    Param(
        "tracker_cost_cap",
        4.0,
        "progress tracker: each feature's squared difference is capped at this (z-scored "
        "units; one glitching frame shifts the costs by at most this per feature); 0: off; "
        "[0, 1e6]",
        within(0.0, 1e6),
    ),
    Param(
        "auto_reset_s",
        5.0,
        "no end-effector pose for this long (s): progress starts again at the beginning (a new "
        "run); (0, 3600]",
        positive_up_to(3600.0),
    ),
    Param("world_frame", "world", "frame_id of setpoints referenced to the world"),
    Param(
        "target_wrench_topic",
        "target_wrench",
        "geometry_msgs/WrenchStamped: the force the robot should apply on the segment's force "
        "axes (-GMR of the force model), in the compliance frame; zero when safe. Empty: not "
        "published",
    ),
    Param(
        "target_pose_topic",
        "target_pose",
        "geometry_msgs/PoseStamped in world_frame: the segment's attractor on its position "
        "axes, the measured position on its force axes; the measured pose when safe. Empty: "
        "not published",
    ),
    Param(
        "max_target_force_n",
        30.0,
        "rated target force: the target wrench's force norm never exceeds it (N); (0, 1000]",
        positive_up_to(1000.0),
    ),
    Param(
        "max_target_force_rate",
        100.0,
        "target force ramp, N per second (steady clock); (0, 1e5]",
        positive_up_to(1e5),
    ),
    Param(
        "max_target_offset_m",
        0.05,
        "the target position stays within this of the measured one (m): a stiff axis pulls "
        "with at most k_max_translation times it; (0, 1]",
        positive_up_to(1.0),
    ),
    Param(
        "max_target_speed_mps",
        0.25,
        "the target position moves at most this fast (m/s); (0, 5]",
        positive_up_to(5.0),
    ),
    Param(
        "reach_horizon_s",
        0.1,
        "reaching segments with a SEDS field: the target is p + clip(v) * this (s); (0, 2]",
        positive_up_to(2.0),
    ),
    Param(
        "segment_clock",
        False,
        "the targets leave a segment (not a SEDS reach) once the tracker has been in it as long "
        "as the demonstration was, if it has not moved on (a robot holding still at the end of "
        "its strokes can keep the tracker waiting); the closed-loop table ablates it",
    ),
    Param(
        "path_lookahead_s",
        0.2,
        "the targets come from the segment this far ahead of the tracked progress (they "
        "lead: the coming contact's force target presses at the end of a reach) (s); (0, 5]",
        positive_up_to(5.0),
    ),
    Param(
        "wrench_frame_id",
        "",
        "frame_id the wrench must come in (the F/T sensor frame, aligned with the end "
        "effector); others are dropped and counted. Empty: the majority frame over the "
        "first wrench_frame_window_s of messages",
    ),
    Param(
        "wrench_frame_window_s",
        1.0,
        "empty wrench_frame_id: the vote's window (s); (0, 60]",
        positive_up_to(60.0),
    ),
    Param(
        "bridge",
        "topic",
        "topic (CartesianStiffness only) or fzi (also set the FZI "
        "cartesian_compliance_controller's stiffness parameters and publish the targets on "
        "its <fzi_controller>/target_wrench and <fzi_controller>/target_frame)",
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
        "fzi bridge: at most this many set_parameters calls per second; (0, 100]",
        positive_up_to(100.0),
    ),
    Param(
        "bridge_timeout_s",
        1.0,
        "fzi bridge: a set without an answer for this long, or no service, is an error (s); "
        "(0, 60]",
        positive_up_to(60.0),
    ),
    Param(
        "diagnostics_period",
        1.0,
        "seconds between /diagnostics reports; (0, 60]",
        positive_up_to(60.0),
    ),
    Param(
        "autostart",
        True,
        "lifecycle: configure and activate at start (false: wait for the lifecycle "
        "transitions, e.g. from a launch file or `ros2 lifecycle set`)",
    ),
)
