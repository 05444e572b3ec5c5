# Parameters of the live interaction node (interaction_segmenter/nodes/interaction_node.py).
# Load with:  interaction_node --ros-args --params-file config/interaction_node.yaml
# Every parameter is read once at start and validated; `ros2 param describe` shows its meaning.
interaction_node:
  ros__parameters:
    # Scene YAML (bodies, hands, pose topic pattern). Empty: the shipped demo scene.
    scene_file: ""
    # CRF model JSON. Empty: config/default_model.json.
    model_file: ""
    # Hand phases from the hand's fingers: majority (> half of the fingers), any, all.
    vote_rule: majority
    # Fixed-lag smoothing in frames: states are decided `smoothing_lag` frames late using the
    # frames after them (0: plain online filtering p(x_t | y_1..t)).
    smoothing_lag: 0
    # Input QoS: best_effort (sensor data; what vrpn_mocap and most drivers publish) or reliable.
    reliability: best_effort
    # Time of a sample: the PoseStamped header stamp ("header") or its arrival time ("receive").
    stamp_source: header
    # How long (s) a frame waits for a body that has gone silent before it is emitted with that
    # body missing. It bounds the latency during occlusions.
    max_frame_skew: 0.1
    # How far (s) a sample may be from a frame time to count for that frame. 0: half a period.
    frame_tolerance: 0.0
    # Longest gap (s) between two samples that is bridged by interpolation (0: never).
    max_gap: 0.05
    # Accept only poses whose header.frame_id is this. Empty: the first frame_id seen is expected.
    expected_frame_id: ""
    # Period (s) of the /diagnostics report.
    diagnostics_period: 1.0
