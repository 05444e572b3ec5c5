# Parameters of the live controller node (interaction_segmenter/control/node.py).
# Load with:  controller_node --ros-args --params-file config/controller_node.yaml \
#                 -p controller_file:=DIR/controller.json -p scene_file:=S.yaml
# Every parameter is read once at start and validated; `ros2 param describe` shows its meaning.
controller_node:
  ros__parameters:
    # controller.json from `interaction-segmenter learn-controller` (required).
    controller_file: ""
    # Scene YAML: end_effector (and its body_topics entry), objects, wrench_topic, tactile_topic.
    scene_file: ""
    # Setpoints go out on every fresh wrench sample, at most this often (Hz); a timer keeps the
    # rate while the wrench is silent.
    rate_hz: 100.0
    # Input QoS: best_effort (sensor data) or reliable.
    reliability: best_effort
    # No end-effector pose or no wrench for longer than this (s): the safe stiffness below.
    stale_timeout_s: 0.2
    safe_stiffness_translation: 300.0   # N/m
    safe_stiffness_rotation: 20.0       # Nm/rad
    # Clamps: no setpoint ever leaves them.
    k_min_translation: 50.0
    k_max_translation: 1500.0
    k_min_rotation: 5.0
    k_max_rotation: 60.0
    # Ramps across segment changes (and to / from the safe stiffness), per second.
    max_rate_translation: 2000.0
    max_rate_rotation: 100.0
    # frame_id of setpoints whose reference is the world.
    world_frame: world
    # The wrench's frame_id (the F/T sensor frame, aligned with the end effector: the wrench is
    # rotated into the world with the end-effector orientation). Others are dropped and counted.
    # Empty: the first frame_id seen is expected.
    wrench_frame_id: ""
    # topic: CartesianStiffness on `stiffness` only. fzi: also set stiffness.trans_x ...
    # stiffness.rot_z of the FZI cartesian_compliance_controller through its set_parameters.
    bridge: topic
    fzi_controller: /cartesian_compliance_controller
    bridge_rate_hz: 10.0
    diagnostics_period: 1.0
