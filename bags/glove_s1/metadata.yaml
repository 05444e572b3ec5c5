rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 12805857035
  files:
  - duration:
      nanoseconds: 12805857035
    message_count: 1309
    path: glove_s1.mcap
    starting_time:
      nanoseconds_since_epoch: 5068526
  message_count: 1309
  relative_file_paths:
  - glove_s1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 5068526
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 314
    topic_metadata:
      name: /mocap/cup/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 296
    topic_metadata:
      name: /mocap/box/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 314
    topic_metadata:
      name: /mocap/hand/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 385
    topic_metadata:
      name: /glove/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
