rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 15509686034
  files:
  - duration:
      nanoseconds: 15509686034
    message_count: 3739
    path: kinesthetic_wiping_s2_demo1.mcap
    starting_time:
      nanoseconds_since_epoch: 2504911
  message_count: 3739
  relative_file_paths:
  - kinesthetic_wiping_s2_demo1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 2504911
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1552
    topic_metadata:
      name: /ee/pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1412
    topic_metadata:
      name: /ft_sensor/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 775
    topic_metadata:
      name: /tactile/pressure
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float32MultiArray
      type_description_hash: 
        RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0
  version: 9
