# Parameters of the live action node (interaction_segmenter/actions/node.py).
# Load with:  action_node --ros-args --params-file config/action_node.yaml -p scene_file:=S.yaml
# Every parameter is read once at start and validated; `ros2 param describe` shows its meaning.
action_node:
  ros__parameters:
    # Scene YAML: joint_state_topic (the glove), glove_body (the hand wearing it; default
    # "hand") and the objects. Required (`run` passes the scene it was given).
    scene_file: ""
    # CLM model JSON (train-clm). Empty: config/default_clm_model.json.
    model_file: ""
    # The CLM runs on a sliding window of the last N glove frames ...
    window_frames: 400
    # ... re-solved every M new frames, warm-started from the previous assignment so layer
    # identities (and names) stay stable between windows.
    update_every: 10
    # Longest gap (s) of a pose stream that is bridged by interpolation. A frame's features are
    # computed this long after its glove stamp (all poses that could change them have come).
    max_gap: 0.2
    # Seconds without glove messages after which the frames still waiting are segmented
    # (the end of a recording or a replay). 0: never.
    idle_flush: 1.0
    # Input QoS: best_effort (sensor data; most drivers) or reliable.
    reliability: best_effort
    # reliable: the depth of the input queues. A node that falls behind loses what overflows
    # them; a deeper queue loses nothing, but its backlog is old data.
    reliable_queue_depth: 100
    # Time of a sample: the header stamp ("header") or its arrival time ("receive").
    stamp_source: header
    # Seconds between /diagnostics reports.
    diagnostics_period: 1.0
