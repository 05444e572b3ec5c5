rate_hz: 100
pose_topic: /kinesthetic/{body}/pose
hands: {}
objects: [end_effector, grater, bowl]
wrench_topic: /ft_sensor/wrench
tactile_topic: /tactile/pressure
