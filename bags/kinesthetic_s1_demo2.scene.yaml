rate_hz: 100
pose_topic: /mocap/{body}/pose
hands: {}
objects: [grater, bowl]
wrench_topic: /ft_sensor/wrench
tactile_topic: /tactile/pressure
end_effector: ee
body_topics: {ee: /ee/pose}
