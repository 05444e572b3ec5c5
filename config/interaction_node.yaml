# Parameters of the live interaction node (interaction_segmenter/phases/node.py).
# Load with:  interaction_node --ros-args --params-file config/interaction_node.yaml
# Every parameter is validated at start; `ros2 param describe` shows its meaning. The node
# also offers `~/reset` (std_srvs/Trigger): forget every frame, phase and constraint.
interaction_node:
  ros__parameters:
    # Scene YAML (bodies, hands, pose topic pattern). Required (`run --scene` sets it).
    scene_file: ""
    # CRF model JSON. Empty: config/default_model.json.
    model_file: ""
    # Feature window (s) instead of the model's; negative: the model's. The CRF weights were
    # fitted with the model's window, so change it only to study its effect.
    window_s: -1.0
    # Hand phases from the hand's fingers: majority (> half of the fingers), any, all.
    # Changeable while running (ros2 param set): phases and constraints then start afresh.
    vote_rule: majority
    # Fixed-lag smoothing (s): the state of frame t is decided at t + lag from
    # p(x_t | y_1..t+lag), and published then with frame t's index and stamp. 0: plain online
    # filtering p(x_t | y_1..t); negative: the lag the model was trained and scored with.
    # Changeable while running, like vote_rule; every other parameter is read-only.
    smoothing_lag_s: -1.0
    # Input QoS: best_effort (sensor data; what vrpn_mocap and most drivers publish) or reliable.
    reliability: best_effort
    # With reliable input: each input queue's depth (samples per topic). Deeper loses nothing
    # to a node that stalls, but what it holds is old data by the time it is taken.
    reliable_queue_depth: 100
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
    # Constraints are published when established, and their running estimates (which improve
    # with every frame of the phase) at most once per this period (s), on `constraints`.
    constraint_period: 1.0
    # Period (s) of the /diagnostics report (wall clock, also with use_sim_time).
    diagnostics_period: 1.0
    # A pose stamped more than this (s) away from the recent stamps is an outlier: dropped and
    # counted (samples_outlier_stamp). Forward, the time the publishers' clock advanced since
    # the newest stamp (DDS source timestamps) is allowed on top: a node that fell behind sees
    # a gap, not a jump. Ten agreeing outliers in a row are a time jump: the
    # node starts a new segment (phases and constraints reset, counted in time_jumps).
    max_stamp_jump: 5.0
    # Load shedding: a frame due more than max_frame_skew + this (s) behind the newest sample
    # is shed (not computed, not published, counted in frames_shed): after a stall, or when the
    # node cannot keep up, it resumes at the present instead of working through a backlog
    # while its input queue (each body's newest samples) overflows.
    max_backlog: 1.0
    # Health is ERROR when a body that was delivering has been silent this long (s).
    input_timeout: 2.0
    # World -> body transforms on /tf per frame, for RViz / Foxglove. Off: a mocap driver
    # (vrpn_mocap, mocap4r2) often publishes them already, and two publishers make tf jump.
    publish_tf: false
    # A frame-locked marker per body on `body_markers` (MarkerArray), once a second.
    publish_markers: false
    # Parent frame of those transforms: the frame the poses are given in.
    world_frame: world
