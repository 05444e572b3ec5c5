# Parameters of the live controller node (interaction_segmenter/control/node.py).
# Load with:  controller_node --ros-args --params-file config/controller_node.yaml \
#                 -p controller_file:=DIR/controller.json -p scene_file:=S.yaml
# Every parameter is read once at start and validated (finite, within the bounds given here;
# a value outside is one line and exit code 2); all are read-only while the node runs.
# `ros2 param describe` shows each one's meaning and bounds.
controller_node:
  ros__parameters:
    # controller.json from `interaction-segmenter learn-controller` (required).
    controller_file: ""
    # Scene YAML: end_effector (and its body_topics entry), objects, wrench_topic, tactile_topic.
    scene_file: ""
    # Setpoints go out on every fresh wrench sample, at most this often (Hz); a timer keeps the
    # rate while the wrench is silent. (0, 1000]
    rate_hz: 100.0
    # Input QoS: best_effort (sensor data) or reliable.
    reliability: best_effort
    # reliable: the depth of the input queues (deeper loses nothing to a stalled node, but a
    # backlog is old data). [1, 100000]
    reliable_queue_depth: 100
    # No end-effector pose or no wrench for longer than this (s, steady clock): the safe
    # stiffness below. (0, 10]
    stale_timeout_s: 0.2
    # While inputs are stale, on a guard fault, and sent at once on deactivate / shutdown.
    safe_stiffness_translation: 300.0   # N/m, [0, 1e5]
    safe_stiffness_rotation: 20.0       # Nm/rad, [0, 1e4]
    # Clamps: no setpoint ever leaves them. [0, 1e5] N/m, [0, 1e4] Nm/rad;
    # k_min <= safe <= k_max.
    k_min_translation: 50.0
    k_max_translation: 1500.0
    k_min_rotation: 5.0
    k_max_rotation: 60.0
    # Ramps across segment changes (and to / from the safe stiffness), per second of the
    # steady clock. (0, 1e6] N/m/s, (0, 1e5] Nm/rad/s
    max_rate_translation: 2000.0
    max_rate_rotation: 100.0
    # The frame the robot controller applies the stiffness in: end_effector (the scene's),
    # world, or one of the controller's objects. The segment's stiffness is rotated into it
    # (K' = R K R^T with the tracked orientations) and its diagonal sent; /diagnostics reports
    # the dropped off-diagonal share.
    compliance_frame: end_effector
    # Pose gate: an end-effector position further than max_speed_mps * dt + pose_tolerance_m
    # from the last accepted one is a glitch (dropped, counted); a new place held for
    # pose_reanchor_s is accepted.
    pose_gate: true
    max_speed_mps: 1.0        # (0, 10]
    pose_tolerance_m: 0.005   # [0, 0.5]
    pose_reanchor_s: 0.25     # (0, 5]
    # Wrench samples beyond these are dropped (counted). (0, 1e4] N, (0, 1e3] Nm
    max_force_n: 200.0
    max_torque_nm: 20.0
    # Progress tracker: each feature's squared difference capped at this (z-scored units): one
    # glitching frame can shift the DTW costs by at most this per feature. 0: off. [0, 1e6]
    tracker_cost_cap: 4.0
    # No end-effector pose for this long (s): the next run starts from the beginning (also
    # ~/reset). (0, 3600]
    auto_reset_s: 5.0
    # frame_id of setpoints whose reference is the world.
    world_frame: world
    # Targets beside the stiffness (empty topic: not published). target_wrench_topic: the force
    # the robot should apply on the segment's force axes (the negated GMR of the learned force
    # at the current surface speed), geometry_msgs/WrenchStamped in the compliance frame, zero
    # when safe. target_pose_topic: geometry_msgs/PoseStamped in world_frame, the segment's
    # attractor on its position axes and the measured position on its force axes, orientation
    # held from the segment's start; the measured pose when safe.
    target_wrench_topic: target_wrench
    target_pose_topic: target_pose
    max_target_force_n: 30.0       # rated: the force norm never exceeds it (N), (0, 1000]
    max_target_force_rate: 100.0   # N/s, (0, 1e5]
    max_target_offset_m: 0.05      # target position within this of the measured one, (0, 1]
    max_target_speed_mps: 0.25     # the target position moves at most this fast, (0, 5]
    # Reaching segments with a SEDS field in the controller file: the target position is the
    # measured one plus the field's velocity (clipped to max_target_speed_mps) times this (s).
    reach_horizon_s: 0.1           # (0, 2]
    # The targets come from the segment this far ahead of the tracked progress (s): they lead,
    # so that at the end of a reach the coming contact's force target already presses. Outside
    # SEDS reaches the target position follows the reference path (the demonstrations' mean)
    # at the demonstrated pace from when the targets entered the segment. (0, 5]
    path_lookahead_s: 0.2
    # The targets leave a segment that is not a SEDS reach once the tracker has been in it as
    # long as the demonstration was, if it has not moved on by then (docs/control.md, the
    # closed loop: without it the tracker waited for good in some runs).
    segment_clock: false
    # The wrench's frame_id (the F/T sensor frame, aligned with the end effector: the wrench is
    # rotated into the world with the end-effector orientation). Others are dropped and counted.
    # Empty: the frame of more than half of the messages over the first
    # wrench_frame_window_s (held back until then; never the first message alone).
    wrench_frame_id: ""
    wrench_frame_window_s: 1.0   # (0, 60]
    # topic: CartesianStiffness on `stiffness` only. fzi: also set stiffness.trans_x ...
    # stiffness.rot_z of the FZI cartesian_compliance_controller, atomically, through its
    # set_parameters_atomically; every answer is read (a refusal, no answer within
    # bridge_timeout_s or no service is an ERROR in /diagnostics). damping_ratio is not sent
    # (FZI has no counterpart). The targets also go to FZI's <fzi_controller>/target_wrench
    # (read in the end-effector frame with FZI's hand_frame_control: true, so keep
    # compliance_frame: end_effector; in the robot base with false: compliance_frame world) and
    # <fzi_controller>/target_frame (world_frame must be FZI's robot_base_link).
    bridge: topic
    fzi_controller: /cartesian_compliance_controller
    bridge_rate_hz: 10.0      # (0, 100]
    bridge_timeout_s: 1.0     # (0, 60]
    diagnostics_period: 1.0   # (0, 60]
    # Lifecycle: configure and activate at start. false: wait for the transitions
    # (ros2 lifecycle set /controller_node configure | activate | deactivate ...).
    autostart: true
